// A finished stage-1 run is one unit (issue 33, section 2): `apes bc` lists every file it wrote
// (config.json, env.json, attention.json, checkpoint/*) with its size and FNV-1a checksum in
// DIR/checksums.json just before result.json, and `apes transfer --from DIR` checks all of them,
// not only the files its method loads, naming the first damaged one.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/io/json_file.hpp"

namespace apes::cli {

inline constexpr const char* kChecksumsFile = "checksums.json";
inline constexpr const char* kChecksumsFormat = "apes.run-files";

/// The files of a run under DIR that make it up: its JSON files at the top (but result.json, the
/// mark of a finished run written after this list, and the list itself) and every file in
/// DIR/checkpoint/, as paths relative to DIR, sorted.
inline std::vector<std::string> run_files(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  for (const char* f : {"config.json", "env.json", "attention.json"})
    if (fs::is_regular_file(dir / f)) files.emplace_back(f);
  for (const auto& e : fs::directory_iterator(dir / "checkpoint"))
    if (e.is_regular_file()) files.push_back("checkpoint/" + e.path().filename().string());
  std::sort(files.begin(), files.end());
  return files;
}

/// Writes DIR/checksums.json (atomically) for run_files(DIR).
inline void write_checksums(const std::filesystem::path& dir) {
  nlohmann::json files = nlohmann::json::object();
  for (const auto& f : run_files(dir)) {
    const auto bytes = read_file_bytes(dir / f);
    files[f] = {{"bytes", bytes.size()}, {"fnv1a64", fnv1a64(bytes)}};
  }
  io::write_json(dir / kChecksumsFile,
                 {{"format", kChecksumsFormat}, {"version", 1}, {"files", files}});
}

/// Checks every file DIR/checksums.json lists (present, same size, same checksum) and that
/// DIR/checkpoint/ holds no file it does not list; an InputError names the first damaged file.
/// A run without the list (made by an older apes) is accepted, said on stderr.
inline void verify_checksums(const std::filesystem::path& dir, const std::string& what) {
  namespace fs = std::filesystem;
  const fs::path list = dir / kChecksumsFile;
  if (!fs::exists(list)) {
    std::fprintf(stderr,
                 "%s %s has no %s (made by an older apes): only the files this method loads are "
                 "checked\n",
                 what.c_str(), dir.string().c_str(), kChecksumsFile);
    return;
  }
  const nlohmann::json j = io::read_json(list);
  if (!j.is_object() || j.value("format", "") != kChecksumsFormat || !j.contains("files") ||
      !j["files"].is_object())
    throw InputError("not a list of the run's files (format " + std::string(kChecksumsFormat) + ")",
                     list.string());
  const auto damaged = [&](const std::string& f, const std::string& why) {
    throw InputError(what + " " + dir.string() + " is damaged: " + why +
                         " (a stage-1 run is one unit; make it again with apes bc --overwrite)",
                     (dir / f).string());
  };
  const auto& files = j["files"];
  for (const auto& [f, entry] : files.items()) {
    if (!entry.is_object() || !entry.contains("bytes") || !entry.contains("fnv1a64") ||
        !entry["bytes"].is_number_unsigned() || !entry["fnv1a64"].is_number_unsigned() ||
        f.find("..") != std::string::npos || f.starts_with("/"))
      throw InputError("malformed entry \"" + f + "\"", list.string());
    std::error_code ec;
    if (!fs::is_regular_file(dir / f, ec)) damaged(f, "the file is missing");
    const auto bytes = read_file_bytes(dir / f);
    if (bytes.size() != entry["bytes"].get<std::uint64_t>())
      damaged(f, "the file holds " + std::to_string(bytes.size()) + " bytes, " + kChecksumsFile +
                     " says " + std::to_string(entry["bytes"].get<std::uint64_t>()));
    if (fnv1a64(bytes) != entry["fnv1a64"].get<std::uint64_t>())
      damaged(f, std::string("the file's checksum does not match ") + kChecksumsFile);
  }
  for (const auto& f : run_files(dir))
    if (!files.contains(f))
      damaged(f, std::string("a file that ") + kChecksumsFile + " does not list");
}

}  // namespace apes::cli
