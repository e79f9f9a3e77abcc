// apes::Error: the one exception type of apes. Its message names what went wrong and where.
#pragma once

#include <source_location>
#include <stdexcept>
#include <string>
#include <string_view>

namespace apes {

class Error : public std::runtime_error {
 public:
  /// `what` says what went wrong; `where` names the place: a config key, a file, a module.
  Error(std::string_view what, std::string_view where)
      : std::runtime_error(compose(what, where)), what_(what), where_(where) {}

  /// Without an explicit place, the place is the caller's source location.
  explicit Error(std::string_view what, std::source_location loc = std::source_location::current())
      : Error(what, location(loc)) {}

  const std::string& problem() const noexcept { return what_; }
  const std::string& place() const noexcept { return where_; }

  static std::string location(const std::source_location& loc) {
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

/// Throws apes::Error(what) at the caller's location unless `ok`.
inline void check(bool ok, std::string_view what,
                  std::source_location loc = std::source_location::current()) {
  if (!ok) throw Error(what, loc);
}

}  // namespace apes
