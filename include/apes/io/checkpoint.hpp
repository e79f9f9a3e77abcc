// Run directories and checkpoints.
//
// A run directory holds what one run produced:
//
//   DIR/config.json            the config the run used (RunDirectory::save_config)
//   DIR/result.json ...        whatever the run writes with RunDirectory::write_json (atomic)
//   DIR/checkpoint/manifest.json
//   DIR/checkpoint/<name>.g<generation>.<ext>   the files of the current checkpoint
//
// A checkpoint is a set of files plus a manifest naming them. The manifest is written last and
// atomically, so a folder without a valid manifest is never mistaken for a finished checkpoint,
// and a crash while writing a new checkpoint leaves the previous one intact: each checkpoint's
// files carry a generation number in their names, the manifest points at one generation, and the
// files it no longer names are removed only after the new manifest is in place.
//
//   auto run = apes::io::RunDirectory::create("runs/s1");           // DIR and DIR/checkpoint/
//   run.save_config(cfg);                                           // DIR/config.json
//   apes::io::CheckpointWriter w(run, {"apes.stage1", 1, "corridor-maze"});
//   w.add_parameters("prior", prior.parameters());                  // through apes::nn (CBOR)
//   w.add_json("state", {{"step", step}});
//   w.commit({{"step", step}});                                     // manifest last
//
//   auto ck = apes::io::Checkpoint::open("runs/s1", {"apes.stage1", 1, "corridor-maze"});
//   ck.load_parameters("prior", prior.parameters());
//   const auto step = ck.info().at("step").get<std::int64_t>();
//
// Opening checks the manifest (missing, truncated, malformed), the format name and version and the
// env, and that every listed file is present with the recorded size; reading a file also checks
// its FNV-1a checksum. Every failure is an apes::Error naming the file (an apes::InputError when
// the checkpoint or the run directory is at fault). One writer per run directory at a time.
//
// Needs nlohmann_json (CMake target nlohmann_json::nlohmann_json).
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#if __has_include(<fcntl.h>) && __has_include(<unistd.h>)
#include <fcntl.h>
#include <unistd.h>
#define APES_IO_HAVE_DIRSYNC 1
#endif

#include "apes/core/error.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/core/version.hpp"
#include "apes/io/config.hpp"
#include "apes/io/json_file.hpp"
#include "apes/nn/parameter.hpp"
#include "apes/nn/serialize.hpp"

namespace apes::io {

inline constexpr std::string_view kManifestFile = "manifest.json";
inline constexpr std::string_view kManifestSchema = "apes.checkpoint-manifest";
inline constexpr std::int64_t kManifestSchemaVersion = 1;

/// What a checkpoint holds and for which environment. Writers state it; loaders state what they
/// expect (an empty `env` accepts any env).
struct CheckpointKind {
  std::string format;        // "apes.stage1": the layout of the files, owned by the caller
  std::int64_t version = 1;  // the format's version; bump it on incompatible changes
  std::string env;           // "corridor-maze"
};

namespace detail {

/// fsync a folder so a rename inside it is durable before later steps depend on it.
inline void sync_directory(const std::filesystem::path& dir) {
#ifdef APES_IO_HAVE_DIRSYNC
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0)
    throw Error(cat("cannot open the folder to sync it: ", std::strerror(errno)), dir.string());
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && err != EINVAL && err != EROFS)
    throw Error(cat("cannot sync the folder: ", std::strerror(err)), dir.string());
#else
  (void)dir;
#endif
}

/// Checkpoint entry names become file names: letters, digits, '_' and '-' only.
template <class E = Error>  // InputError when the name comes from a file
void check_entry_name(std::string_view name, std::string_view where) {
  const bool ok =
      !name.empty() && name.size() <= 100 && std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
               c == '_' || c == '-';
      });
  if (!ok)
    throw E(
        cat("invalid checkpoint entry name \"", name, "\" (use 1-100 letters, digits, '_' or '-')"),
        where);
}

/// The generation in a file name "<name>.g<N>.<ext>", if it has that form.
inline std::optional<std::int64_t> generation_of(const std::string& file) {
  const auto first = file.find(".g");
  if (first == std::string::npos || first == 0) return std::nullopt;
  const auto end = file.find('.', first + 2);
  if (end == std::string::npos || end == first + 2 || end + 1 >= file.size()) return std::nullopt;
  std::int64_t g = 0;
  for (std::size_t i = first + 2; i < end; ++i) {
    if (file[i] < '0' || file[i] > '9' || g > 1'000'000'000'000LL) return std::nullopt;
    g = g * 10 + (file[i] - '0');
  }
  return g;
}

