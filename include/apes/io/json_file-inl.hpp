// The definitions of the JSON file functions that apes/io/json_file.hpp declares. Not for
// including on its own: json_file.hpp includes it (inline functions) unless the build compiles
// them once (APES_PRECOMPILED_TRAINERS; then precompiled/io.cpp includes it).
#pragma once

#include "apes/io/json_file.hpp"

namespace apes::io {

APES_PRECOMPILED_FUNCTION nlohmann::json parse_json(std::string_view text, std::string_view where) {
  const std::string place(where);
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos)
    throw InputError(text.empty() ? "the file is empty, expected JSON"
                                  : "the file holds only white space, expected JSON",
                     place);
  try {
    return nlohmann::json::parse(text.begin(), text.end(), detail::DuplicateKeyCheck(place));
  } catch (const nlohmann::json::parse_error& e) {
    const auto [line, column] = detail::line_column(text, e.byte == 0 ? 0 : e.byte - 1);
    const std::string reason = detail::parse_error_reason(e.what());
    // Ran out of text while a value was still open (not: found extra text after a whole value).
    const bool at_end =
        e.byte >= text.size() && reason.find("; expected end of input") == std::string::npos;
    throw InputError(
        detail::cat(
            at_end ? "truncated JSON: the text ends early at line " : "malformed JSON at line ",
            std::to_string(line), ", column ", std::to_string(column), ": ", reason),
        place);
  } catch (const nlohmann::json::exception& e) {
    // Such as a number too large for a double ("number overflow parsing '1e999'"); nlohmann
    // gives no position for these. Its "[json.exception.<kind>.<id>] " prefix is dropped.
    std::string_view what = e.what();
    if (const auto end = what.find("] "); what.starts_with("[json.exception.") && end != what.npos)
      what.remove_prefix(end + 2);
    throw InputError(detail::cat("cannot read JSON: ", what), place);
  }
}

APES_PRECOMPILED_FUNCTION nlohmann::json read_json(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw InputError("no such file", path.string());
  if (std::filesystem::is_directory(status))
    throw InputError("is a folder, expected a JSON file", path.string());
  const auto bytes = apes::read_file_bytes(path);
  return parse_json(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                    path.string());
}

APES_PRECOMPILED_FUNCTION std::string json_text(const nlohmann::json& json, int indent,
                                                std::string_view where) {
  try {
    std::string text = json.dump(indent);
    text += '\n';
    return text;
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::cat("cannot serialise JSON: ", e.what()), where);
  }
}

APES_PRECOMPILED_FUNCTION void write_json(const std::filesystem::path& path,
                                          const nlohmann::json& json, int indent) {
  const std::string text = json_text(json, indent, path.string());
  apes::write_file_atomically(
      path, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

}  // namespace apes::io
