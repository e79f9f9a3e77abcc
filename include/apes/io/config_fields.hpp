// The description language of io/config.hpp: field() entries, enum name tables, the Described
// and NamedEnum concepts and the constraints (positive, in_range, one_of, ...). io/config.hpp
// explains how a struct describes itself; this header is what that description is made of.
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

}  // namespace apes::io
