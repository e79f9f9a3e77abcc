// The definitions of the CBOR functions that apes/nn/serialize.hpp declares. Not for including on
// its own: serialize.hpp includes it (inline functions) unless the build compiles them once
// (APES_PRECOMPILED_TRAINERS; then precompiled/io.cpp includes it). nlohmann's CBOR reader and
// writer are the bulk of the code that reading and writing a parameter file compiles.
#pragma once

#include "apes/nn/serialize.hpp"

namespace apes::nn::detail {

/// A SAX pass that only measures nesting: it stops the read (returns false) once it is deeper
/// than kMaxCborDepth, before the reader's recursion gets deeper.
class CborDepthCheck : public nlohmann::json_sax<nlohmann::json> {
 public:
  bool too_deep() const { return too_deep_; }
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return enter(); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return leave(); }
  bool start_array(std::size_t) override { return enter(); }
  bool end_array() override { return leave(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::json::exception&) override {
    return false;  // the real read below reports it
  }

 private:
  bool enter() {
    if (++depth_ > kMaxCborDepth) too_deep_ = true;
    return !too_deep_;
  }
  bool leave() {
    --depth_;
    return true;
  }
  std::size_t depth_ = 0;
  bool too_deep_ = false;
};

APES_PRECOMPILED_FUNCTION std::vector<std::uint8_t> cbor_of(const nlohmann::json& doc) {
  return nlohmann::json::to_cbor(doc);
}

APES_PRECOMPILED_FUNCTION nlohmann::json parse_cbor(std::span<const std::uint8_t> bytes,
                                                    std::string_view where) {
  nlohmann::json doc;
  try {
    CborDepthCheck depth;
    nlohmann::json::sax_parse(bytes.begin(), bytes.end(), &depth,
                              nlohmann::json::input_format_t::cbor,
                              /*strict=*/true);
    if (depth.too_deep())
      throw InputError("not a valid parameter file (corrupt CBOR: nested deeper than " +
                           std::to_string(kMaxCborDepth) + " levels)",
                       where);
    doc = nlohmann::json::from_cbor(bytes.begin(), bytes.end(), /*strict=*/true,
                                    /*allow_exceptions=*/false,
                                    nlohmann::json::cbor_tag_handler_t::error);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("not a valid parameter file (corrupt CBOR: ") + e.what() + ")",
                     where);
  } catch (const std::bad_alloc&) {
    throw InputError("not a valid parameter file (corrupt CBOR: an impossible size)", where);
  } catch (const std::length_error&) {
    throw InputError("not a valid parameter file (corrupt CBOR: an impossible size)", where);
  }
  if (doc.is_discarded())
    throw InputError(bytes.empty() ? "not a valid parameter file (the file is empty)"
                                   : "not a valid parameter file (truncated or corrupt CBOR)",
                     where);
  return doc;
}

}  // namespace apes::nn::detail
