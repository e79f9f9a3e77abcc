// Test support: read and write whole files.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

namespace apes::test {

/// A file's bytes ("" when it cannot be read).
inline std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Writes `text` to `p`, replacing what was there.
inline void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

/// Removes `p` (a test's scratch folder) when the test process exits normally, so the temporary
/// folder does not fill up over runs; a crashed process leaves it to inspect, and so does any
/// process with APES_TEST_KEEP set.
inline void remove_at_exit(const std::filesystem::path& p) {
  static struct Registry {
    std::vector<std::filesystem::path> paths;
    ~Registry() {
      if (std::getenv("APES_TEST_KEEP") != nullptr) return;
      for (const auto& q : paths) {
        std::error_code ec;
        std::filesystem::remove_all(q, ec);
      }
    }
  } registry;
  registry.paths.push_back(p);
}

}  // namespace apes::test