/// A leftover of an interrupted atomic write (".<name>.tmp-<pid>-<nonce>").
inline bool is_temporary(const std::string& file) {
  return file.size() > 1 && file[0] == '.' && file.find(".tmp-") != std::string::npos;
}

inline const nlohmann::json& manifest_field(const nlohmann::json& m, const char* key,
                                            const std::string& where) {
  const auto it = m.find(key);
  if (it == m.end()) throw InputError(cat("checkpoint manifest has no \"", key, "\" field"), where);
  return *it;
}

inline std::string manifest_string(const nlohmann::json& m, const char* key,
                                   const std::string& where) {
  const auto& v = manifest_field(m, key, where);
  if (!v.is_string())
    throw InputError(cat("checkpoint manifest: \"", key, "\" must be a string, found ", found(v)),
                     where);
  return v.get<std::string>();
}

inline std::int64_t manifest_integer(const nlohmann::json& m, const char* key,
                                     const std::string& where) {
  const auto& v = manifest_field(m, key, where);
  if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<std::uint64_t>() > INT64_MAX))
    throw InputError(cat("checkpoint manifest: \"", key, "\" must be an integer, found ", found(v)),
                     where);
  return v.get<std::int64_t>();
}

}  // namespace detail

// ------------------------------------------------------------------------------------------------

/// A run's output folder: DIR and DIR/checkpoint/.
class RunDirectory {
 public:
  /// Creates DIR and DIR/checkpoint/ (and missing parents) and proves both writable by writing and
  /// removing a probe file. An existing DIR is fine (its files stay). Throws apes::Error naming
  /// the folder and the system error when it cannot.
  static RunDirectory create(const std::filesystem::path& dir) {
    namespace fs = std::filesystem;
    if (dir.empty()) throw InputError("the run directory's path is empty", "RunDirectory::create");
    RunDirectory run(dir);
    for (const fs::path& d : {run.path_, run.checkpoint_path()}) {
      std::error_code ec;
      fs::create_directories(d, ec);
      if (ec)
        throw InputError(detail::cat("cannot create the run directory: ", ec.message()),
                         d.string());
      if (!fs::is_directory(d, ec))
        throw InputError("cannot create the run directory: the path exists and is not a folder",
                         d.string());
      const fs::path probe = d / ".apes-write-probe";
      const std::uint8_t byte = 0;
      try {
        apes::write_file_atomically(probe, std::span(&byte, 1));
      } catch (const Error& e) {
        throw InputError(detail::cat("the run directory is not writable: ", e.problem()),
                         d.string());
      }
      fs::remove(probe, ec);
    }
    return run;
  }

  /// An existing run directory (to resume or read): DIR must be a folder.
  static RunDirectory open(const std::filesystem::path& dir) {
    std::error_code ec;
    if (!std::filesystem::exists(dir, ec)) throw InputError("no such run directory", dir.string());
    if (!std::filesystem::is_directory(dir, ec))
      throw InputError("the run directory's path is not a folder", dir.string());
    return RunDirectory(dir);
  }

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path checkpoint_path() const { return path_ / "checkpoint"; }
  /// DIR/name.
  std::filesystem::path file(std::string_view name) const { return path_ / name; }

  /// Writes DIR/name atomically (see write_json).
  void write_json(std::string_view name, const nlohmann::json& json, int indent = 2) const {
    io::write_json(file(name), json, indent);
  }
  /// Writes the config the run uses to DIR/config.json (atomically).
  template <Described T>
  void save_config(const T& cfg, std::string_view name = "config.json") const {
    write_json(name, to_json(cfg));
  }
  /// Whether DIR/checkpoint holds a manifest (not validated: Checkpoint::open does that).
  bool has_checkpoint() const {
    std::error_code ec;
    return std::filesystem::is_regular_file(checkpoint_path() / kManifestFile, ec);
  }

 private:
  explicit RunDirectory(std::filesystem::path dir) : path_(std::move(dir)) {}
  std::filesystem::path path_;
};

// ------------------------------------------------------------------------------------------------

/// Writes one checkpoint: add files, then commit() writes the manifest. Until commit() the
/// previous checkpoint (if any) stays the valid one; a writer that is destroyed without commit()
/// leaves orphan files that the next commit removes.
class CheckpointWriter {
 public:
  CheckpointWriter(const RunDirectory& run, CheckpointKind kind)
      : CheckpointWriter(run.checkpoint_path(), std::move(kind)) {}

