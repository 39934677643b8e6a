// JsonText: JSON written straight into a string, for documents made mostly of matrices.
#pragma once

#include <charconv>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <fmt/compile.h>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ncs/core/types.hpp"

namespace ncs {

/// `ncs design --json` of a 50-state plant holds about 31,000 numbers; building an
/// nlohmann tree of them, printing it and freeing it took a tenth of the process. This
/// writes the same text in one pass: numbers by fmt's compiled "{}" (shortest, exact on
/// reading back), a float with no '.' or exponent marked ".0" and NaN and ±inf as null, as
/// nlohmann prints them; strings and small sub-documents through nlohmann itself.
/// Misuse (a value where a key belongs, an unclosed container) throws std::logic_error.
class JsonText {
 public:
  JsonText& begin_object() { return open('{'); }
  JsonText& end_object() { return close('}'); }
  JsonText& begin_array() { return open('['); }
  JsonText& end_array() { return close(']'); }

  JsonText& key(std::string_view k) {
    if (open_.empty() || open_.back().bracket != '{' || after_key_)
      throw std::logic_error("JsonText: a key outside an object");
    comma();
    escaped(k);
    out_ += ':';
    after_key_ = true;
    return *this;
  }

  JsonText& put(double v) {
    value_position();
    if (!std::isfinite(v)) {
      out_ += "null";
      return *this;
    }
    char buf[32];
    char* const end = fmt::format_to(buf, FMT_COMPILE("{}"), v);
    out_.append(buf, end);
    if (std::string_view(buf, static_cast<std::size_t>(end - buf)).find_first_of(".e") ==
        std::string_view::npos)
      out_ += ".0";
    return *this;
  }

  template <std::integral I>
  JsonText& put(I v) {
    value_position();
    char buf[24];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    if (ec != std::errc{}) throw std::logic_error("JsonText: to_chars failed on an integer");
    out_.append(buf, end);
    return *this;
  }

  JsonText& put(bool v) {
    value_position();
    out_ += v ? "true" : "false";
    return *this;
  }

  JsonText& put(std::nullptr_t) {
    value_position();
    out_ += "null";
    return *this;
  }

  JsonText& put(std::string_view s) {
    value_position();
    escaped(s);
    return *this;
  }

  JsonText& put(const char* s) { return put(std::string_view(s)); }
  JsonText& put(const std::string& s) { return put(std::string_view(s)); }

  /// A small sub-document, printed by nlohmann.
  JsonText& put(const nlohmann::json& j) {
    value_position();
    out_ += j.dump();
    return *this;
  }

  /// Rows of numbers: [[a00, a01], [a10, a11]]; a matrix with no rows is [].
  JsonText& put(const Matrix& M) {
    begin_array();
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      begin_array();
      for (Eigen::Index j = 0; j < M.cols(); ++j) put(M(i, j));
      end_array();
    }
    return end_array();
  }

  JsonText& put(const Vector& v) {
    begin_array();
    for (Eigen::Index i = 0; i < v.size(); ++i) put(v(i));
    return end_array();
  }

  /// Each complex number as [re, im].
  JsonText& put(const ComplexVector& zs) {
    begin_array();
    for (const auto z : zs) begin_array().put(z.real()).put(z.imag()).end_array();
    return end_array();
  }

  /// key(k) and then put(v).
  template <class T>
  JsonText& field(std::string_view k, const T& v) {
    key(k);
    return put(v);
  }

  /// The finished document; throws while a container is open.
  const std::string& text() const {
    if (!open_.empty() || !complete_)
      throw std::logic_error("JsonText: the document is not closed");
    return out_;
  }

 private:
  struct Open {
    char bracket;
    bool empty = true;
  };

  JsonText& open(char bracket) {
    value_position(true);
    out_ += bracket;
    open_.push_back({bracket});
    return *this;
  }

  JsonText& close(char bracket) {
    const char opening = bracket == '}' ? '{' : '[';
    if (open_.empty() || open_.back().bracket != opening || after_key_)
      throw std::logic_error("JsonText: a close without its open");
    open_.pop_back();
    out_ += bracket;
    if (open_.empty()) complete_ = true;
    return *this;
  }

  // Where a value may go: after a key in an object, anywhere in an array, or (an object
  // or an array) as the whole document.
  void value_position(bool container = false) {
    if (open_.empty()) {
      if (complete_) throw std::logic_error("JsonText: a second document");
      if (!container) throw std::logic_error("JsonText: a document is an object or an array");
      return;
    }
    if (open_.back().bracket == '{') {
      if (!after_key_) throw std::logic_error("JsonText: a value without its key");
      after_key_ = false;
      return;
    }
    comma();
  }

  void comma() {
    if (!open_.back().empty) out_ += ',';
    open_.back().empty = false;
  }

  void escaped(std::string_view s) { out_ += nlohmann::json(s).dump(); }

  std::string out_;
  std::vector<Open> open_;
  bool after_key_ = false;
  bool complete_ = false;
};

}  // namespace ncs
