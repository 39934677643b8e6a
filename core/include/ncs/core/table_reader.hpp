// The scenario-reading framework: one TOML table read key by key, every error naming the
// file, the line and the full key path; kinds (plant models, detectors, attacks) read
// their own keys with it.
#pragma once

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "ncs/core/option_names.hpp"
#include "ncs/core/registry.hpp"
#include "ncs/core/state_space.hpp"

namespace ncs {

// Reads one TOML table, remembering what it consumed so that leftovers are reported as
// unknown keys. Every error names the file, the line and the full key path.
class TableReader {
 public:
  TableReader(const toml::table& t, std::string path, std::string file)
      : table_(t), path_(std::move(path)), file_(std::move(file)) {}

  [[noreturn]] void fail(const toml::node* n, const std::string& key,
                         const std::string& msg) const {
    throw ScenarioError(
        fmt::format("{}: {}: {}", where(n ? n->source() : table_.source()), full(key), msg));
  }
  std::string full(const std::string& key) const {
    if (key.empty()) return path_;
    return path_.empty() ? key : path_ + "." + key;
  }

  const toml::node* find(const std::string& key) {
    used_.insert(key);
    return table_.get(key);
  }
  bool has(const std::string& key) const { return table_.contains(key); }

  /// Every number of a scenario is finite: nan and inf are refused where they are written.
  double number(const toml::node* n, const std::string& key) const {
    if (auto f = n->as_floating_point()) {
      if (!std::isfinite(f->get()))
        fail(n, key, fmt::format("must be a finite number, got {}", f->get()));
      return f->get();
    }
    if (auto i = n->as_integer()) return static_cast<double>(i->get());
    fail(n, key, fmt::format("expected a number, got {}", type_name(*n)));
  }

  /// Longest time a scenario may give [s]. Every time becomes int64 nanoseconds (at most
  /// 9.2e18); 1e7 s (116 days) times 1e9 stays far inside that, so no cast overflows.
  static constexpr double kMaxSeconds = 1e7;
  /// A time >= 0 and <= kMaxSeconds, written in the key's unit (`seconds_per_unit`: 1e-3
  /// for a key in ms); returned in seconds.
  std::optional<double> opt_seconds(const std::string& key, double seconds_per_unit = 1.0) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const double v = number(n, key), s = v * seconds_per_unit;
    if (!(s >= 0.0 && s <= kMaxSeconds))
      fail(n, key,
           fmt::format("must be in [0, {:g}] {}, got {}", kMaxSeconds / seconds_per_unit,
                       seconds_per_unit == 1.0 ? "s" : "ms", v));
    return s;
  }