  /// `dir` is the checkpoint folder itself (it must exist).
  CheckpointWriter(std::filesystem::path dir, CheckpointKind kind)
      : dir_(std::move(dir)), kind_(std::move(kind)) {
    namespace fs = std::filesystem;
    if (kind_.format.empty()) throw Error("a checkpoint needs a format name", dir_.string());
    std::error_code ec;
    if (!fs::is_directory(dir_, ec))
      throw Error("the checkpoint folder does not exist (use RunDirectory::create)", dir_.string());
    // The next generation: after the current manifest's and after any file lying around.
    std::int64_t last = 0;
    const fs::path manifest = dir_ / kManifestFile;
    if (fs::exists(manifest, ec)) {
      try {
        const auto m = read_json(manifest);
        last = detail::manifest_integer(m, "generation", manifest.string());
        for (const auto& [name, entry] :
             detail::manifest_field(m, "files", manifest.string()).items())
          previous_.insert(detail::manifest_string(entry, "file", manifest.string()));
      } catch (const Error&) {
        // An unreadable manifest names no valid checkpoint; it will be replaced.
      }
    }
    for (const auto& e : fs::directory_iterator(dir_, ec))
      if (const auto g = detail::generation_of(e.path().filename().string()))
        last = std::max(last, *g);
    if (ec)
      throw Error(detail::cat("cannot list the checkpoint folder: ", ec.message()), dir_.string());
    generation_ = last + 1;
  }

