// The output folder of `apes bc` and `apes transfer` is the user's data (issue 33, section 1;
// docs/robustness.md, "Output folders"):
//
// - a run writes only into a folder that is new, empty, or an apes run of its own kind that the
//   command asks to continue (--resume) or to replace (--overwrite); a folder holding anything
//   else, or a run of the other stage, is refused (exit 2) before anything is written;
// - --overwrite trains the new run in a sibling folder (.NAME.new-PID) and puts it in place of the
//   old one only once it has written its first valid training state (Output::commit): a new run
//   that fails before that leaves the old one as it was;
// - every run folder is locked (DIR/.run.lock, flock) for the process's lifetime: a second process
//   on the same folder is refused with a message naming the holder;
// - SIGINT and SIGTERM end a run at once with one line saying where its last good training state
//   is and how to continue (StopMessage).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "apes/core/error.hpp"
#include "apes/io/checkpoint.hpp"
#include "apes/io/json_file.hpp"
#include "command.hpp"

namespace apes::cli {

enum class RunKind { stage1, stage2 };

inline const char* command_name(RunKind k) { return k == RunKind::stage1 ? "bc" : "transfer"; }
inline std::string kind_text(RunKind k) {
  return k == RunKind::stage1 ? "a stage-1 run (apes bc)" : "a stage-2 run (apes transfer)";
}

/// The lock file of a run folder.
inline constexpr const char* kRunLockFile = ".run.lock";

/// An flock on DIR/<file>, held until destruction (or until the process ends, however it ends).
class FolderLock {
 public:
  FolderLock() = default;
  /// Takes the lock exclusively, writing `holder` into the file; when another process holds it,
  /// throws InputError(busy + " (" + what that process wrote + ")", dir).
  FolderLock(const std::filesystem::path& dir, const char* file, const std::string& holder,
             const std::string& busy) {
    const std::filesystem::path path = dir / file;
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0)
      throw InputError(std::string("cannot open the lock: ") + std::strerror(errno), path.string());
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      // Held shared (by readers: apes transfer --from) or exclusively (by the process it names).
      const bool readers = ::flock(fd_, LOCK_SH | LOCK_NB) == 0;
      const std::string who = readers ? "an apes transfer is reading it as --from" : contents();
      release();
      throw InputError(busy + " (" + who + ")", dir.string());
    }
    [[maybe_unused]] const int t = ::ftruncate(fd_, 0);
    [[maybe_unused]] const auto w = ::pwrite(fd_, holder.data(), holder.size(), 0);
  }
  /// A shared lock on an existing lock file, for reading the folder while nobody writes it: none
  /// when the folder has no lock file (made by an older apes); InputError(busy ...) when a process
  /// holds it exclusively.
  static FolderLock shared(const std::filesystem::path& dir, const char* file,
                           const std::string& busy) {
    FolderLock l;
    l.fd_ = ::open((dir / file).c_str(), O_RDONLY | O_CLOEXEC);
    if (l.fd_ >= 0 && ::flock(l.fd_, LOCK_SH | LOCK_NB) != 0)
      throw InputError(busy + " (" + l.contents() + ")", dir.string());
    return l;
  }
  FolderLock(FolderLock&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  FolderLock& operator=(FolderLock&& o) noexcept {
    if (this != &o) {
      release();
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  ~FolderLock() { release(); }

 private:
  std::string contents() const {
    char buf[256] = {};
    const auto n = ::pread(fd_, buf, sizeof buf - 1, 0);
    const std::string text = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
    if (text.empty()) return "pid unknown";
    // A bare number (apes sweep's lock) is a pid.
    return text.find_first_not_of("0123456789") == std::string::npos ? "pid " + text : text;
  }
  void release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int fd_ = -1;
};

/// What a folder holds, for deciding whether a run may write into it.
struct FolderContents {
  enum class What { missing, not_folder, empty, run, other } what = What::missing;
  RunKind kind = RunKind::stage1;  // what == run
  bool finished = false;           // result.json exists
  bool has_state = false;          // state/manifest.json exists
  std::string example;             // what == other: one entry found in it
};

/// The kind of run DIR holds, recognised by its config.json (a stage-1 config has "dagger_rate", a
/// stage-2 config "critic_hidden"); none for anything else.
inline std::optional<RunKind> run_in(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(dir / "config.json", ec)) return std::nullopt;
  nlohmann::json cfg;
  try {
    cfg = io::read_json(dir / "config.json");
  } catch (const Error&) {
    return std::nullopt;  // not a config apes wrote
  }
  if (cfg.is_object() && cfg.contains("dagger_rate")) return RunKind::stage1;
  if (cfg.is_object() && cfg.contains("critic_hidden")) return RunKind::stage2;
  return std::nullopt;
}

/// Inspects DIR. A run is recognised by its config.json (run_in); a folder holding only a lock and
/// empty state/ and checkpoint/ folders (a run stopped before writing its config) counts as empty.
inline FolderContents inspect_folder(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  FolderContents c;
  const auto status = fs::status(dir, ec);
  if (!fs::exists(status)) return c;
  if (!fs::is_directory(status)) {
    c.what = FolderContents::What::not_folder;
    return c;
  }
  if (const auto kind = run_in(dir)) {
    c.what = FolderContents::What::run;
    c.kind = *kind;
    c.finished = fs::exists(dir / "result.json", ec);
    c.has_state = fs::exists(dir / "state" / io::kManifestFile, ec);
    return c;
  }
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name == kRunLockFile) continue;
    if ((name == "state" || name == "checkpoint") && e.is_directory(ec) && fs::is_empty(e, ec))
      continue;
    c.what = FolderContents::What::other;
    c.example = name;
    return c;
  }
  if (ec) throw InputError("cannot list the folder: " + ec.message(), dir.string());
  c.what = FolderContents::What::empty;
  return c;
}

