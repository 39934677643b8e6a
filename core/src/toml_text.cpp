#include "toml_text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <vector>

namespace ncs::detail {
namespace {

// A code point of the original text that toml++ is not shown.
struct NonAscii {
  std::size_t line, column;  // from 1; the column in code points
  char32_t value;
};

bool before(std::size_t line_a, std::size_t column_a, std::size_t line_b, std::size_t column_b) {
  return line_a < line_b || (line_a == line_b && column_a < column_b);
}

// The text with every non-ASCII code point replaced by 'x': one code point for one, so
// toml++'s lines and columns are those of the original. Strict UTF-8 (no overlong forms,
// no surrogates, nothing above U+10FFFF), as toml++ itself requires.
struct AsciiCopy {
  std::string text;
  std::vector<NonAscii> non_ascii;       // in text order
  std::vector<std::size_t> line_begins;  // byte offset of each line in the original
};

AsciiCopy ascii_copy(std::string_view original) {
  AsciiCopy copy;
  copy.text.reserve(original.size());
  copy.line_begins.push_back(0);
  std::size_t line = 1, column = 1;
  std::size_t i = 0;
  if (original.substr(0, 3) == "\xEF\xBB\xBF") {  // a byte order mark, which toml++ skips
    copy.line_begins[0] = i = 3;
  }
  while (i < original.size()) {
    const auto lead = static_cast<unsigned char>(original[i]);
    if (lead < 0x80) {
      copy.text += static_cast<char>(lead);
      ++i;
      if (lead == '\n') {
        ++line;
        column = 1;
        copy.line_begins.push_back(i);
      } else {
        ++column;
      }
      continue;
    }
    std::size_t length = 0;
    unsigned char low = 0x80, high = 0xBF;  // the second byte's range
    char32_t value = 0;
    if (lead >= 0xC2 && lead <= 0xDF) {
      length = 2, value = lead & 0x1F;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      length = 3, value = lead & 0x0F;
      if (lead == 0xE0) low = 0xA0;   // overlong
      if (lead == 0xED) high = 0x9F;  // surrogates
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      length = 4, value = lead & 0x07;
      if (lead == 0xF0) low = 0x90;   // overlong
      if (lead == 0xF4) high = 0x8F;  // above U+10FFFF
    }
    bool valid = length != 0 && i + length <= original.size();
    for (std::size_t k = 1; valid && k < length; ++k) {
      const auto next = static_cast<unsigned char>(original[i + k]);
      valid = k == 1 ? (next >= low && next <= high) : (next >= 0x80 && next <= 0xBF);
      value = (value << 6) | (next & 0x3F);
    }
    if (!valid)
      throw TomlTextError(line, column,
                          fmt::format("not UTF-8 text (byte 0x{:02X} at column {})", lead, column));
    copy.non_ascii.push_back({line, column, value});
    copy.text += 'x';
    i += length;
    ++column;
  }
  return copy;
}

std::string code_point_name(char32_t c) {
  return fmt::format("U+{:04X}", static_cast<std::uint32_t>(c));
}

// Settles the non-ASCII code points inside the parsed document: one-line strings are
// re-read from the original text; keys and multi-line strings are refused. What is left is
// in comments, where toml++ reads code points without asking whether they are whitespace.
class NonAsciiSettler {
 public:
  NonAsciiSettler(std::string_view original, AsciiCopy& copy) : original_(original), copy_(copy) {}

  void settle(toml::node& node) {
    if (auto* table = node.as_table()) {
      for (auto&& [key, value] : *table) {
        refuse_inside(key.source(), "a key");
        settle(value);
      }
    } else if (auto* array = node.as_array()) {
      for (auto& element : *array) settle(element);
    } else if (auto* string = node.as_string()) {
      settle_string(*string);
    }
  }

 private:
  // The first non-ASCII code point inside [begin, end) of a region, or none.
  const NonAscii* first_inside(const toml::source_region& region) {
    auto& points = copy_.non_ascii;
    const auto b = region.begin, e = region.end;
    auto it = std::lower_bound(points.begin(), points.end(), b, [](const NonAscii& p, auto pos) {
      return before(p.line, p.column, pos.line, pos.column);
    });
    if (it == points.end() || !before(it->line, it->column, e.line, e.column)) return nullptr;
    return &*it;
  }

  void refuse_inside(const toml::source_region& region, const char* what) {
    if (const NonAscii* p = first_inside(region))
      throw TomlTextError(p->line, p->column,
                          fmt::format("non-ASCII character {} at column {} in {} (keys are ASCII)",
                                      code_point_name(p->value), p->column, what));
  }

  // The original bytes of a line from a column (in code points) to another.
  std::string_view original_columns(std::size_t line, std::size_t from, std::size_t to) const {
    const std::size_t line_begin = copy_.line_begins.at(line - 1);
    std::size_t byte = line_begin, point = 1, first = std::string_view::npos;
    for (; byte <= original_.size(); ++byte) {
      const bool continuation =
          byte < original_.size() && (static_cast<unsigned char>(original_[byte]) & 0xC0) == 0x80;
      if (continuation) continue;
      if (point == from) first = byte;
      if (point == to) break;
      ++point;
    }
    if (first == std::string_view::npos) return {};  // refused as not a one-line string
    return original_.substr(first, byte - first);
  }

