// JSON files: strict reading with errors that name the file, the line and the column, and atomic
// writing (a temporary file in the same folder, flushed, synced, renamed over the target; see
// apes/core/file.hpp, which this reuses). A failed write leaves any existing file intact.
//
// Reading is stricter than nlohmann::json::parse in one way: an object that holds the same key
// twice is an error (nlohmann silently keeps the last one, which would let a typo-free but
// duplicated config key override the first without anyone noticing).
//
// Needs nlohmann_json (CMake target nlohmann_json::nlohmann_json).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/core/precompiled.hpp"

// The four file functions at the end (parse_json, read_json, json_text, write_json) are declared
// here and defined in json_file-inl.hpp (APES_PRECOMPILED_FUNCTION, apes/core/precompiled.hpp): a
// project that includes the headers only gets them inline, as this header includes
// json_file-inl.hpp; this project's own build compiles them once (precompiled/io.cpp), since
// nlohmann's parser and serialiser cost about 3 s of CPU in each unit that compiles them
// (docs/performance.md, "Compile time").

namespace apes::io {

/// How deeply parse_json lets objects and arrays nest. Every apes file nests a few levels; the
/// limit keeps the recursive parts of nlohmann::json (dump, copy, compare) far from the stack's end
/// whatever a file holds.
inline constexpr std::size_t kMaxJsonDepth = 256;

namespace detail {

/// Concatenates strings by appending only. (GCC 12 warns, falsely, about `"text" + std::string&&`,
/// which libstdc++ implements as insert(0, ...); building messages this way avoids it.)
template <class... Parts>
std::string cat(const Parts&... parts) {
  std::string s;
  s.reserve((std::string_view(parts).size() + ... + 0));
  (s.append(std::string_view(parts)), ...);
  return s;
}

/// 1-based line and column of byte offset `byte` in `text` (a byte past the end counts as the end).
inline std::pair<std::size_t, std::size_t> line_column(std::string_view text, std::size_t byte) {
  if (byte > text.size()) byte = text.size();
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < byte; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

/// nlohmann's parse_error text without its "[json.exception...] parse error at line L, column C: "
/// prefix (we print our own position, computed from the byte offset).
inline std::string parse_error_reason(const std::string& what) {
  const auto col = what.find("column ");
  if (col != std::string::npos) {
    const auto colon = what.find(": ", col);
    if (colon != std::string::npos) return what.substr(colon + 2);
  }
  const auto colon = what.find(": ");
  return colon == std::string::npos ? what : what.substr(colon + 2);
}

/// Tracks the key path while nlohmann parses, to report duplicate keys by their dotted path.
class DuplicateKeyCheck {
 public:
  explicit DuplicateKeyCheck(std::string where) : where_(std::move(where)) {}

  bool operator()(int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    (void)depth;
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        if (stack_.size() >= kMaxJsonDepth)
          throw InputError(cat("the JSON nests deeper than ", std::to_string(kMaxJsonDepth),
                               " levels (objects and arrays in one another)"),
                           where_);
        stack_.push_back(Frame{event == E::array_start, {}, {}, 0});
        break;
      case E::key: {
        Frame& f = stack_.back();
        const std::string& key = parsed.get_ref<const std::string&>();
        if (!f.keys.insert(key).second)
          throw InputError(
              cat("duplicate key \"", path_with(key), "\" (a JSON object may hold a key once)"),
              where_);
        f.key = key;
        break;
      }
      case E::object_end:
      case E::array_end:
        stack_.pop_back();
        element_done();
        break;
      case E::value:
        element_done();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool array;
    std::set<std::string, std::less<>> keys;
    std::string key;
    std::size_t index;
  };
  void element_done() {
    if (!stack_.empty() && stack_.back().array) ++stack_.back().index;
  }
  std::string path_with(const std::string& leaf) const {
    std::string p;
    for (std::size_t i = 0; i + 1 < stack_.size(); ++i) {
      const Frame& f = stack_[i];
      if (f.array) {
        p.append("[").append(std::to_string(f.index)).append("]");
      } else {
        if (!p.empty()) p.append(".");
        p.append(f.key);
      }
    }
    if (!p.empty()) p.append(".");
    p.append(leaf);
    return p;
  }
  std::string where_;
  std::vector<Frame> stack_;
};

}  // namespace detail

/// Parses JSON text strictly. `where` names the source (a file) in error messages. Malformed text
/// is an apes::InputError giving the line and column; text that ends early says so; a duplicate
/// key names its dotted path; objects and arrays may nest kMaxJsonDepth levels.
APES_PRECOMPILED_FUNCTION nlohmann::json parse_json(std::string_view text, std::string_view where);

/// Reads and parses a JSON file; see parse_json. A missing or unreadable file is an
/// apes::InputError naming the file.
APES_PRECOMPILED_FUNCTION nlohmann::json read_json(const std::filesystem::path& path);

/// The text write_json writes: `json.dump(indent)` plus a final newline (indent < 0: one line).
/// Invalid UTF-8 in a string is an apes::Error naming `where`.
APES_PRECOMPILED_FUNCTION std::string json_text(const nlohmann::json& json, int indent,
                                                std::string_view where);

/// Writes `json` to `path` atomically (temporary file in the same folder, flush, fsync, rename).
/// On any failure an apes::Error names the path and the system error, and an existing file at
/// `path` is left as it was.
APES_PRECOMPILED_FUNCTION void write_json(const std::filesystem::path& path,
                                          const nlohmann::json& json, int indent = 2);

}  // namespace apes::io

#ifndef APES_PRECOMPILED_TRAINERS
#include "apes/io/json_file-inl.hpp"
#endif
