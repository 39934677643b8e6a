#include "toml_text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <compare>
#include <cstdint>
#include <sstream>
#include <vector>

namespace ncs::detail {
namespace {

// A place in the text: line and column from 1, the column in code points (as toml++ counts).
struct Place {
  std::size_t line = 1, column = 1;
  friend auto operator<=>(const Place&, const Place&) = default;
};

Place place_of(const toml::source_position& p) { return {p.line, p.column}; }

// A code point of the original text that toml++ is not shown.
struct NonAscii {
  Place at;
  char32_t value;
};

std::string code_point_name(char32_t c) {
  return fmt::format("U+{:04X}", static_cast<std::uint32_t>(c));
}

// The text after a byte order mark (which toml++ skips too).
std::string_view without_bom(std::string_view text) {
  return text.substr(0, 3) == "\xEF\xBB\xBF" ? text.substr(3) : text;
}

// The text with every non-ASCII code point replaced by '?', one code point for one, so
// toml++'s lines and columns are the original's; '?' is legal only in strings and
// comments, so anywhere else the copy fails to parse on it. Strict UTF-8 (no overlong
// forms, no surrogates, nothing above U+10FFFF), as toml++ itself requires.
struct AsciiCopy {
  std::string text;
  std::vector<NonAscii> non_ascii;  // in text order
};

AsciiCopy ascii_copy(std::string_view original) {
  AsciiCopy copy;
  copy.text.reserve(original.size());
  Place at;
  std::size_t i = 0;
  while (i < original.size()) {
    const auto lead = static_cast<unsigned char>(original[i]);
    if (lead < 0x80) {
      copy.text += static_cast<char>(lead);
      ++i;
      at = lead == '\n' ? Place{at.line + 1, 1} : Place{at.line, at.column + 1};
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
      throw TomlTextError(
          at.line, at.column,
          fmt::format("not UTF-8 text (byte 0x{:02X} at column {})", lead, at.column));
    copy.non_ascii.push_back({at, value});
    copy.text += '?';
    i += length;
    ++at.column;
  }
  return copy;
}

// A string or a comment of the text, [begin, end) in places and in bytes.
struct Span {
  enum Kind { kComment, kString, kMultiLineString } kind;
  Place begin, end;
  std::size_t first_byte, end_byte;
};

// The strings and comments of TOML text, in text order. Exact for text toml++ parses (the
// copy did, and non-ASCII bytes are never a quote, '#', '\\' or a newline); on other text
// it only helps an error message name the right character.
std::vector<Span> strings_and_comments(std::string_view text) {
  std::vector<Span> spans;
  Place at;
  std::size_t i = 0;
  const auto step = [&] {  // past one byte, counting code points and lines
    const auto byte = static_cast<unsigned char>(text[i++]);
    if (byte == '\n')
      at = {at.line + 1, 1};
    else if ((byte & 0xC0) != 0x80)
      ++at.column;
  };
  const auto ahead = [&](std::string_view s) { return text.substr(i, s.size()) == s; };
  while (i < text.size()) {
    const char c = text[i];
    if (c != '#' && c != '"' && c != '\'') {
      step();
      continue;
    }
    Span span{Span::kString, at, at, i, i};
    if (c == '#') {
      span.kind = Span::kComment;
      while (i < text.size() && text[i] != '\n') step();
    } else if (ahead(c == '"' ? "\"\"\"" : "\'\'\'")) {
      span.kind = Span::kMultiLineString;
      for (int k = 0; k < 3; ++k) step();
      while (i < text.size() && !ahead(c == '"' ? "\"\"\"" : "\'\'\'")) {
        if (c == '"' && text[i] == '\\' && i + 1 < text.size()) step();  // an escape
        step();
      }
      // The closing run: up to two quotes just inside the delimiter belong to the string.
      for (int k = 0; k < 5 && i < text.size() && text[i] == c; ++k) step();
    } else {
      step();
      while (i < text.size() && text[i] != c && text[i] != '\n') {
        if (c == '"' && text[i] == '\\' && i + 1 < text.size()) step();
        step();
      }
      if (i < text.size() && text[i] == c) step();
    }
    span.end = at;
    span.end_byte = i;
    spans.push_back(span);
  }
  return spans;
}

// where: "in a key ...", "where TOML allows only ASCII".
[[noreturn]] void refuse(const NonAscii& p, const char* where) {
  throw TomlTextError(p.at.line, p.at.column,
                      fmt::format("non-ASCII character {} at column {} {}",
                                  code_point_name(p.value), p.at.column, where));
}

constexpr const char* kOutsideStrings = "where TOML allows only ASCII";

// The string values of a parsed document, by the place each begins.
void collect_strings(toml::node& node, std::vector<toml::value<std::string>*>& out) {
  if (auto* table = node.as_table()) {
    for (auto&& [key, value] : *table) collect_strings(value, out);
  } else if (auto* array = node.as_array()) {
    for (auto& element : *array) collect_strings(element, out);
  } else if (auto* string = node.as_string()) {
    out.push_back(string);
  }
}

// Settles each non-ASCII code point of text the copy of which parsed into root: in a
// comment it is ignored (toml++ reads a comment without asking whether its code points are
// whitespace); a one-line string value holding one is re-read alone from the original,
// where toml++ asks no such question either; in a key or a multi-line string it is refused.
void settle_non_ascii(std::string_view text, const std::vector<NonAscii>& points,
                      toml::table& root) {
  if (points.empty()) return;  // the common case: no lexing, no walk of the tree
  std::vector<toml::value<std::string>*> strings;
  collect_strings(root, strings);
  std::sort(strings.begin(), strings.end(), [](const auto* a, const auto* b) {
    return place_of(a->source().begin) < place_of(b->source().begin);
  });
  const std::vector<Span> spans = strings_and_comments(text);
  auto span = spans.begin();
  for (auto p = points.begin(); p != points.end();) {
    while (span != spans.end() && span->end <= p->at) ++span;
    if (span == spans.end() || p->at < span->begin)  // the copy would not have parsed
      refuse(*p, kOutsideStrings);
    if (span->kind != Span::kComment) {
      const auto value = std::lower_bound(
          strings.begin(), strings.end(), span->begin,
          [](const auto* s, const Place& at) { return place_of(s->source().begin) < at; });
      if (value == strings.end() || place_of((*value)->source().begin) != span->begin)
        refuse(*p, "in a key (keys are ASCII)");
      if (span->kind == Span::kMultiLineString)
        refuse(*p, "in a multi-line string (write it in a one-line string)");
      const std::string token(text.substr(span->first_byte, span->end_byte - span->first_byte));
      try {
        const toml::table doc = toml::parse("v = " + token);
        const auto* read = doc.get_as<std::string>("v");
        if (doc.size() != 1 || read == nullptr)
          refuse(*p, "in a string that does not read back alone");
        (*value)->get() = read->get();
      } catch (const toml::parse_error& e) {
        throw TomlTextError(span->begin.line, span->begin.column, std::string(e.description()));
      }
    }
    while (p != points.end() && p->at < span->end) ++p;  // the span is settled
  }
}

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

void write_key(std::string& out, std::string_view key) {
  if (is_bare_key(key))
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

bool is_bare_key(std::string_view key) {
  return !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

toml::table read_toml(std::string_view text, const std::string& source) {
  text = without_bom(text);
  const AsciiCopy copy = ascii_copy(text);
  toml::table root;
  try {
    root = toml::parse(copy.text, source);
  } catch (const toml::parse_error& e) {
    // A non-ASCII code point outside strings and comments, at or before where the copy
    // failed, is why it failed.
    const Place failed = place_of(e.source().begin);
    const std::vector<Span> spans = strings_and_comments(text);
    auto span = spans.begin();
    for (const NonAscii& p : copy.non_ascii) {
      if (failed < p.at) break;
      while (span != spans.end() && span->end <= p.at) ++span;
      if (span == spans.end() || p.at < span->begin) refuse(p, kOutsideStrings);
    }
    throw TomlTextError(failed.line, failed.column, std::string(e.description()));
  }
  settle_non_ascii(text, copy.non_ascii, root);
  return root;
}

std::string write_toml(const toml::table& root) {
  std::string out;
  write_table(out, root, "");
  return out;
}

}  // namespace ncs::detail
