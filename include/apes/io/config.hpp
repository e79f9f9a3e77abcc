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
#include "apes/io/json_file.hpp"

namespace apes::io {

// ------------------------------------------------------------------------------------------------
// Field descriptions

/// One described member: its JSON key, the member pointer, a one-line doc and its constraints.
template <class T, class M, class... Cs>
struct Field {
  using owner_type = T;
  using member_type = M;
  std::string_view name;
  M T::*member;
  std::string_view doc;
  std::tuple<Cs...> constraints;
};

/// field("batch", &Stage1::batch, "whole episodes per update", positive{}).
template <class T, class M, class... Cs>
constexpr Field<T, M, Cs...> field(std::string_view name, M T::*member, std::string_view doc,
                                   Cs... constraints) {
  return {name, member, doc, std::tuple<Cs...>(std::move(constraints)...)};
}

/// The description of a struct you cannot edit (one from another layer), given from outside:
///   template <> struct apes::io::config_fields<apes::nn::MlpConfig> {
///     static auto fields() { return std::tuple{apes::io::field("in", &apes::nn::MlpConfig::in,
///     "input size"), ...}; }
///   };
template <class T>
struct config_fields;

/// The name table of an enum you cannot edit, given from outside:
///   template <> struct apes::io::enum_names_of<apes::nn::Activation> {
///     static constexpr auto names() { return apes::io::enum_table<apes::nn::Activation>({...}); }
///   };
template <class E>
struct enum_names_of;

/// A struct with a static fields() describing its members (or a config_fields specialisation).
template <class T>
concept Described = std::is_class_v<T> &&(
    requires { T::fields(); } || requires { config_fields<T>::fields(); });

namespace detail {
template <class Table, class E>  // Table first: it is the deduced type in `-> NameTable<E>`
concept NameTable = requires(const Table& t) {
  { t.begin()->first } -> std::convertible_to<E>;
  { t.begin()->second } -> std::convertible_to<std::string_view>;
};
}  // namespace detail

/// An enum with a name table: `constexpr auto enum_names(E)` found by ADL (declare it next to the
/// enum) or an enum_names_of<E> specialisation, returning a range of std::pair<E,
/// std::string_view> (see enum_table).
template <class E>
concept NamedEnum = std::is_enum_v<E> &&(
    requires(E e) {
      { enum_names(e) } -> detail::NameTable<E>;
    } ||
    requires {
      { enum_names_of<E>::names() } -> detail::NameTable<E>;
    });

/// The name table of a NamedEnum.
template <NamedEnum E>
constexpr auto names_of() {
  if constexpr (requires { enum_names_of<E>::names(); })
    return enum_names_of<E>::names();
  else
    return enum_names(E{});
}

/// enum_table<E>({{E::a, "a"}, {E::b, "b"}}): a constexpr name table for enum_names.
template <class E, std::size_t N>
constexpr std::array<std::pair<E, std::string_view>, N> enum_table(
    const std::pair<E, std::string_view> (&entries)[N]) {
  std::array<std::pair<E, std::string_view>, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = entries[i];
  return out;
}

/// The name of an enum value; throws apes::Error if the table has no name for it.
template <NamedEnum E>
std::string enum_name(E value) {
  for (const auto& [v, name] : names_of<E>())
    if (v == value) return std::string(name);
  throw Error(detail::cat("enum value ", std::to_string(static_cast<long long>(value)),
                          " has no name in its enum_names table"));
}

// ------------------------------------------------------------------------------------------------
// Constraints. Each has `bool check(const V&) const` (applicable to the types it accepts) and
// `std::string describe() const` ("> 0", "in [0, 1]").

namespace detail {

template <class A, class B>
constexpr bool less(const A& a, const B& b) {
  if constexpr (std::is_integral_v<A> && std::is_integral_v<B> && !std::is_same_v<A, bool> &&
                !std::is_same_v<B, bool>)
    return std::cmp_less(a, b);
  else
    return static_cast<long double>(a) < static_cast<long double>(b);
}

template <class V>
std::string number_text(const V& v) {
  if constexpr (std::is_floating_point_v<V>) {
    char buf[64];  // the shortest form that reads back as the same value
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
  } else {
    return std::to_string(v);
  }
}

}  // namespace detail

/// value > 0.
struct positive {
  template <class V>
  requires std::is_arithmetic_v<V> &&(!std::is_same_v<V, bool>)bool check(const V& v) const {
    return detail::less(0, v);
  }
  std::string describe() const { return "> 0"; }
};

/// value >= 0.
struct non_negative {
  template <class V>
  requires std::is_arithmetic_v<V> &&(!std::is_same_v<V, bool>)bool check(const V& v) const {
    return !detail::less(v, 0);
  }
  std::string describe() const { return ">= 0"; }
};

/// lo <= value <= hi.
template <class L, class H>
struct in_range {
  L lo;
  H hi;
  constexpr in_range(L l, H h) : lo(l), hi(h) {}
  template <class V>
  requires std::is_arithmetic_v<V> &&(!std::is_same_v<V, bool>)bool check(const V& v) const {
    return !detail::less(v, lo) && !detail::less(hi, v);
  }
  std::string describe() const {
    return detail::cat("in [", detail::number_text(lo), ", ", detail::number_text(hi), "]");
  }
};

/// value is one of the listed values: one_of{"adam", "sgd"} or one_of{1, 2, 4}.
template <class T>
struct one_of {
  std::vector<T> values;
  one_of(std::initializer_list<T> v) : values(v) {}
  template <class V>
  requires requires(const V& v, const T& t) {
    { v == t } -> std::convertible_to<bool>;
  }
  bool check(const V& v) const {
    return std::find(values.begin(), values.end(), v) != values.end();
  }
  std::string describe() const {
    std::string s = "one of ";
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (i) s += ", ";
      if constexpr (std::is_convertible_v<T, std::string_view>)
        s.append("\"").append(std::string_view(values[i])).append("\"");
      else
        s += detail::number_text(values[i]);
    }
    return s;
  }
};
one_of(std::initializer_list<const char*>)->one_of<std::string>;

/// A string or vector that is not empty.
struct non_empty {
  template <class V>
  requires requires(const V& v) {
    { v.empty() } -> std::convertible_to<bool>;
  }
  bool check(const V& v) const { return !v.empty(); }
  std::string describe() const { return "not empty"; }
};

/// Any predicate with a description: satisfies([](int v) { return v % 2 == 0; }, "even").
template <class F>
struct satisfies {
  F pred;
  std::string text;
  satisfies(F p, std::string t) : pred(std::move(p)), text(std::move(t)) {}
  template <class V>
  requires std::predicate<const F&, const V&>
  bool check(const V& v) const { return pred(v); }
  std::string describe() const { return text; }
};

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
// apes/methods/trainers.hpp), explicit instantiation declarations of the functions above for a
// config struct T that many units read and write (Stage1ConfigFile, Stage2ConfigFile), so that the
// binder's code for T is compiled once: the apes_trainers library writes the definitions,
// APES_IO_CONFIG_FUNCTIONS(template, T), in apps/trainers/io.cpp. Nothing in a project that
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
