// The binder behind io/config.hpp's functions: type names, error messages, reading and writing
// one value, one struct. Part of io/config.hpp: included by it, never on its own.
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
#include "apes/io/config_fields.hpp"
#include "apes/io/json_file.hpp"

namespace apes::io {

// ------------------------------------------------------------------------------------------------
// Implementation

namespace detail {

template <class T>
struct is_vector : std::false_type {};
template <class T, class A>
struct is_vector<std::vector<T, A>> : std::true_type {};

template <class T>
struct is_field : std::false_type {};
template <class T, class M, class... Cs>
struct is_field<Field<T, M, Cs...>> : std::true_type {};

template <class V>
constexpr bool is_integer_v =
    std::is_integral_v<V> && !std::is_same_v<V, bool> && !std::is_same_v<V, char>;

/// Whether V is something this binder reads and writes (checked with a readable static_assert).
template <class V>
constexpr bool supported() {
  if constexpr (std::is_same_v<V, bool> || is_integer_v<V> || std::is_floating_point_v<V> ||
                std::is_same_v<V, std::string> || NamedEnum<V> || Described<V>)
    return true;
  else if constexpr (is_vector<V>::value)
    return supported<typename V::value_type>();
  else
    return false;
}

template <class V>
std::string integer_type_name() {
  return cat(std::is_signed_v<V> ? "int" : "uint", std::to_string(8 * sizeof(V)));
}

template <class V>
std::string type_name();

/// "integers (int32)", "numbers", ... (for "an array of ...").
template <class V>
std::string plural_type_name() {
  if constexpr (std::is_same_v<V, bool>)
    return "booleans";
  else if constexpr (is_integer_v<V>)
    return cat("integers (", integer_type_name<V>(), ")");
  else if constexpr (std::is_floating_point_v<V>)
    return "numbers";
  else if constexpr (std::is_same_v<V, std::string>)
    return "strings";
  else if constexpr (NamedEnum<V>)
    return cat("names, each ", type_name<V>());
  else if constexpr (Described<V>)
    return "objects";
  else if constexpr (is_vector<V>::value)
    return cat("arrays of ", plural_type_name<typename V::value_type>());
  else
    return "?";
}

/// "an integer (int32)", "a number", "a string", "an array of integers (int32)" ...
template <class V>
std::string type_name() {
  if constexpr (std::is_same_v<V, bool>)
    return "a boolean";
  else if constexpr (is_integer_v<V>)
    return cat("an integer (", integer_type_name<V>(), ")");
  else if constexpr (std::is_floating_point_v<V>)
    return "a number";
  else if constexpr (std::is_same_v<V, std::string>)
    return "a string";
  else if constexpr (NamedEnum<V>) {
    std::string s = "one of";
    bool first = true;
    for (const auto& entry : names_of<V>()) {
      s += first ? " \"" : ", \"";
      s.append(std::string_view(entry.second)).append("\"");
      first = false;
    }
    return s;
  } else if constexpr (Described<V>)
    return "an object";
  else if constexpr (is_vector<V>::value)
    return cat("an array of ", plural_type_name<typename V::value_type>());
  else
    return "?";
}

/// JSON text of a value for an error message: invalid UTF-8 in a string (which an override's
/// text may hold) is shown as U+FFFD instead of making dump() throw.
inline std::string text_of(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

/// A short description of a JSON value for error messages: `a string "abc"`, `a number 1.5`.
inline std::string found(const nlohmann::json& j) {
  auto shorten = [](std::string s) {
    if (s.size() > 48) s = cat(std::string_view(s).substr(0, 45), "...");
    return s;
  };
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return "null";
    case nlohmann::json::value_t::boolean:
      return cat("a boolean ", j.get<bool>() ? "true" : "false");
    case nlohmann::json::value_t::string:
      return cat("a string ", shorten(text_of(j)));
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
      return cat("an integer ", text_of(j));
    case nlohmann::json::value_t::number_float:
      return cat("a number ", text_of(j));
    case nlohmann::json::value_t::array:
      return cat("an array ", shorten(text_of(j)));
    case nlohmann::json::value_t::object:
      return cat("an object ", shorten(text_of(j)));
    default:
      return cat("a ", j.type_name());
  }
}

inline std::string join_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : cat(parent, ".", key);
}

inline std::string in_quotes(std::string_view path) { return cat("\"", path, "\""); }

inline std::string indexed(std::string_view path, std::size_t i) {
  return cat(path, "[", std::to_string(i), "]");
}

/// Levenshtein distance (for "did you mean").
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] =
          std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

