#include "ncs/core/state_space.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "ncs/core/sample_clock.hpp"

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

DelayedZoh discretize_zoh_delayed(const StateSpace& c, double Ts, double delay_s) {
  c.validate("discretize_zoh_delayed");
  if (!(Ts > 0.0 && std::isfinite(Ts)))
    throw std::invalid_argument(fmt::format("discretize_zoh_delayed: Ts must be > 0, got {}", Ts));
  if (!(delay_s >= 0.0 && std::isfinite(delay_s)))
    throw std::invalid_argument(
        fmt::format("discretize_zoh_delayed: the delay must be >= 0 s, got {}", delay_s));
  if (c.discrete() && std::abs(c.Ts - Ts) > 1e-12 * Ts)
    throw std::invalid_argument(fmt::format(
        "discretize_zoh_delayed: the model is discrete at Ts = {} s, asked for {} s", c.Ts, Ts));
  DelayedZoh z;
  z.Ts = Ts;
  z.delay_s = delay_s;
  z.C = c.C;
  z.D = c.D;
  // Whole periods first, in integer nanoseconds as the loop counts time, so 0.02 s at
  // Ts = 0.01 s is two periods and not 1.999….
  const auto period_ns = period_ns_of(Ts), delay_ns = nanoseconds_of(delay_s);
  z.whole_periods = period_ns > 0 ? delay_ns / period_ns : 0;
  const auto fraction_ns = period_ns > 0 ? delay_ns % period_ns : 0;
  const int n = c.n(), m = c.m();
  if (c.discrete()) {
    z.Phi = c.A;
    z.Gamma0 = c.B;
    z.Gamma1 = Matrix::Zero(n, m);
    return z;
  }
  z.fraction_s = static_cast<double>(fraction_ns) * 1e-9;
  // c2d's block matrix M = [[A, B], [0, 0]]: e^{M t} = [[e^{At}, ∫₀ᵗ e^{As} ds B], [0, I]].
  // Over Ts − τ it gives e^{A(Ts−τ)} and Γ₀; over τ the integral that Γ₁ carries forward.
  // Their product is e^{M Ts}, so Φ = e^{A Ts} comes from the same two factors.
  Matrix M = Matrix::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = c.A;
  M.topRightCorner(n, m) = c.B;
  const double after = Ts - z.fraction_s;
  const Matrix E_after = expm(M, after);
  const Matrix E_before = expm(M, z.fraction_s);
  z.Phi = E_after.topLeftCorner(n, n) * E_before.topLeftCorner(n, n);
  z.Gamma0 = E_after.topRightCorner(n, m);
  z.Gamma1 = E_after.topLeftCorner(n, n) * E_before.topRightCorner(n, m);
  return z;
}

std::int64_t DelayedZoh::past_inputs() const {
  const bool straddles = fraction_s > 0.0;
  const bool feedthrough = D.size() > 0 && D.cwiseAbs().maxCoeff() > 0.0;
  // y_k = C x_k + D u(t_k) reads the input in effect at t_k, u_{k−d−1}.
  return whole_periods + ((straddles || feedthrough) ? 1 : 0);
}

StateSpace DelayedZoh::augmented() const {
  if (past_inputs() > kMaxAugmentedPastInputs)
    throw std::invalid_argument(
        fmt::format("DelayedZoh::augmented: {} past inputs, more than the {} it builds",
                    past_inputs(), kMaxAugmentedPastInputs));
  const int n = static_cast<int>(Phi.rows()), m = static_cast<int>(Gamma0.cols());
  const int q = static_cast<int>(past_inputs()), d = static_cast<int>(whole_periods);
  const int N = n + q * m;
  StateSpace s;
  s.Ts = Ts;
  s.A = Matrix::Zero(N, N);
  s.B = Matrix::Zero(N, m);
  s.A.topLeftCorner(n, n) = Phi;
  // Slot j (1-based) of z holds u_{k−j}, at rows n + (j − 1) m.
  auto slot = [&](int j) { return n + (j - 1) * m; };
  if (d == 0) {
    s.B.topRows(n) = Gamma0;
  } else {
    s.A.block(0, slot(d), n, m) = Gamma0;
  }
  if (fraction_s > 0.0) s.A.block(0, slot(d + 1), n, m) = Gamma1;
  if (q >= 1) s.B.block(slot(1), 0, m, m) = Matrix::Identity(m, m);
  for (int j = 2; j <= q; ++j) s.A.block(slot(j), slot(j - 1), m, m) = Matrix::Identity(m, m);
  s.C = Matrix::Zero(C.rows(), N);
  s.C.leftCols(n) = C;
  s.D = Matrix::Zero(C.rows(), m);
  if (q >= d + 1 && D.size() > 0) {
    s.C.block(0, slot(d + 1), C.rows(), m) = D;
  } else if (D.size() > 0) {
    s.D = D;
  }
  return s;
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
