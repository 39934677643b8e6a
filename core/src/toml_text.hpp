// TOML text read and written without toml++'s unsafe paths (toml++ 3.3, Debian 12).
//
// - Reading: toml++ reaches undefined behaviour when it asks whether a code point in
//   U+00A1..U+0499 is whitespace (is_non_ascii_horizontal_whitespace has no case for that
//   range), which it does wherever whitespace may stand. read_toml hands it ASCII only.
// - Writing: toml++'s formatter casts log10 of a float below 1 to size_t when it measures an
//   inline array. write_toml writes the table itself.
#pragma once

#include <toml++/toml.h>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace ncs::detail {

/// Text that is not TOML, or TOML this reader refuses; line and column count from 1
/// (columns in code points, as toml++ counts them).
struct TomlTextError : std::runtime_error {
  TomlTextError(std::size_t line_, std::size_t column_, const std::string& what)
      : std::runtime_error(what), line(line_), column(column_) {}
  std::size_t line, column;
};

/// Parses UTF-8 TOML. Non-ASCII text is accepted in comments and in one-line strings;
/// anywhere else (keys, multi-line strings, between tokens) it is refused, as is text
/// that is not UTF-8. Throws TomlTextError.
toml::table read_toml(std::string_view text, const std::string& source);

/// Whether a key is written bare in TOML: A-Z, a-z, 0-9, '_' and '-', at least one.
bool is_bare_key(std::string_view key);

/// The table as TOML text that read_toml reads back as an equal table: floats in the
/// shortest form that round-trips, sub-tables under [dotted.headers].
std::string write_toml(const toml::table& root);

}  // namespace ncs::detail