/// The local time now, "2026-12-23 21:30:00".
inline std::string timestamp() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  return buf;
}

/// "pid N: apes bc, since 2026-12-23 21:30:00": what a run writes into its lock.
inline std::string lock_holder(RunKind kind) {
  return "pid " + std::to_string(::getpid()) + ": apes " + command_name(kind) + ", since " +
         timestamp();
}

inline FolderLock lock_run_folder(const std::filesystem::path& dir, RunKind kind) {
  return FolderLock(dir, kRunLockFile, lock_holder(kind),
                    "another apes process is using this run folder; wait for it to end or choose "
                    "another --out");
}

/// DIR without a trailing separator or dot parts, absolute (the base of its sibling folders).
inline std::filesystem::path normal_folder(const std::filesystem::path& dir) {
  auto p = std::filesystem::absolute(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p;
}

/// The sibling folder ".NAME.<what>-PID" of DIR.
inline std::filesystem::path sibling(const std::filesystem::path& dir, const char* what) {
  const auto p = normal_folder(dir);
  return p.parent_path() /
         ("." + p.filename().string() + "." + what + "-" + std::to_string(::getpid()));
}

/// Removes the folders ".NAME.new-*" next to DIR that no process holds (replacements that were
/// killed before their first training state).
inline void remove_stale_replacements(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  const auto p = normal_folder(dir);
  const std::string prefix = "." + p.filename().string() + ".new-";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(p.parent_path(), ec)) {
    if (!e.path().filename().string().starts_with(prefix) || !e.is_directory(ec)) continue;
    try {
      FolderLock l(e.path(), kRunLockFile, "", "");
    } catch (const Error&) {
      continue;  // a live replacement
    }
    fs::remove_all(e.path(), ec);
  }
}

/// The folder a run writes into, locked; see the header comment.
class Output {
 public:
  /// Checks that a run of `kind` may write into DIR (a fresh run: new, empty, or with
  /// `overwrite` a run of the same kind; --resume: a run of the same kind) and takes its lock.
  /// Refusals are InputErrors naming DIR; nothing is written before them.
  static Output open(const std::filesystem::path& dir, RunKind kind, bool resume, bool overwrite) {
    using What = FolderContents::What;
    if (resume && overwrite)
      throw UsageError(
          "--resume and --overwrite exclude each other (--resume continues the run in --out, "
          "--overwrite replaces it)");
    const std::string where = dir.string();
    FolderContents c = inspect_folder(dir);
    if (c.what == What::run && c.kind != kind)
      throw InputError("the folder holds " + kind_text(c.kind) + ", and apes " +
                           command_name(kind) + " never writes into it: choose another --out",
                       where);
    Output out;
    out.final_ = dir;
    out.path_ = dir;
    if (resume) {
      // A folder that holds no run: --resume's checks say what is missing.
      if (c.what == What::run) out.lock_ = lock_run_folder(dir, kind);
      return out;
    }
    for (auto p = normal_folder(dir).parent_path(); p != p.parent_path(); p = p.parent_path())
      if (const auto outer = run_in(p))
        throw InputError("the folder is inside " + p.string() + ", which holds " +
                             kind_text(*outer) +
                             ": a run never writes into another run; choose "
                             "another --out",
                         where);
    if (c.what == What::other)
      throw InputError("the folder is not empty and holds no apes run (it holds '" + c.example +
                           "'): apes writes a run only into a new or empty folder, or over its "
                           "own run with --resume or --overwrite; choose another --out",
                       where);
    if (c.what == What::run && !overwrite)
      throw InputError(
          "the folder holds " + std::string(c.finished ? "a finished " : "an unfinished ") +
              kind_text(kind).substr(2) +
              (!c.finished && c.has_state ? "; give --resume to continue it, " : "; give ") +
              "--overwrite to replace it (the old run stays until the new one has "
              "written its first training state) or choose another --out",
          where);
    if (c.what != What::run) {
      io::RunDirectory::create(dir);  // the folder, or a message saying why it cannot be made
      out.lock_ = lock_run_folder(dir, kind);
      if (inspect_folder(dir).what != What::empty)
        throw InputError(
            "another apes process wrote into the folder meanwhile: choose another --out", where);
      return out;
    }
    // --overwrite of a run of the same kind: lock it (nobody may use it while it is replaced),
    // then train the new run next to it.
    out.old_lock_ = lock_run_folder(dir, kind);
    c = inspect_folder(dir);
    if (c.what != What::run || c.kind != kind)
      throw InputError("another apes process changed the folder meanwhile: choose another --out",
                       where);
    remove_stale_replacements(dir);
    const auto staging = sibling(dir, "new");
    std::error_code ec;
    std::filesystem::remove_all(staging, ec);
    io::RunDirectory::create(staging);
    out.lock_ = lock_run_folder(staging, kind);
    out.path_ = staging;
    out.staging_ = staging;
    return out;
  }

