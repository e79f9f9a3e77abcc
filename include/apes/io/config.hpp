// Strict binding between plain C++ config structs and JSON, from one description per struct.
//
// A struct describes itself with a static `fields()` returning a tuple of apes::io::field entries:
//
//   enum class Prior { none, state, history };
//   constexpr auto enum_names(Prior) {  // found by ADL; one name per value
//     return apes::io::enum_table<Prior>({{Prior::none, "none"}, {Prior::state, "state"},
//                                         {Prior::history, "history"}});
//   }
//   struct Stage1 {
//     std::int32_t batch = 32;
//     double lr = 3e-4;
//     Prior prior = Prior::history;
//     std::vector<std::int32_t> hidden{256, 256};
//     static auto fields() {
//       using namespace apes::io;
//       return std::tuple{
//           field("batch", &Stage1::batch, "whole episodes per update", positive{}),
//           field("lr", &Stage1::lr, "Adam learning rate", in_range(0.0, 1.0)),
//           field("prior", &Stage1::prior, "which prior to train"),
//           field("hidden", &Stage1::hidden, "hidden layer widths", non_empty{}, positive{})};
//     }
//     // Optional: cross-field checks, run after every overlay. Return a problem or nothing.
//     std::optional<std::string> validate() const;
//   };
//   struct Config { Stage1 stage1; static auto fields() { ... field("stage1", &Config::stage1,
//   "...") ... } };
//
// From that one description:
//   nlohmann::json to_json(const T&)                       every key, nested structs as objects
//   void from_json(const nlohmann::json&, T&, where)       overlay: only given keys change
//   void load_config(path, T&)                             overlay a JSON file onto T
//   void save_config(path, const T&)                       atomic write of to_json(T)
//   void set_override(T&, "stage1.batch=32", where)        one dotted command-line override
//   void apply_overrides(T&, span<const string>, where)    several, in order
//   std::vector<KeyDoc> describe(const T&)                 every dotted key: type, default, doc
//
// Every error is an apes::InputError (an apes::Error) whose message names the full dotted key
// ("stage1.hidden[1]") and whose place is the file (or the override). An unknown key names the
// closest valid key; a wrong type names the expected type and what was found; a constraint
// violation names the value and the allowed range. from_json is all-or-nothing: on error the target
// struct is unchanged.
//
// Supported member types: bool, integers (a JSON number with a fractional part or outside the
// type's range is rejected; an integral float such as 1e6 is accepted), float and double (any
// finite number within range; integers are accepted), std::string, enums with an enum_names
// table, std::vector of any supported type (a JSON array replaces the whole vector; elements that
// are described structs start from their default-constructed value), and nested described
// structs (a JSON object overlays the member, key by key).
//
// A struct or enum of another layer (which io/ may not edit) is described from outside by
// specialising apes::io::config_fields<T> (a static fields()) or apes::io::enum_names_of<E> (a
// static names()).
//
// Constraints (any number per field, checked after reading): positive, non_negative,
// in_range(lo, hi) (inclusive), one_of{...}, non_empty (strings, vectors), satisfies(pred, "text").
// A constraint that does not apply to a vector applies to each of its elements.
//
// The description language (field, the constraints, enum tables) is io/config_fields.hpp; the
// binder behind these functions is io/config_detail.hpp.
//
// Needs nlohmann_json (CMake target nlohmann_json::nlohmann_json).
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/io/config_detail.hpp"
#include "apes/io/config_fields.hpp"
#include "apes/io/json_file.hpp"

