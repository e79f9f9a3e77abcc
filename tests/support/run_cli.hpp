// Test support: run the built `apes` executable (its path is the APES_CLI compile definition of
// the test executable) and read the files it writes.
#pragma once

#include <sys/wait.h>

#include <array>
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "files.hpp"

namespace apes::test {

struct Run {
  int code = -1;
  std::string out;
};

/// Runs `apes <args>` with one OpenMP thread; `streams` is appended to the shell command
/// (e.g. "2>&1", "2>/dev/null").
inline Run run_apes(const char* exe, const std::string& args, const std::string& streams = "2>&1") {
  const std::string cmd = std::string("OMP_NUM_THREADS=1 '") + exe + "' " + args + " " + streams;
  Run r;
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

#ifdef APES_CLI
/// `apes <args>` of this build (APES_CLI).
inline Run cli(const std::string& args, const std::string& streams = "2>&1") {
  return run_apes(APES_CLI, args, streams);
}
#endif

inline nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

/// A result.json without its wall-clock fields (stage 1's train_seconds, stage 2's
/// wall_seconds): what two runs with the same seed must agree on bit for bit.
inline nlohmann::json without_wall_clock(nlohmann::json result) {
  result.erase("train_seconds");
  result.erase("wall_seconds");
  return result;
}

/// stage 2's metrics.csv without its wall-clock column (seconds, the 4th), one string per row.
inline std::vector<std::string> metrics_without_seconds(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
    REQUIRE(cells.size() == 13);
    cells.erase(cells.begin() + 3);
    std::string row;
    for (const auto& c : cells) row += c + ",";
    rows.push_back(row);
  }
  return rows;
}

/// Whether `s` contains `what`.
inline bool has(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

/// A path in single quotes, for a shell command line.
inline std::string quoted(const std::filesystem::path& p) {
  std::string s = "'";
  s.append(p.string()).append("'");  // (GCC 12 warns, falsely, about "'" + std::string&&)
  return s;
}

/// Checks that every file of folder `reference` has a byte-identical twin of the same name in
/// `dir` (a resumed run's checkpoint against the uninterrupted run's).
inline void check_same_files(const std::filesystem::path& dir,
                             const std::filesystem::path& reference) {
  for (const auto& f : std::filesystem::directory_iterator(reference)) {
    INFO(f.path().filename());
    CHECK(file_bytes(dir / f.path().filename()) == file_bytes(f.path()));
  }
}

/// A fresh, empty scratch directory under the temporary directory, removed when the test process
/// exits (remove_at_exit).
inline std::filesystem::path scratch(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("apes-test-" + name);
  std::filesystem::remove_all(p);
  remove_at_exit(p);
  return p;
}

}  // namespace apes::test
