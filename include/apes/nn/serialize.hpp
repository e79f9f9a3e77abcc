// Parameter (de)serialisation with nlohmann-json, stored as CBOR.
//
// A parameter file is one CBOR object:
//   { "format": "apes.parameters", "version": 1, "meta": {...},
//     "parameters": [ { "name": "mlp.0.weight", "rows": 4, "cols": 512, "dtype": "float32",
//                       "data": <byte string: rows*cols values, row-major, little-endian>,
//                       "fnv1a64": <64-bit FNV-1a checksum of the data bytes> }, ... ] }
// Weights are stored bit-exactly. Loading matches parameters by name and checks the format name,
// the version, every name, shape, data size and checksum before touching the model: on any
// mismatch it throws apes::InputError naming the file and the offending parameter and leaves the
// parameters unchanged. float32 data loads into double parameters and vice versa (converted).
// Saving is atomic (a temporary file in the same folder, flushed, synced, renamed).
//
// Needs nlohmann_json (CMake target nlohmann_json::nlohmann_json).
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <new>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/core/precompiled.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

inline constexpr std::string_view kParameterFormat = "apes.parameters";
inline constexpr std::int64_t kParameterFormatVersion = 1;

namespace detail {

template <class S>
constexpr std::string_view dtype_name() {
  static_assert(std::is_same_v<S, float> || std::is_same_v<S, double>,
                "parameter serialisation supports float and double");
  return std::is_same_v<S, float> ? "float32" : "float64";
}

template <class S>
using bits_t = std::conditional_t<sizeof(S) == 4, std::uint32_t, std::uint64_t>;

/// Row-major little-endian bytes of a matrix (independent of the host's byte order).
template <class S>
std::vector<std::uint8_t> to_bytes(const Matrix<S>& m) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(m.size()) * sizeof(S));
  const S* data = m.data();
  for (Index i = 0; i < m.size(); ++i) {
    const auto bits = std::bit_cast<bits_t<S>>(data[i]);
    for (std::size_t k = 0; k < sizeof(S); ++k)
      out[static_cast<std::size_t>(i) * sizeof(S) + k] = static_cast<std::uint8_t>(bits >> (8 * k));
  }
  return out;
}

template <class Stored, class S>
void from_bytes(std::span<const std::uint8_t> bytes, Matrix<S>& m) {
  S* data = m.data();
  for (Index i = 0; i < m.size(); ++i) {
    bits_t<Stored> bits = 0;
    for (std::size_t k = 0; k < sizeof(Stored); ++k)
      bits |= static_cast<bits_t<Stored>>(bytes[static_cast<std::size_t>(i) * sizeof(Stored) + k])
              << (8 * k);
    data[i] = static_cast<S>(std::bit_cast<Stored>(bits));
  }
}

template <ParameterRange R>
void check_unique_names(const R& params, std::string_view where) {
  std::map<std::string_view, int> seen;
  for (const auto* p : params) {
    if (p->name.empty()) throw Error("a parameter has an empty name", where);
    if (++seen[p->name] > 1) throw Error("two parameters are named '" + p->name + "'", where);
  }
}

inline const nlohmann::json& field(const nlohmann::json& obj, const char* key,
                                   const std::string& context, std::string_view where) {
  const auto it = obj.find(key);
  if (it == obj.end()) throw InputError(context + " has no \"" + key + "\" field", where);
  return *it;
}

inline std::int64_t integer_field(const nlohmann::json& obj, const char* key,
                                  const std::string& context, std::string_view where) {
  const auto& v = field(obj, key, context, where);
  if (!v.is_number_integer())
    throw InputError(context + ": \"" + key + "\" must be an integer, found " + v.type_name(),
                     where);
  return v.get<std::int64_t>();
}

inline const std::string& string_field(const nlohmann::json& obj, const char* key,
                                       const std::string& context, std::string_view where) {
  const auto& v = field(obj, key, context, where);
  if (!v.is_string())
    throw InputError(context + ": \"" + key + "\" must be a string, found " + v.type_name(), where);
  return v.get_ref<const std::string&>();
}