template <Described T>
auto raw_fields() {
  if constexpr (requires { config_fields<T>::fields(); })
    return config_fields<T>::fields();
  else
    return T::fields();
}

template <Described T>
auto fields_of() {
  using Tuple = decltype(raw_fields<T>());
  static_assert(
      []<std::size_t... I>(std::index_sequence<I...>) {
        return (is_field<std::remove_cvref_t<std::tuple_element_t<I, Tuple>>>::value && ...);
      }(std::make_index_sequence<std::tuple_size_v<Tuple>>{}),
      "T::fields() must return a std::tuple of apes::io::field(...) entries");
  return raw_fields<T>();
}

/// Checks that a description names each key once and uses no '.', '[' or '=' in names.
template <Described T>
void check_description(const std::string& path) {
  const auto fs = fields_of<T>();
  std::vector<std::string_view> names;
  std::apply([&](const auto&... f) { (names.push_back(f.name), ...); }, fs);
  const std::string owner = path.empty() ? std::string("the top level") : in_quotes(path);
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty() || names[i].find_first_of(".[]=") != std::string_view::npos)
      throw Error(cat("config description of ", owner, " has an invalid key name \"", names[i],
                      "\" (empty, or holds '.', '[', ']' or '=')"));
    for (std::size_t k = 0; k < i; ++k)
      if (names[i] == names[k])
        throw Error(cat("config description of ", owner, " names key \"", names[i], "\" twice"));
  }
}

template <class V>
nlohmann::json write_value(const V& v);

template <Described T>
nlohmann::json write_struct(const T& cfg) {
  nlohmann::json out = nlohmann::json::object();
  std::apply(
      [&](const auto&... f) { ((out[std::string(f.name)] = write_value(cfg.*(f.member))), ...); },
      fields_of<T>());
  return out;
}

template <class V>
nlohmann::json write_value(const V& v) {
  static_assert(
      supported<V>(),
      "apes::io config: unsupported member type (use bool, an integer, float, double, "
      "std::string, an enum with enum_names, std::vector of those, or a described struct)");
  if constexpr (std::is_same_v<V, bool>) {
    return v;
  } else if constexpr (is_integer_v<V>) {
    return v;
  } else if constexpr (std::is_same_v<V, float>) {
    // The float's shortest decimal form, so 3e-4f is saved as 0.0003, not 0.0003000000142492354.
    const std::string text = number_text(v);
    return std::strtod(text.c_str(), nullptr);
  } else if constexpr (std::is_floating_point_v<V>) {
    return static_cast<double>(v);
  } else if constexpr (std::is_same_v<V, std::string>) {
    return v;
  } else if constexpr (NamedEnum<V>) {
    return enum_name(v);
  } else if constexpr (Described<V>) {
    return write_struct(v);
  } else {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& e : v) arr.push_back(write_value(e));
    return arr;
  }
}

struct Context {
  std::string where;
  [[noreturn]] void fail(const std::string& what) const { throw InputError(what, where); }
  [[noreturn]] void wrong_type(const std::string& path, const std::string& expected,
                               const nlohmann::json& j) const {
    fail(cat(in_quotes(path), " must be ", expected, ", found ", found(j)));
  }
};

template <class V>
void read_value(const nlohmann::json& j, V& out, const std::string& path, const Context& ctx);

template <Described T>
void read_struct(const nlohmann::json& j, T& cfg, const std::string& path, const Context& ctx);

