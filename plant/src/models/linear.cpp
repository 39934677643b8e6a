#include <fmt/format.h>

#include <stdexcept>

#include "ncs/core/models.hpp"
#include "ncs/core/table_reader.hpp"

namespace ncs {
namespace {

// A, B, C, D straight from the scenario, continuous or discrete; units are the user's.
class LinearModel final : public PlantModel {
 public:
  explicit LinearModel(const LinearModelMatrices& lm) : lm_(lm) {
    StateSpace ss{lm.A, lm.B, lm.C, lm.D, lm.discrete ? lm.Ts : 0.0};
    ss.validate("plant");
  }
  std::string kind() const override { return "linear"; }
  int n() const override { return static_cast<int>(lm_.A.rows()); }
  int m() const override { return static_cast<int>(lm_.B.cols()); }
  int p() const override { return static_cast<int>(lm_.C.rows()); }
  bool discrete() const override { return lm_.discrete; }
  bool is_linear() const override { return true; }
  void dynamics(const Vector& x, const Vector& u, Vector& out) const override {
    out.noalias() = lm_.A * x;
    out.noalias() += lm_.B * u;
  }
  void output(const Vector& x, const Vector& u, Vector& y) const override {
    y.noalias() = lm_.C * x;
    y.noalias() += lm_.D * u;
  }
  OperatingPoint operating_point() const override {
    return {Vector::Zero(n()), Vector::Zero(m()), Vector::Zero(p())};
  }
  StateSpace linearize(const Vector&, const Vector&) const override {
    return {lm_.A, lm_.B, lm_.C, lm_.D, lm_.discrete ? lm_.Ts : 0.0};
  }
  std::vector<std::string> state_names() const override { return names("x", n()); }
  std::vector<std::string> input_names() const override { return names("u", m()); }
  std::vector<std::string> output_names() const override { return names("y", p()); }

 private:
  static std::vector<std::string> names(const char* s, int k) {
    std::vector<std::string> out;
    for (int i = 0; i < k; ++i) out.push_back(fmt::format("{}{}", s, i + 1));
    return out;
  }
  LinearModelMatrices lm_;
};

// A, B, C and D from the [plant] table; D defaults to zero.
void read_matrices(TableReader& r, double Ts, LinearModelMatrices& lm) {
  auto A = r.opt_matrix("A", -1, -1);
  if (!A) r.fail(nullptr, "A", "required for model = \"linear\"");
  const int n = static_cast<int>(A->rows());
  if (A->cols() != n) r.fail(nullptr, "A", fmt::format("must be square, got {}x{}", n, A->cols()));
  auto B = r.opt_matrix("B", n, -1);
  if (!B) r.fail(nullptr, "B", "required for model = \"linear\"");
  auto C = r.opt_matrix("C", -1, n);
  if (!C) r.fail(nullptr, "C", "required for model = \"linear\"");
  const int m = static_cast<int>(B->cols()), q = static_cast<int>(C->rows());
  lm.A = *A;
  lm.B = *B;
  lm.C = *C;
  lm.D = r.matrix_or("D", q, m, Matrix::Zero(q, m));
  lm.discrete = r.opt_bool("discrete").value_or(false);
  lm.Ts = Ts;
}

[[maybe_unused]] const bool kRegistered = model_registry().add(
    "linear",
    {{},
     [](const ParameterSet&, const LinearModelMatrices* lm) -> std::unique_ptr<PlantModel> {
       if (!lm) throw std::invalid_argument("model 'linear' needs A, B, C (and D)");
       return std::make_unique<LinearModel>(*lm);
     },
     read_matrices,
     {"A", "B", "C", "D", "discrete"}});

}  // namespace
}  // namespace ncs
