#include "ncs/core/state_space.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

namespace ncs {

void StateSpace::validate(const std::string& where) const {
  const auto n_ = A.rows();
  auto need = [&](const Matrix& M, const char* name, Eigen::Index r, Eigen::Index c) {
    if (M.rows() != r || M.cols() != c) {
      throw std::invalid_argument(
          fmt::format("{}: {} is {}x{}, expected {}x{}", where, name, M.rows(), M.cols(), r, c));
    }
  };
  if (A.rows() != A.cols()) {
    throw std::invalid_argument(
        fmt::format("{}: A is {}x{}, expected a square matrix", where, A.rows(), A.cols()));
  }
  need(B, "B", n_, B.cols());
  need(C, "C", C.rows(), n_);
  need(D, "D", C.rows(), B.cols());
  if (Ts < 0.0) throw std::invalid_argument(where + ": Ts must be >= 0");
}

Matrix expm(const Matrix& A, double t) { return (A * t).exp(); }

StateSpace discretize_zoh(const StateSpace& c, double Ts) {
  c.validate("discretize_zoh");
  if (c.discrete()) throw std::invalid_argument("discretize_zoh: model is already discrete");
  if (!(Ts > 0.0)) throw std::invalid_argument("discretize_zoh: Ts must be > 0");
  const int n = c.n(), m = c.m();
  Matrix M = Matrix::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = c.A;
  M.topRightCorner(n, m) = c.B;
  const Matrix E = expm(M, Ts);
  StateSpace d;
  d.A = E.topLeftCorner(n, n);
  d.B = E.topRightCorner(n, m);
  d.C = c.C;
  d.D = c.D;
  d.Ts = Ts;
  return d;
}

static bool complex_less(Complex a, Complex b) {
  if (a.real() != b.real()) return a.real() < b.real();
  return a.imag() < b.imag();
}

ComplexVector eigenvalues(const Matrix& A) {
  if (A.rows() == 0) return {};
  Eigen::EigenSolver<Matrix> es(A, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) throw NumericalError("eigenvalues: QR iteration failed");
  ComplexVector v(es.eigenvalues().begin(), es.eigenvalues().end());
  // Exact conjugate pairs print and compare better than ±1e-17 residue.
  for (auto& z : v) {
    if (std::abs(z.imag()) <= 1e-14 * std::max(1.0, std::abs(z))) z.imag(0.0);
  }
  std::sort(v.begin(), v.end(), complex_less);
  return v;
}

bool is_stable_eigenvalue(Complex lambda, bool discrete) {
  return discrete ? std::abs(lambda) < 1.0 : lambda.real() < 0.0;
}

bool is_stable(const ComplexVector& eig, bool discrete) {
  return std::all_of(eig.begin(), eig.end(),
                     [&](Complex z) { return is_stable_eigenvalue(z, discrete); });
}

double eigenvalue_set_distance(const ComplexVector& a, const ComplexVector& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  // Greedy nearest matching on sorted sets is exact for well-separated spectra and an
  // upper bound otherwise; for the sizes here (n ≤ 100) a full assignment is overkill.
  std::vector<bool> used(b.size(), false);
  double worst = 0.0;
  for (const auto& z : a) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t bi = 0;
    for (std::size_t j = 0; j < b.size(); ++j) {
      if (used[j]) continue;
      const double d = std::abs(z - b[j]);
      if (d < best) best = d, bi = j;
    }
    used[bi] = true;
    worst = std::max(worst, best);
  }
  return worst;
}

std::string format_complex(Complex z, int precision) {
  if (z.imag() == 0.0) return fmt::format("{:.{}g}", z.real(), precision);
  return fmt::format("{:.{}g}{}{:.{}g}i", z.real(), precision, z.imag() < 0 ? "-" : "+",
                     std::abs(z.imag()), precision);
}

}  // namespace ncs