  Output() = default;
  Output(Output&& o) noexcept
      : final_(std::move(o.final_)),
        path_(std::move(o.path_)),
        staging_(std::exchange(o.staging_, std::nullopt)),
        old_lock_(std::move(o.old_lock_)),
        lock_(std::move(o.lock_)) {}
  Output& operator=(Output&&) = delete;
  ~Output() {
    if (!staging_) return;
    std::error_code ec;
    std::filesystem::remove_all(*staging_, ec);  // the new run never reached its first state
  }

  /// Where the run writes now: DIR, or until commit() the replacement folder next to it.
  const std::filesystem::path& path() const { return path_; }
  /// DIR, as the command line gave it.
  const std::filesystem::path& final_path() const { return final_; }
  /// Whether the run still writes beside an old run that it will replace.
  bool replacing() const { return staging_.has_value(); }

  /// The new run has a valid training state: with --overwrite it now takes the old run's place
  /// (the old folder is moved aside, then removed). Nothing to do otherwise.
  void commit() {
    if (!staging_) return;
    namespace fs = std::filesystem;
    const fs::path old = sibling(final_, "old");
    std::error_code ec;
    fs::rename(final_, old, ec);
    if (ec)
      throw Error("cannot move the old run aside to " + old.string() + ": " + ec.message(),
                  final_.string());
    fs::rename(*staging_, final_, ec);
    if (ec)
      throw Error("cannot put the new run (" + staging_->string() + ") in place of the old one (" +
                      old.string() + "): " + ec.message(),
                  final_.string());
    io::detail::sync_directory(normal_folder(final_).parent_path());
    staging_.reset();
    path_ = final_;
    old_lock_ = FolderLock();
    fs::remove_all(old, ec);
  }

  /// Said when a run stops before its first training state.
  std::string unchanged_note() const {
    return staging_ ? "; the earlier run in " + final_.string() + " is unchanged" : std::string();
  }

 private:
  std::filesystem::path final_, path_;
  std::optional<std::filesystem::path> staging_;
  FolderLock old_lock_, lock_;
};

// ---------------------------------------------------------------------------------------------
// SIGINT and SIGTERM: one line saying where the last good state is, then exit 128 + signal.

/// Lets `handler` take SIGINT and SIGTERM (StopMessage's, or apes sweep's flag).
inline void on_stop_signals(void (*handler)(int)) {
  struct sigaction sa {};
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

namespace stop_detail {
inline char g_text[2][2048];
inline volatile sig_atomic_t g_current = 0;

inline void write_all(const char* s, std::size_t n) {
  while (n > 0) {
    const auto w = ::write(2, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

inline void on_signal(int sig) {
  const char* name =
      sig == SIGINT ? "\napes: interrupted (SIGINT); " : "\napes: stopped (SIGTERM); ";
  write_all(name, std::strlen(name));
  const char* text = g_text[g_current];
  write_all(text, std::strlen(text));
  ::_exit(128 + sig);
}
}  // namespace stop_detail

/// What a run says when SIGINT or SIGTERM ends it: set() after every change of where its last
/// good state is (the text is swapped in whole, so a signal never sees half of it).
class StopMessage {
 public:
  StopMessage() { on_stop_signals(stop_detail::on_signal); }
  ~StopMessage() {
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
  }
  StopMessage(const StopMessage&) = delete;
  StopMessage& operator=(const StopMessage&) = delete;

  void set(const std::string& text) {
    const int next = 1 - stop_detail::g_current;
    const std::string line = text.substr(0, sizeof stop_detail::g_text[0] - 2) + "\n";
    std::memcpy(stop_detail::g_text[next], line.c_str(), line.size() + 1);
    stop_detail::g_current = next;
  }
};

}  // namespace apes::cli