template <class V>
void read_integer(const nlohmann::json& j, V& out, const std::string& path, const Context& ctx) {
  const auto range_error = [&](const std::string& value) {
    ctx.fail(cat(in_quotes(path), " is ", value, ", but must be an integer from ",
                 std::to_string(std::numeric_limits<V>::min()), " to ",
                 std::to_string(std::numeric_limits<V>::max()), " (", integer_type_name<V>(), ")"));
  };
  if (j.is_number_unsigned()) {
    const auto u = j.get<std::uint64_t>();
    if (!std::in_range<V>(u)) range_error(text_of(j));
    out = static_cast<V>(u);
  } else if (j.is_number_integer()) {
    const auto s = j.get<std::int64_t>();
    if (!std::in_range<V>(s)) range_error(text_of(j));
    out = static_cast<V>(s);
  } else if (j.is_number_float()) {
    const double d = j.get<double>();
    if (!std::isfinite(d) || d != std::trunc(d)) ctx.wrong_type(path, type_name<V>(), j);
    constexpr double two63 = 9223372036854775808.0, two64 = 18446744073709551616.0;
    if (d < 0) {
      if (d < -two63) range_error(text_of(j));
      const auto s = static_cast<std::int64_t>(d);
      if (!std::in_range<V>(s)) range_error(text_of(j));
      out = static_cast<V>(s);
    } else {
      if (d >= two64) range_error(text_of(j));
      const auto u = static_cast<std::uint64_t>(d);
      if (!std::in_range<V>(u)) range_error(text_of(j));
      out = static_cast<V>(u);
    }
  } else {
    ctx.wrong_type(path, type_name<V>(), j);
  }
}

template <class V>
void read_value(const nlohmann::json& j, V& out, const std::string& path, const Context& ctx) {
  static_assert(
      supported<V>(),
      "apes::io config: unsupported member type (use bool, an integer, float, double, "
      "std::string, an enum with enum_names, std::vector of those, or a described struct)");
  if constexpr (std::is_same_v<V, bool>) {
    if (!j.is_boolean()) ctx.wrong_type(path, type_name<V>(), j);
    out = j.get<bool>();
  } else if constexpr (is_integer_v<V>) {
    read_integer(j, out, path, ctx);
  } else if constexpr (std::is_floating_point_v<V>) {
    if (!j.is_number()) ctx.wrong_type(path, type_name<V>(), j);
    const double d = j.get<double>();
    if (!std::isfinite(d)) ctx.wrong_type(path, "a finite number", j);
    if (std::abs(d) > static_cast<double>(std::numeric_limits<V>::max()))
      ctx.fail(cat(in_quotes(path), " is ", text_of(j), ", which is outside the range of ",
                   std::is_same_v<V, float> ? "float" : "double"));
    out = static_cast<V>(d);
  } else if constexpr (std::is_same_v<V, std::string>) {
    if (!j.is_string()) ctx.wrong_type(path, type_name<V>(), j);
    out = j.get<std::string>();
  } else if constexpr (NamedEnum<V>) {
    if (!j.is_string()) ctx.wrong_type(path, type_name<V>(), j);
    const auto& s = j.get_ref<const std::string&>();
    std::string_view best;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    for (const auto& [value, name] : names_of<V>()) {
      if (std::string_view(name) == s) {
        out = value;
        return;
      }
      const std::size_t d = edit_distance(s, name);
      if (d < best_d) best_d = d, best = name;
    }
    std::string msg = cat(in_quotes(path), " is ", text_of(j), ", but must be ", type_name<V>());
    if (!best.empty()) msg.append(" (did you mean \"").append(best).append("\"?)");
    ctx.fail(msg);
  } else if constexpr (Described<V>) {
    read_struct(j, out, path, ctx);
  } else {
    using E = typename V::value_type;
    if (!j.is_array()) ctx.wrong_type(path, type_name<V>(), j);
    V result;
    result.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
      E e{};
      read_value(j[i], e, indexed(path, i), ctx);
      result.push_back(std::move(e));
    }
    out = std::move(result);
  }
}

template <class C, class V>
concept ConstraintFor = requires(const C& c, const V& v) {
  { c.check(v) } -> std::convertible_to<bool>;
  { c.describe() } -> std::convertible_to<std::string>;
};