/// How deeply a parameter file's CBOR may nest (the format itself needs 3 levels plus the meta
/// object's). nlohmann's CBOR reader recurses once per level, so without a limit a corrupt file of
/// a few megabytes of nested arrays would overflow the stack.
inline constexpr std::size_t kMaxCborDepth = 64;

/// CBOR bytes of a JSON document.
APES_PRECOMPILED_FUNCTION std::vector<std::uint8_t> cbor_of(const nlohmann::json& doc);
/// Parses CBOR bytes strictly into a JSON document: a truncated, corrupt or absurdly nested
/// input (deeper than kMaxCborDepth) is an apes::InputError naming `where`.
APES_PRECOMPILED_FUNCTION nlohmann::json parse_cbor(std::span<const std::uint8_t> bytes,
                                                    std::string_view where);

}  // namespace detail

/// The file's JSON document for a parameter list (`meta` is stored verbatim).
template <ParameterRange R>
nlohmann::json parameters_to_json(const R& params,
                                  const nlohmann::json& meta = nlohmann::json::object()) {
  using S = parameter_scalar_t<R>;
  detail::check_unique_names(params, "parameters_to_json");
  nlohmann::json list = nlohmann::json::array();
  for (const auto* p : params) {
    auto bytes = detail::to_bytes(p->value);
    const std::uint64_t sum = apes::fnv1a64(bytes);
    list.push_back({{"name", p->name},
                    {"rows", static_cast<std::int64_t>(p->rows())},
                    {"cols", static_cast<std::int64_t>(p->cols())},
                    {"dtype", std::string(detail::dtype_name<S>())},
                    {"data", nlohmann::json::binary(std::move(bytes))},
                    {"fnv1a64", sum}});
  }
  return {{"format", std::string(kParameterFormat)},
          {"version", kParameterFormatVersion},
          {"meta", meta},
          {"parameters", std::move(list)}};
}