  std::optional<double> opt_double(const std::string& key) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    return number(n, key);
  }
  double req_double(const std::string& key) {
    auto v = opt_double(key);
    if (!v) fail(nullptr, key, "required key is missing");
    return *v;
  }
  double positive(const std::string& key, std::optional<double> def = std::nullopt) {
    const auto* n = table_.get(key);
    auto v = opt_double(key);
    if (!v && def) return *def;
    if (!v) fail(nullptr, key, "required key is missing");
    if (!(*v > 0.0) || !std::isfinite(*v)) fail(n, key, fmt::format("must be > 0, got {}", *v));
    return *v;
  }
  std::optional<std::int64_t> opt_int(const std::string& key) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    if (auto i = n->as_integer()) return i->get();
    fail(n, key, fmt::format("expected an integer, got {}", type_name(*n)));
  }
  /// An integer in [min, max].
  std::optional<int> opt_int_in(const std::string& key, int min, int max) {
    const auto v = opt_int(key);
    if (!v) return std::nullopt;
    if (*v < min || *v > max)
      fail(find(key), key, fmt::format("must be {}..{}, got {}", min, max, *v));
    return static_cast<int>(*v);
  }
  std::optional<bool> opt_bool(const std::string& key) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    if (auto b = n->as_boolean()) return b->get();
    fail(n, key, fmt::format("expected true or false, got {}", type_name(*n)));
  }
  std::optional<std::string> opt_string(const std::string& key,
                                        const std::vector<std::string>& choices = {}) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const auto* s = n->as_string();
    if (!s) fail(n, key, fmt::format("expected a string, got {}", type_name(*n)));
    if (!choices.empty() && std::find(choices.begin(), choices.end(), s->get()) == choices.end()) {
      fail(n, key, unknown_name_message(s->get(), choices));
    }
    return s->get();
  }
  /// An option named by one of OptionNames<E>'s names; anything else is refused with the
  /// known names listed and the nearest suggested.
  template <class E>
  std::optional<E> opt_option(const std::string& key) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const auto* s = n->as_string();
    if (!s) fail(n, key, fmt::format("expected a string, got {}", type_name(*n)));
    std::vector<std::string> names;
    for (const auto& [name, value] : OptionNames<E>::values) {
      if (s->get() == name) return value;
      names.emplace_back(name);
    }
    fail(n, key, unknown_name_message(s->get(), names));
  }
  std::optional<std::vector<std::string>> opt_strings(const std::string& key,
                                                      const std::vector<std::string>& choices) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const auto* a = n->as_array();
    if (!a) fail(n, key, fmt::format("expected an array of strings, got {}", type_name(*n)));
    std::vector<std::string> out;
    for (const auto& e : *a) {
      const auto* s = e.as_string();
      if (!s) fail(&e, key, "expected an array of strings");
      if (std::find(choices.begin(), choices.end(), s->get()) == choices.end()) {
        fail(&e, key, unknown_name_message(s->get(), choices));
      }
      out.push_back(s->get());
    }
    return out;
  }

  /// The name of a kind registered in `kinds` (a plant model, a detector, ...): an unknown
  /// name is refused with the known ones listed and the nearest suggested.
  template <class Entry>
  std::optional<std::string> opt_kind(const std::string& key, const Registry<Entry>& kinds) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    return kind_of(n, key, kinds);
  }
  template <class Entry>
  std::string kind_of(const toml::node* n, const std::string& key,
                      const Registry<Entry>& kinds) const {
    const auto* s = n->as_string();
    if (!s) fail(n, key, fmt::format("expected a string, got {}", type_name(*n)));
    if (!kinds.contains(s->get())) fail(n, key, unknown_name_message(s->get(), kinds.names()));
    return s->get();
  }
  /// An array of kinds registered in `kinds`.
  template <class Entry>
  std::optional<std::vector<std::string>> opt_kinds(const std::string& key,
                                                    const Registry<Entry>& kinds) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const auto* a = n->as_array();
    if (!a) fail(n, key, fmt::format("expected an array of strings, got {}", type_name(*n)));
    std::vector<std::string> out;
    for (const auto& e : *a) out.push_back(kind_of(&e, key, kinds));
    return out;
  }

  /// A vector of `size` numbers (size < 0: any length).
  std::optional<Vector> opt_vector(const std::string& key, int size) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    return vector_of(n, key, size);
  }
  Vector vector_of(const toml::node* n, const std::string& key, int size) const {
    if (n->is_number() && size == 1) return Vector::Constant(1, number(n, key));
    const auto* a = n->as_array();
    if (!a)
      fail(n, key, fmt::format("expected an array of {} numbers, got {}", size, type_name(*n)));
    if (size >= 0 && static_cast<int>(a->size()) != size) {
      fail(n, key, fmt::format("expected {} numbers, got {}", size, a->size()));
    }
    Vector v(static_cast<Eigen::Index>(a->size()));
    for (std::size_t i = 0; i < a->size(); ++i) {
      const auto& e = *a->get(i);
      if (!e.is_number()) fail(&e, key, fmt::format("element {} is not a number", i));
      v(static_cast<Eigen::Index>(i)) = number(&e, key);
    }
    return v;
  }

  /// A rows×cols matrix as an array of rows; for a square matrix a flat array is its
  /// diagonal and, for 1×1, a bare number is accepted. rows/cols < 0: any size.
  std::optional<Matrix> opt_matrix(const std::string& key, int rows, int cols) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    std::string want = "a matrix";
    if (rows >= 0 && cols >= 0) {
      want = fmt::format("a {}x{} matrix", rows, cols);
    } else if (rows >= 0) {
      want = fmt::format("a matrix with {} rows", rows);
    } else if (cols >= 0) {
      want = fmt::format("a matrix with {} columns", cols);
    }
    if (n->is_number()) {
      if (rows == 1 && cols == 1) return Matrix::Constant(1, 1, number(n, key));
      fail(n, key, fmt::format("expected {}, got a number", want));
    }
    const auto* a = n->as_array();
    if (!a || a->empty()) fail(n, key, fmt::format("expected {} (an array of rows)", want));
    if (!a->get(0)->is_array()) {  // flat array: the diagonal
      const Vector d = vector_of(n, key, -1);
      if (rows >= 0 && (rows != cols || d.size() != rows)) {
        fail(n, key,
             fmt::format("expected {}; a flat array of {} numbers is a {}x{} diagonal", want,
                         d.size(), d.size(), d.size()));
      }
      return Matrix(d.asDiagonal());
    }
    const auto r = static_cast<int>(a->size());
    const auto c = static_cast<int>(a->get(0)->as_array()->size());
    if ((rows >= 0 && r != rows) || (cols >= 0 && c != cols)) {
      fail(n, key, fmt::format("expected {}, got {}x{}", want, r, c));
    }
    Matrix M(r, c);
    for (int i = 0; i < r; ++i) {
      const auto* row = a->get(static_cast<std::size_t>(i));
      if (!row->is_array() || static_cast<int>(row->as_array()->size()) != c) {
        fail(row, key, fmt::format("row {} does not have {} numbers", i + 1, c));
      }
      M.row(i) = vector_of(row, key, c).transpose();
    }
    if (!M.allFinite()) fail(n, key, "contains a non-finite number");
    return M;
  }
  Matrix matrix_or(const std::string& key, int rows, int cols, const Matrix& def) {
    auto m = opt_matrix(key, rows, cols);
    return m ? *m : def;
  }
  std::optional<Matrix> opt_covariance(const std::string& key, int size) {
    const auto* n = table_.get(key);
    auto M = opt_matrix(key, size, size);
    if (!M) return M;
    if (!M->isApprox(M->transpose(), 1e-12)) fail(n, key, "a covariance must be symmetric");
    Eigen::SelfAdjointEigenSolver<Matrix> es(*M);
    if (es.eigenvalues().minCoeff() < -1e-12) {
      fail(n, key,
           fmt::format("a covariance must be positive semi-definite (eigenvalue {:.3g})",
                       es.eigenvalues().minCoeff()));
    }
    return M;
  }

  /// Poles: numbers, or [re, im] pairs.
  std::optional<ComplexVector> opt_poles(const std::string& key) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const auto* a = n->as_array();
    if (!a) fail(n, key, "expected an array of poles (numbers or [re, im] pairs)");
    ComplexVector out;
    for (const auto& e : *a) {
      if (e.is_number()) {
        out.emplace_back(number(&e, key), 0.0);
      } else if (const auto* pair = e.as_array(); pair && pair->size() == 2 &&
                                                  pair->get(0)->is_number() &&
                                                  pair->get(1)->is_number()) {
        out.emplace_back(number(pair->get(0), key), number(pair->get(1), key));
      } else {
        fail(&e, key, "a pole is a number or an [re, im] pair");
      }
    }
    return out;
  }

  std::optional<TableReader> opt_table(const std::string& key) {
    const auto* n = find(key);
    if (!n) return std::nullopt;
    const auto* t = n->as_table();
    if (!t) fail(n, key, fmt::format("expected a table, got {}", type_name(*n)));
    return TableReader(*t, full(key), file_);
  }

  /// Refuses the table when `ok` is false, at `key` if the table has it.
  void require(bool ok, const std::string& key, const std::string& why) {
    if (!ok) fail(has(key) ? find(key) : nullptr, key, why);
  }

  /// Refuses keys nobody read.
  void finish() const {
    for (auto&& [k, v] : table_) {
      const std::string key(k.str());
      if (!used_.count(key)) {
        throw ScenarioError(fmt::format("{}: unknown key '{}'", where(k.source()), full(key)));
      }
    }
  }
  const std::string& file() const { return file_; }
  /// "FILE:LINE" of a node; a value set on the command line names its `--set KEY=VALUE`.
  std::string where(const toml::source_region& src) const {
    if (src.path && !src.path->empty() && *src.path != file_) return *src.path;
    return fmt::format("{}:{}", file_, src.begin.line);
  }

 private:
  static std::string type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::table:
        return "a table";
      case toml::node_type::array:
        return "an array";
      case toml::node_type::string:
        return "a string";
      case toml::node_type::integer:
        return "an integer";
      case toml::node_type::floating_point:
        return "a float";
      case toml::node_type::boolean:
        return "a boolean";
      default:
        return "a date/time";
    }
  }

  const toml::table& table_;
  std::string path_, file_;
  std::set<std::string> used_;
};

}  // namespace ncs