  /// Stores a parameter list through apes::nn's serialisation as "<name>.g<N>.params".
  template <nn::ParameterRange R>
  void add_parameters(std::string_view name, const R& params,
                      const nlohmann::json& meta = nlohmann::json::object()) {
    const auto bytes = nn::parameters_to_cbor(params, meta);
    add(name, "parameters", "params", bytes);
  }
  /// Stores a JSON document as "<name>.g<N>.json".
  void add_json(std::string_view name, const nlohmann::json& json) {
    const std::string text = json_text(json, 2, (dir_ / name).string());
    add(name, "json", "json",
        std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  }
  /// Stores raw bytes as "<name>.g<N>.bin".
  void add_bytes(std::string_view name, std::span<const std::uint8_t> bytes) {
    add(name, "bytes", "bin", bytes);
  }

  /// Writes the manifest (atomically, last), syncs the folder, then removes files of earlier
  /// checkpoints and leftovers of interrupted writes. `info` is stored verbatim (step, epoch...).
  void commit(const nlohmann::json& info = nlohmann::json::object()) {
    namespace fs = std::filesystem;
    if (committed_) throw Error("this checkpoint was already committed", dir_.string());
    nlohmann::json files = nlohmann::json::object();
    for (const auto& [name, e] : entries_)
      files[name] = {{"file", e.file}, {"kind", e.kind}, {"bytes", e.bytes}, {"fnv1a64", e.sum}};
    const nlohmann::json manifest = {{"manifest", std::string(kManifestSchema)},
                                     {"manifest_version", kManifestSchemaVersion},
                                     {"format", kind_.format},
                                     {"format_version", kind_.version},
                                     {"env", kind_.env},
                                     {"generation", generation_},
                                     {"apes_version", APES_VERSION_STRING},
                                     {"info", info},
                                     {"files", std::move(files)}};
    detail::sync_directory(dir_);  // the data files' renames are durable before the manifest's
    write_json(dir_ / kManifestFile, manifest);
    detail::sync_directory(dir_);  // the manifest is durable before older files go
    committed_ = true;
    std::set<std::string> keep;
    for (const auto& [name, e] : entries_) keep.insert(e.file);
    std::error_code ec;
    std::vector<fs::path> stale;
    for (const auto& d : fs::directory_iterator(dir_, ec)) {
      const std::string f = d.path().filename().string();
      if (keep.count(f)) continue;
      if (previous_.count(f) || detail::generation_of(f) || detail::is_temporary(f))
        stale.push_back(d.path());
    }
    for (const auto& p : stale) fs::remove(p, ec);  // best effort: leftovers do no harm
  }

  std::int64_t generation() const { return generation_; }
  const std::filesystem::path& path() const { return dir_; }

 private:
  struct Entry {
    std::string file, kind;
    std::uint64_t bytes = 0, sum = 0;
  };

  void add(std::string_view name, const char* kind, const char* ext,
           std::span<const std::uint8_t> bytes) {
    detail::check_entry_name(name, dir_.string());
    if (committed_) throw Error("this checkpoint was already committed", dir_.string());
    if (entries_.count(std::string(name)))
      throw Error(detail::cat("the checkpoint already holds an entry \"", name, "\""),
                  dir_.string());
    Entry e{detail::cat(name, ".g", std::to_string(generation_), ".", ext), kind, bytes.size(),
            apes::fnv1a64(bytes)};
    apes::write_file_atomically(dir_ / e.file, bytes);
    entries_.emplace(std::string(name), std::move(e));
  }

  std::filesystem::path dir_;
  CheckpointKind kind_;
  std::int64_t generation_ = 1;
  std::set<std::string> previous_;
  std::map<std::string, Entry, std::less<>> entries_;
  bool committed_ = false;
};

// ------------------------------------------------------------------------------------------------

/// A finished checkpoint, opened and checked against what the caller expects.
class Checkpoint {
 public:
  /// Opens the checkpoint in `dir`: a run directory (its checkpoint/ folder is used) or a
  /// checkpoint folder itself. Checks the manifest, the format name and version, the env (unless
  /// `expected.env` is empty) and that every listed file exists with its recorded size.
  static Checkpoint open(const std::filesystem::path& dir, const CheckpointKind& expected) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::exists(dir, ec)) throw InputError("no such folder", dir.string());
    if (!fs::is_directory(dir, ec))
      throw InputError("not a folder, expected a run directory", dir.string());
    fs::path folder = dir;
    if (!fs::exists(dir / kManifestFile, ec) && fs::is_directory(dir / "checkpoint", ec))
      folder = dir / "checkpoint";
    const fs::path mpath = folder / kManifestFile;
    const std::string where = mpath.string();
    if (!fs::exists(mpath, ec))
      throw InputError(
          "no finished checkpoint: the manifest is missing (the run may have stopped before its "
          "first checkpoint was complete)",
          where);
    nlohmann::json m;
    try {
      m = io::read_json(mpath);
    } catch (const Error& e) {
      throw InputError(detail::cat("the checkpoint manifest is unreadable: ", e.problem()),
                       e.place());
    }
    if (!m.is_object())
      throw InputError(
          detail::cat("the checkpoint manifest must be an object, found ", detail::found(m)),
          where);
    const std::string schema = detail::manifest_string(m, "manifest", where);
    if (schema != kManifestSchema)
      throw InputError(detail::cat("not a checkpoint manifest: \"manifest\" is \"", schema,
                                   "\", expected \"", kManifestSchema, "\""),
                       where);
    const std::int64_t schema_version = detail::manifest_integer(m, "manifest_version", where);
    if (schema_version != kManifestSchemaVersion)
      throw InputError(detail::cat("checkpoint manifest version ", std::to_string(schema_version),
                                   " is not supported (this build reads version ",
                                   std::to_string(kManifestSchemaVersion), ")"),
                       where);
    Checkpoint ck;
    ck.dir_ = folder;
    ck.kind_.format = detail::manifest_string(m, "format", where);
    ck.kind_.version = detail::manifest_integer(m, "format_version", where);
    ck.kind_.env = detail::manifest_string(m, "env", where);
    if (ck.kind_.format != expected.format)
      throw InputError(detail::cat("the checkpoint holds \"", ck.kind_.format, "\", expected \"",
                                   expected.format, "\""),
                       where);
    if (ck.kind_.version != expected.version)
      throw InputError(detail::cat("checkpoint format \"", ck.kind_.format, "\" version ",
                                   std::to_string(ck.kind_.version),
                                   " is not supported (this build reads version ",
                                   std::to_string(expected.version), ")"),
                       where);
    if (!expected.env.empty() && ck.kind_.env != expected.env)
      throw InputError(detail::cat("the checkpoint was written for env \"", ck.kind_.env,
                                   "\", expected env \"", expected.env, "\""),
                       where);
    ck.generation_ = detail::manifest_integer(m, "generation", where);
    ck.apes_version_ = detail::manifest_string(m, "apes_version", where);
    ck.info_ = detail::manifest_field(m, "info", where);
    const auto& files = detail::manifest_field(m, "files", where);
    if (!files.is_object())
      throw InputError(detail::cat("checkpoint manifest: \"files\" must be an object, found ",
                                   detail::found(files)),
                       where);
    for (const auto& [name, entry] : files.items()) {
      const std::string ctx = detail::cat("checkpoint manifest, file \"", name, "\"");
      if (!entry.is_object()) throw InputError(detail::cat(ctx, " must be an object"), where);
      detail::check_entry_name<InputError>(name, where);
      Entry e;
      e.file = detail::manifest_string(entry, "file", where);
      e.kind = detail::manifest_string(entry, "kind", where);
      const auto& bytes = detail::manifest_field(entry, "bytes", where);
      const auto& sum = detail::manifest_field(entry, "fnv1a64", where);
      if (!bytes.is_number_unsigned() || !sum.is_number_unsigned())
        throw InputError(detail::cat(ctx, ": \"bytes\" and \"fnv1a64\" must be unsigned integers"),
                         where);
      e.bytes = bytes.get<std::uint64_t>();
      e.sum = sum.get<std::uint64_t>();
      if (e.file.empty() || e.file.find('/') != std::string::npos || e.file[0] == '.')
        throw InputError(detail::cat(ctx, ": invalid file name \"", e.file, "\""), where);
      const fs::path p = folder / e.file;
      if (!fs::is_regular_file(p, ec))
        throw InputError("a file the checkpoint manifest lists is missing", p.string());
      const auto size = fs::file_size(p, ec);
      if (ec || size != e.bytes)
        throw InputError(detail::cat("the file holds ", std::to_string(size),
                                     " bytes, the checkpoint manifest says ",
                                     std::to_string(e.bytes), " (truncated or replaced)"),
                         p.string());
      ck.entries_.emplace(name, std::move(e));
    }
    return ck;
  }

  const CheckpointKind& kind() const { return kind_; }
  std::int64_t generation() const { return generation_; }
  const std::string& apes_version() const { return apes_version_; }
  /// The `info` object given to commit().
  const nlohmann::json& info() const { return info_; }
  const std::filesystem::path& path() const { return dir_; }
  bool has(std::string_view name) const { return entries_.find(name) != entries_.end(); }
  /// Entry names, sorted.
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [n, e] : entries_) out.push_back(n);
    return out;
  }

  /// Loads parameters stored with add_parameters (see nn::parameters_from_json for the checks;
  /// on error nothing changes). Returns the stored meta object.
  template <class R>
  requires nn::MutableParameterRange<R> nlohmann::json load_parameters(std::string_view name,
                                                                       R&& params)
  const {
    const auto& [e, path] = entry(name, "parameters");
    const auto bytes = verified_bytes(e, path);
    return nn::parameters_from_cbor(bytes, params, path.string());
  }
  /// A JSON document stored with add_json.
  nlohmann::json read_json(std::string_view name) const {
    const auto& [e, path] = entry(name, "json");
    const auto bytes = verified_bytes(e, path);
    return parse_json(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                      path.string());
  }
  /// Bytes stored with add_bytes.
  std::vector<std::uint8_t> read_bytes(std::string_view name) const {
    const auto& [e, path] = entry(name, "bytes");
    return verified_bytes(e, path);
  }

 private:
  struct Entry {
    std::string file, kind;
    std::uint64_t bytes = 0, sum = 0;
  };

  std::pair<const Entry&, std::filesystem::path> entry(std::string_view name,
                                                       std::string_view kind) const {
    const auto it = entries_.find(name);
    if (it == entries_.end()) {
      std::string have;
      for (const auto& [n, e] : entries_) have.append(have.empty() ? "" : ", ").append(n);
      throw InputError(detail::cat("the checkpoint holds no \"", name, "\" (it holds: ",
                                   have.empty() ? std::string("nothing") : have, ")"),
                       (dir_ / kManifestFile).string());
    }
    if (it->second.kind != kind)
      throw InputError(
          detail::cat("checkpoint entry \"", name, "\" is ", it->second.kind, ", not ", kind),
          (dir_ / it->second.file).string());
    return {it->second, dir_ / it->second.file};
  }

  Checkpoint() = default;

  static std::vector<std::uint8_t> verified_bytes(const Entry& e,
                                                  const std::filesystem::path& path) {
    auto bytes = apes::read_file_bytes(path);
    if (bytes.size() != e.bytes)
      throw InputError(detail::cat("the file holds ", std::to_string(bytes.size()),
                                   " bytes, the checkpoint manifest says ", std::to_string(e.bytes),
                                   " (truncated or replaced)"),
                       path.string());
    if (apes::fnv1a64(bytes) != e.sum)
      throw InputError(
          "the file's checksum does not match the checkpoint manifest (corrupt or replaced)",
          path.string());
    return bytes;
  }

  std::filesystem::path dir_;
  CheckpointKind kind_;
  std::int64_t generation_ = 0;
  std::string apes_version_;
  nlohmann::json info_;
  std::map<std::string, Entry, std::less<>> entries_;
};

}  // namespace apes::io
