// Files: atomic writes and whole-file reads, with errors that name the file.
//
// Atomic file writes: the bytes go to a temporary file in the destination's folder, which is
// flushed, synced and then renamed over the destination. A reader sees either the old file or the
// complete new one, never a partial write (rename is atomic within one file system on POSIX).
#pragma once

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <system_error>
#include <vector>

#if __has_include(<unistd.h>)
#include <unistd.h>
#define APES_HAVE_UNISTD 1
#endif

#include "apes/core/error.hpp"

namespace apes {

inline void write_file_atomically(const std::filesystem::path& path,
                                  std::span<const std::uint8_t> bytes) {
  namespace fs = std::filesystem;
  const std::string where = path.string();
  if (!path.has_filename()) throw Error("cannot write a file to a folder path", where);
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");

  // Appended, not `"." + std::string&&`, about which GCC 12 warns falsely (-Wrestrict).
  std::string stem = ".";
  stem += path.filename().string();
  stem += ".tmp-";
#ifdef APES_HAVE_UNISTD
  stem += std::to_string(static_cast<long long>(::getpid())) + "-";
#endif
  const auto nonce =
      static_cast<unsigned long long>(std::chrono::steady_clock::now().time_since_epoch().count());
  std::FILE* f = nullptr;
  fs::path tmp;
  int open_errno = 0;
  for (unsigned attempt = 0; attempt < 64 && f == nullptr; ++attempt) {
    tmp = dir / (stem + std::to_string(nonce + attempt));
    f = std::fopen(tmp.c_str(), "wbx");  // "x": fail rather than reuse an existing file
    if (f == nullptr) open_errno = errno;
  }
  if (f == nullptr)
    throw Error(
        "cannot create a temporary file in " + dir.string() + ": " + std::strerror(open_errno),
        where);

  bool ok = bytes.empty() || std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  ok = std::fflush(f) == 0 && ok;
#ifdef APES_HAVE_UNISTD
  ok = ::fsync(::fileno(f)) == 0 && ok;
#endif
  ok = std::fclose(f) == 0 && ok;
  std::error_code ec;
  if (!ok) {
    const int err = errno;
    fs::remove(tmp, ec);
    throw Error(std::string("writing the temporary file failed: ") + std::strerror(err), where);
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw Error("cannot move the temporary file into place: " + ec.message(), where);
  }
}

/// Reads a whole file; throws apes::InputError naming the file when it cannot.
inline std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path) {
  // A folder opens as a stream on Linux, and seeking to its end gives a huge offset on ext4
  // (its hash-tree end), which would be taken for the size: refuse folders first.
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status))
    throw InputError("cannot open the file for reading: no such file", path.string());
  if (std::filesystem::is_directory(status))
    throw InputError("cannot open the file for reading: it is a folder", path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open the file for reading", path.string());
  std::vector<std::uint8_t> bytes;
  in.seekg(0, std::ios::end);
  const auto end = in.tellg();
  if (end < 0) throw InputError("cannot determine the file's size", path.string());
  bytes.resize(static_cast<std::size_t>(end));
  in.seekg(0, std::ios::beg);
  if (!bytes.empty())
    in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!in) throw InputError("reading the file failed", path.string());
  return bytes;
}

}  // namespace apes