/// How a value appears in a constraint message.
template <class V>
std::string value_text(const V& v) {
  if constexpr (std::is_same_v<V, bool>)
    return v ? "true" : "false";
  else if constexpr (std::is_arithmetic_v<V>)
    return number_text(v);
  else if constexpr (std::is_same_v<V, std::string>)
    return text_of(nlohmann::json(v));
  else if constexpr (NamedEnum<V>)
    return in_quotes(enum_name(v));
  else
    return text_of(write_value(v));
}

template <class C, class V>
void apply_constraint(const C& c, const V& v, const std::string& path, const Context& ctx) {
  if constexpr (ConstraintFor<C, V>) {
    if (!c.check(v))
      ctx.fail(cat(in_quotes(path), " is ", value_text(v), ", but must be ", c.describe()));
  } else if constexpr (is_vector<V>::value) {
    static_assert(ConstraintFor<C, typename V::value_type>,
                  "apes::io::field: a constraint does not apply to this member's type");
    for (std::size_t i = 0; i < v.size(); ++i) apply_constraint(c, v[i], indexed(path, i), ctx);
  } else {
    static_assert(ConstraintFor<C, V>,
                  "apes::io::field: a constraint does not apply to this member's type");
  }
}

template <class T>
concept HasValidate = requires(const T& t) {
  { t.validate() } -> std::convertible_to<std::optional<std::string>>;
};

template <Described T>
void read_struct(const nlohmann::json& j, T& cfg, const std::string& path, const Context& ctx) {
  check_description<T>(path);
  if (!j.is_object())
    ctx.wrong_type(path.empty() ? std::string("the config") : path, "an object", j);
  const auto fs = fields_of<T>();
  for (const auto& item : j.items()) {
    // Not a structured binding: clang before 16 cannot capture one in the lambdas below.
    const std::string& key = item.key();
    const nlohmann::json& value = item.value();
    bool matched = false;
    std::apply(
        [&](const auto&... f) {
          const auto one = [&](const auto& fd) {
            if (matched || fd.name != key) return;
            matched = true;
            const std::string sub = join_path(path, fd.name);
            auto& member = cfg.*(fd.member);
            read_value(value, member, sub, ctx);
            std::apply([&](const auto&... c) { (apply_constraint(c, member, sub, ctx), ...); },
                       fd.constraints);
          };
          (one(f), ...);
        },
        fs);
    if (!matched) {
      std::string_view best;
      std::size_t best_d = std::numeric_limits<std::size_t>::max();
      std::apply(
          [&](const auto&... f) {
            const auto consider = [&](std::string_view name) {
              const std::size_t d = edit_distance(key, name);
              if (d < best_d) best_d = d, best = name;
            };
            (consider(f.name), ...);
          },
          fs);
      std::string msg = cat("unknown key ", in_quotes(join_path(path, key)));
      if (best.empty())
        msg += " (no keys are valid here)";
      else
        msg.append("; did you mean ").append(in_quotes(join_path(path, best))).append("?");
      ctx.fail(msg);
    }
  }
  if constexpr (HasValidate<T>) {
    if (const std::optional<std::string> problem = cfg.validate())
      ctx.fail(path.empty() ? cat("invalid config: ", *problem)
                            : cat("invalid ", in_quotes(path), ": ", *problem));
  }
}

/// Kind of the member a dotted key names (for set_override: strings need no quotes).
enum class LeafKind { unknown, text, other };

template <Described T>
LeafKind leaf_kind(std::span<const std::string> segments) {
  LeafKind kind = LeafKind::unknown;
  if (segments.empty()) return kind;
  std::apply(
      [&](const auto&... f) {
        const auto one = [&](const auto& fd) {
          if (kind != LeafKind::unknown || fd.name != segments[0]) return;
          using M = typename std::remove_cvref_t<decltype(fd)>::member_type;
          if (segments.size() == 1) {
            kind =
                (std::is_same_v<M, std::string> || NamedEnum<M>) ? LeafKind::text : LeafKind::other;
          } else if constexpr (Described<M>) {
            kind = leaf_kind<M>(segments.subspan(1));
          }
        };
        (one(f), ...);
      },
      fields_of<T>());
  return kind;
}

template <Described T>
void describe_into(const T& cfg, const std::string& path, auto& rows);

}  // namespace detail

}  // namespace apes::io