namespace apes::io {

// ------------------------------------------------------------------------------------------------
// Public API

/// Every key of `cfg` as JSON (nested described structs as objects, enums by name).
template <Described T>
nlohmann::json to_json(const T& cfg) {
  detail::check_description<T>("");
  return detail::write_struct(cfg);
}

/// Overlays `j` onto `cfg`: keys present in `j` change, the rest keep their (preset) values.
/// `where` names the source in error messages (a file, "command line"). On any error (unknown key,
/// wrong type, out-of-range value, failed constraint or validate()) throws apes::Error and leaves
/// `cfg` unchanged.
template <Described T>
void from_json(const nlohmann::json& j, T& cfg, std::string_view where = "config") {
  T staged = cfg;
  detail::read_struct(j, staged, "", detail::Context{std::string(where)});
  cfg = std::move(staged);
}

/// `preset` overlaid with `j` (see from_json).
template <Described T>
T overlay(const T& preset, const nlohmann::json& j, std::string_view where = "config") {
  T out = preset;
  from_json(j, out, where);
  return out;
}

/// Overlays the JSON file at `path` onto `cfg` (see from_json). Errors name the file: missing,
/// empty, truncated, malformed (with line and column), duplicate keys, and every from_json error.
template <Described T>
void load_config(const std::filesystem::path& path, T& cfg) {
  from_json(read_json(path), cfg, path.string());
}

/// Writes to_json(cfg) to `path` atomically (see write_json).
template <Described T>
void save_config(const std::filesystem::path& path, const T& cfg, int indent = 2) {
  write_json(path, to_json(cfg), indent);
}

/// Applies one command-line override "dotted.key=value" to `cfg`, as strictly as a file: an
/// unknown key names the closest valid one, a wrong type or range is an error. The value is JSON
/// (32, 0.5, true, [256, 256], {"batch": 8}); for string and enum keys it may be written without
/// quotes (method=apes-h20). `where` names the source in error messages; the override text is
/// appended to it. On error `cfg` is unchanged.
template <Described T>
void set_override(T& cfg, std::string_view assignment, std::string_view where = "command line") {
  const std::string place = detail::cat(where, ": ", assignment);
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos)
    throw InputError("an override must look like key=value (for example stage1.batch=32)", place);
  const std::string_view key = assignment.substr(0, eq);
  const std::string_view text = assignment.substr(eq + 1);
  std::vector<std::string> segments;
  for (std::size_t start = 0;;) {
    const auto dot = key.find('.', start);
    segments.emplace_back(
        key.substr(start, dot == std::string_view::npos ? key.npos : dot - start));
    if (segments.back().empty())
      throw InputError(detail::cat("the override's key \"", key, "\" has an empty part"), place);
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  nlohmann::json value;
  const auto kind = detail::leaf_kind<T>(segments);
  if (kind == detail::LeafKind::text && !(text.size() >= 2 && text.front() == '"')) {
    value = std::string(text);
  } else {
    // The same depth limit and duplicate-key check as a file (see parse_json).
    value = nlohmann::json::parse(text.begin(), text.end(), detail::DuplicateKeyCheck(place),
                                  /*allow_exceptions=*/false);
    // Not JSON: pass the text on as a string, so the binder reports the expected type.
    if (value.is_discarded()) value = std::string(text);
  }
  nlohmann::json patch = std::move(value);
  for (auto it = segments.rbegin(); it != segments.rend(); ++it)
    patch = nlohmann::json::object({{*it, std::move(patch)}});
  from_json(patch, cfg, place);
}

/// Applies overrides in order (all or nothing: on error `cfg` is unchanged).
template <Described T>
void apply_overrides(T& cfg, std::span<const std::string> assignments,
                     std::string_view where = "command line") {
  T staged = cfg;
  for (const auto& a : assignments) set_override(staged, a, where);
  cfg = std::move(staged);
}

/// One row of a config's documentation.
struct KeyDoc {
  std::string key;                       // dotted path, "stage1.batch"
  std::string type;                      // "an integer (int32)"
  nlohmann::json value;                  // the value in the described instance (the default)
  std::string doc;                       // the field's doc string
  std::vector<std::string> constraints;  // "> 0", "in [0, 1]"
};

/// Every leaf key of `cfg` (nested structs flattened to dotted keys), in declaration order.
template <Described T>
std::vector<KeyDoc> describe(const T& cfg) {
  std::vector<KeyDoc> rows;
  detail::describe_into(cfg, "", rows);
  return rows;
}

namespace detail {
template <Described T>
void describe_into(const T& cfg, const std::string& path, auto& rows) {
  check_description<T>(path);
  std::apply(
      [&](const auto&... f) {
        const auto one = [&](const auto& fd) {
          using M = typename std::remove_cvref_t<decltype(fd)>::member_type;
          const std::string sub = join_path(path, fd.name);
          if constexpr (Described<M>) {
            describe_into(cfg.*(fd.member), sub, rows);
          } else {
            KeyDoc row{sub, type_name<M>(), write_value(cfg.*(fd.member)), std::string(fd.doc), {}};
            std::apply([&](const auto&... c) { (row.constraints.push_back(c.describe()), ...); },
                       fd.constraints);
            rows.push_back(std::move(row));
          }
        };
        (one(f), ...);
      },
      fields_of<T>());
}
}  // namespace detail

}  // namespace apes::io

// APES_IO_PRECOMPILED_CONFIG(T): in this project's own build (APES_PRECOMPILED_TRAINERS, see
// apes/paper/corridor.hpp), explicit instantiation declarations of the functions above for a
// config struct T that many units read and write (Stage1Config, Stage2Config), so that the
// binder's code for T is compiled once: the apes_precompiled library writes the definitions,
// APES_IO_CONFIG_FUNCTIONS(template, T), in precompiled/io.cpp. Nothing in a project that
// includes the headers only.
#define APES_IO_CONFIG_FUNCTIONS(KEYWORD, T)                                           \
  KEYWORD nlohmann::json to_json<T>(const T&);                                         \
  KEYWORD void from_json<T>(const nlohmann::json&, T&, std::string_view);              \
  KEYWORD void load_config<T>(const std::filesystem::path&, T&);                       \
  KEYWORD void save_config<T>(const std::filesystem::path&, const T&, int);            \
  KEYWORD void set_override<T>(T&, std::string_view, std::string_view);                \
  KEYWORD void apply_overrides<T>(T&, std::span<const std::string>, std::string_view); \
  KEYWORD std::vector<KeyDoc> describe<T>(const T&);
#ifdef APES_PRECOMPILED_TRAINERS
#define APES_IO_PRECOMPILED_CONFIG(T) APES_IO_CONFIG_FUNCTIONS(extern template, T)
#else
#define APES_IO_PRECOMPILED_CONFIG(T)
#endif
