// apes::Error: the one exception type of apes (and apes::InputError, the kind of it that blames an
// input the user gave). Its message names what went wrong and where.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <version>
#if __has_include(<source_location>)
#include <source_location>
#endif

namespace apes {

#if defined(__cpp_lib_source_location)
using source_location = std::source_location;
#else
/// The caller's file and line where the standard library has no std::source_location (clang 14
/// with libstdc++ 12, which the fuzz targets of fuzz/ are built with; gcc and clang share
/// __builtin_FILE and __builtin_LINE).
struct source_location {
  static constexpr source_location current(const char* file = __builtin_FILE(),
                                           unsigned line = __builtin_LINE()) noexcept {
    source_location loc;
    loc.file_ = file;
    loc.line_ = line;
    return loc;
  }
  constexpr const char* file_name() const noexcept { return file_; }
  constexpr unsigned line() const noexcept { return line_; }

 private:
  const char* file_ = "";
  unsigned line_ = 0;
};
#endif

class Error : public std::runtime_error {
 public:
  /// `what` says what went wrong; `where` names the place: a config key, a file, a module.
  Error(std::string_view what, std::string_view where)
      : std::runtime_error(compose(what, where)), what_(what), where_(where) {}

  /// Without an explicit place, the place is the caller's source location.
  explicit Error(std::string_view what,
                 apes::source_location loc = apes::source_location::current())
      : Error(what, location(loc)) {}

  const std::string& problem() const noexcept { return what_; }
  const std::string& place() const noexcept { return where_; }

  static std::string location(const apes::source_location& loc) {
    std::string file = loc.file_name();
    if (auto pos = file.rfind("include/apes/"); pos != std::string::npos)
      file = file.substr(pos + 8);
    return file + ":" + std::to_string(loc.line());
  }

 private:
  static std::string compose(std::string_view what, std::string_view where) {
    std::string s(what);
    if (!where.empty()) {
      s += " (in ";
      s += where;
      s += ")";
    }
    return s;
  }
  std::string what_;
  std::string where_;
};

/// An apes::Error caused by an input the user gave: a file or folder that is missing, unreadable,
/// malformed, truncated, of another version or written for another env; a config key that is
/// unknown, of the wrong type or out of range; an output folder that cannot be written. The `apes`
/// command answers it with exit code 2, like a usage error; every other apes::Error is a run-time
/// failure (exit code 1).
class InputError : public Error {
 public:
  InputError(std::string_view what, std::string_view where) : Error(what, where) {}
};

/// Throws apes::Error(what) at the caller's location unless `ok`.
inline void check(bool ok, std::string_view what,
                  apes::source_location loc = apes::source_location::current()) {
  if (!ok) throw Error(what, loc);
}

}  // namespace apes