  void settle_string(toml::value<std::string>& string) {
    const toml::source_region& region = string.source();
    const NonAscii* p = first_inside(region);
    if (p == nullptr) return;
    const std::string_view token =
        region.begin.line == region.end.line
            ? original_columns(region.begin.line, region.begin.column, region.end.column)
            : std::string_view{};
    const bool one_line =
        token.size() >= 2 && token.substr(0, 3) != "\"\"\"" && token.substr(0, 3) != "'''";
    if (!one_line)
      throw TomlTextError(p->line, p->column,
                          fmt::format("non-ASCII character {} at column {} in a multi-line string "
                                      "(write it in a one-line string)",
                                      code_point_name(p->value), p->column));
    // Alone after "v = ", a one-line string is read without a question about whitespace.
    try {
      const toml::table doc = toml::parse("v = " + std::string(token));
      const auto* value = doc.get_as<std::string>("v");
      if (doc.size() != 1 || value == nullptr)
        throw TomlTextError(p->line, p->column, "a string that does not read back alone");
      string.get() = value->get();
    } catch (const toml::parse_error& e) {
      throw TomlTextError(region.begin.line, region.begin.column, std::string(e.description()));
    }
  }

  std::string_view original_;
  AsciiCopy& copy_;
};

void write_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char c : s) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (byte < 0x20 || byte == 0x7F) {
      out += fmt::format("\\u{:04X}", byte);
    } else {
      out += c;  // UTF-8 as read
    }
  }
  out += '"';
}

bool bare_key(std::string_view key) {
  return !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

void write_key(std::string& out, std::string_view key) {
  if (bare_key(key))
    out += key;
  else
    write_string(out, key);
}

void write_float(std::string& out, double x) {
  if (std::isnan(x)) {
    out += "nan";
  } else if (std::isinf(x)) {
    out += x > 0 ? "inf" : "-inf";
  } else {
    char buffer[32];
    const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, x);
    if (ec != std::errc{}) throw std::logic_error("to_chars failed on a double");
    const std::string_view text(buffer, static_cast<std::size_t>(end - buffer));
    out += text;
    if (text.find_first_of(".e") == std::string_view::npos) out += ".0";  // still a float
  }
}

template <typename T>
void write_streamed(std::string& out, const T& value) {
  std::ostringstream s;
  s << value;
  out += s.str();
}

void write_value(std::string& out, const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      write_string(out, node.as_string()->get());
      return;
    case toml::node_type::integer:
      out += std::to_string(node.as_integer()->get());
      return;
    case toml::node_type::floating_point:
      write_float(out, node.as_floating_point()->get());
      return;
    case toml::node_type::boolean:
      out += node.as_boolean()->get() ? "true" : "false";
      return;
    case toml::node_type::date:
      write_streamed(out, node.as_date()->get());
      return;
    case toml::node_type::time:
      write_streamed(out, node.as_time()->get());
      return;
    case toml::node_type::date_time:
      write_streamed(out, node.as_date_time()->get());
      return;
    case toml::node_type::array: {
      out += '[';
      bool first = true;
      for (const auto& element : *node.as_array()) {
        out += first ? "" : ", ";
        first = false;
        write_value(out, element);
      }
      out += ']';
      return;
    }
    case toml::node_type::table: {  // inside an array: inline
      out += '{';
      bool first = true;
      for (auto&& [key, value] : *node.as_table()) {
        out += first ? " " : ", ";
        first = false;
        write_key(out, key.str());
        out += " = ";
        write_value(out, value);
      }
      out += first ? "}" : " }";
      return;
    }
    case toml::node_type::none:
      break;
  }
  throw std::logic_error("a TOML node without a type");
}

void write_table(std::string& out, const toml::table& table, const std::string& path) {
  for (auto&& [key, value] : table) {
    if (value.is_table()) continue;
    write_key(out, key.str());
    out += " = ";
    write_value(out, value);
    out += '\n';
  }
  for (auto&& [key, value] : table) {
    if (!value.is_table()) continue;
    std::string sub = path;
    if (!sub.empty()) sub += '.';
    write_key(sub, key.str());
    out += fmt::format("\n[{}]\n", sub);
    write_table(out, *value.as_table(), sub);
  }
}

}  // namespace

toml::table read_toml(std::string_view text, const std::string& source) {
  AsciiCopy copy = ascii_copy(text);
  toml::table root;
  try {
    root = toml::parse(copy.text, source);
  } catch (const toml::parse_error& e) {
    const auto at = e.source().begin;
    for (const NonAscii& p : copy.non_ascii)
      if (p.line == at.line && p.column == at.column)
        throw TomlTextError(
            at.line, at.column,
            fmt::format("non-ASCII character {} at column {} where TOML allows only ASCII",
                        code_point_name(p.value), p.column));
    throw TomlTextError(at.line, at.column, std::string(e.description()));
  }
  // The copy parsed; a code point in no string and no key can only be in a comment.
  NonAsciiSettler(text, copy).settle(root);
  return root;
}

std::string write_toml(const toml::table& root) {
  std::string out;
  write_table(out, root, "");
  return out;
}

}  // namespace ncs::detail