/// Loads a document made by parameters_to_json into `params` (matched by name). `where` names the
/// source (a file) in error messages. Returns the document's "meta" object. On error nothing is
/// changed.
template <class R>
requires MutableParameterRange<R> nlohmann::json parameters_from_json(const nlohmann::json& doc,
                                                                      R&& params,
                                                                      std::string_view where) {
  using S = parameter_scalar_t<R>;
  using detail::integer_field;
  using detail::string_field;
  detail::check_unique_names(params, where);
  if (!doc.is_object())
    throw InputError(std::string("not a parameter file: the top level is a ") + doc.type_name() +
                         ", expected an object",
                     where);
  const std::string& format = string_field(doc, "format", "the file", where);
  if (format != kParameterFormat)
    throw InputError("not a parameter file: format is '" + format + "', expected '" +
                         std::string(kParameterFormat) + "'",
                     where);
  const std::int64_t version = integer_field(doc, "version", "the file", where);
  if (version != kParameterFormatVersion)
    throw InputError("unsupported parameter file version " + std::to_string(version) +
                         " (this build reads version " + std::to_string(kParameterFormatVersion) +
                         ")",
                     where);
  const auto& list = detail::field(doc, "parameters", "the file", where);
  if (!list.is_array()) throw InputError("\"parameters\" must be an array", where);

  std::map<std::string, const nlohmann::json*, std::less<>> by_name;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const auto& e = list[i];
    const std::string context = "parameter entry " + std::to_string(i);
    if (!e.is_object()) throw InputError(context + " is not an object", where);
    const std::string& name = string_field(e, "name", context, where);
    if (!by_name.emplace(name, &e).second)
      throw InputError("the file holds parameter '" + name + "' twice", where);
  }

  // Decode everything first; commit only when every parameter checked out.
  std::vector<Matrix<S>> staged;
  staged.reserve(static_cast<std::size_t>(std::ranges::distance(params)));
  for (const auto* p : params) {
    const auto it = by_name.find(p->name);
    if (it == by_name.end())
      throw InputError("parameter '" + p->name + "' is missing from the file", where);
    const nlohmann::json& e = *it->second;
    const std::string context = "parameter '" + p->name + "'";
    const std::int64_t rows = integer_field(e, "rows", context, where);
    const std::int64_t cols = integer_field(e, "cols", context, where);
    if (rows != p->rows() || cols != p->cols())
      throw InputError(context + " has shape " + std::to_string(rows) + "x" + std::to_string(cols) +
                           " in the file, the model expects " + std::to_string(p->rows()) + "x" +
                           std::to_string(p->cols()),
                       where);
    const std::string& dtype = string_field(e, "dtype", context, where);
    std::size_t width = 0;
    if (dtype == "float32") {
      width = 4;
    } else if (dtype == "float64") {
      width = 8;
    } else {
      throw InputError(context + " has unknown dtype '" + dtype + "' (expected float32 or float64)",
                       where);
    }
    const auto& data = detail::field(e, "data", context, where);
    if (!data.is_binary())
      throw InputError(context + ": \"data\" must be a byte string, found " + data.type_name(),
                       where);
    const auto& bytes = data.get_binary();
    const std::size_t expected = static_cast<std::size_t>(rows * cols) * width;
    if (bytes.size() != expected)
      throw InputError(context + " holds " + std::to_string(bytes.size()) +
                           " bytes of data, expected " + std::to_string(expected),
                       where);
    const auto& sum = detail::field(e, "fnv1a64", context, where);
    if (!sum.is_number_unsigned() ||
        sum.get<std::uint64_t>() != apes::fnv1a64({bytes.data(), bytes.size()}))
      throw InputError(context + ": data checksum mismatch (the file is corrupt)", where);
    Matrix<S> m(p->rows(), p->cols());
    if (width == 4)
      detail::from_bytes<float>({bytes.data(), bytes.size()}, m);
    else
      detail::from_bytes<double>({bytes.data(), bytes.size()}, m);
    staged.push_back(std::move(m));
    by_name.erase(it);
  }
  if (!by_name.empty())
    throw InputError(
        "the file holds parameter '" + by_name.begin()->first + "' that the model does not have",
        where);
  std::size_t i = 0;
  for (auto* p : params) p->value = std::move(staged[i++]);
  const auto m = doc.find("meta");
  return m == doc.end() ? nlohmann::json::object() : *m;
}

/// CBOR bytes of a parameter list.
template <ParameterRange R>
std::vector<std::uint8_t> parameters_to_cbor(
    const R& params, const nlohmann::json& meta = nlohmann::json::object()) {
  return detail::cbor_of(parameters_to_json(params, meta));
}

/// Parses CBOR bytes (strictly; a truncated, corrupt or absurdly nested input is an
/// apes::InputError naming `where`)
/// and loads them into `params`. Returns the stored "meta" object.
template <class R>
requires MutableParameterRange<R> nlohmann::json parameters_from_cbor(
    std::span<const std::uint8_t> bytes, R&& params, std::string_view where) {
  return parameters_from_json(detail::parse_cbor(bytes, where), params, where);
}

/// Saves `params` (and `meta`) to `path` atomically.
template <ParameterRange R>
void save_parameters(const std::filesystem::path& path, const R& params,
                     const nlohmann::json& meta = nlohmann::json::object()) {
  const auto bytes = parameters_to_cbor(params, meta);
  write_file_atomically(path, bytes);
}

/// Loads `params` from `path`; see parameters_from_json for the checks. Returns the "meta" object.
template <class R>
requires MutableParameterRange<R> nlohmann::json load_parameters(const std::filesystem::path& path,
                                                                 R&& params) {
  const auto bytes = read_file_bytes(path);
  return parameters_from_cbor(bytes, params, path.string());
}

}  // namespace apes::nn

// The CBOR functions' definitions: inline here in a project that includes the headers only; this
// project's build compiles them once (APES_PRECOMPILED_TRAINERS, precompiled/io.cpp).
#ifndef APES_PRECOMPILED_TRAINERS
#include "apes/nn/serialize-inl.hpp"
#endif
