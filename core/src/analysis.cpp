#include "ncs/core/analysis.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ncs/core/slicot.hpp"
#include "ncs/core/state_space.hpp"

namespace ncs {

Matrix controllability_matrix(const Matrix& A, const Matrix& B) {
  const auto n = A.rows(), m = B.cols();
  Matrix W(n, n * m);
  Matrix block = B;
  for (Eigen::Index i = 0; i < n; ++i) {
    W.middleCols(i * m, m) = block;
    block = A * block;
  }
  return W;
}

Matrix observability_matrix(const Matrix& A, const Matrix& C) {
  return controllability_matrix(A.transpose(), C.transpose()).transpose();
}

template <typename M>
static int rank_by_svd(const M& X, double rel_tol) {
  if (X.size() == 0) return 0;
  Eigen::JacobiSVD<M> svd(X);
  const auto& s = svd.singularValues();
  if (rel_tol < 0.0) {
    rel_tol =
        static_cast<double>(std::max(X.rows(), X.cols())) * std::numeric_limits<double>::epsilon();
  }
  const double tol = rel_tol * s(0);
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) r += s(i) > tol ? 1 : 0;
  return r;
}

int numerical_rank(const Eigen::MatrixXcd& M, double rel_tol) { return rank_by_svd(M, rel_tol); }
int numerical_rank(const Matrix& M, double rel_tol) { return rank_by_svd(M, rel_tol); }

namespace {

// rank [A − λI, B] = NCONT + rank(A_u − λI) in the staircase coordinates of (A, B), because
// [A_c − λI, B_c] has full row rank for every λ. Singular values of A_u − λI count above
// kPbhRelativeTolerance·‖[A − λI, B]‖_F, the scale of the whole PBH matrix.
int pbh_rank(const slicot::ControllableSplit& split, Complex lambda, double a_frobenius2,
             Complex a_trace, double b_frobenius2, Eigen::Index n) {
  const Eigen::Index k = split.uncontrollable_block.rows();
  if (k == 0) return split.controllable_order;
  const double scale2 = a_frobenius2 - 2.0 * (std::conj(lambda) * a_trace).real() +
                        static_cast<double>(n) * std::norm(lambda) + b_frobenius2;
  const double tol = kPbhRelativeTolerance * std::sqrt(std::max(scale2, 0.0));
  const Eigen::MatrixXcd shifted =
      split.uncontrollable_block.cast<Complex>() - lambda * Eigen::MatrixXcd::Identity(k, k);
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(shifted);
  int rank = 0;
  for (Eigen::Index i = 0; i < k; ++i) rank += svd.singularValues()(i) > tol ? 1 : 0;
  return split.controllable_order + rank;
}

}  // namespace

StructuralReport analyze_structure(const Matrix& A, const Matrix& B, const Matrix& C,
                                   bool discrete) {
  StructuralReport r;
  const auto n = A.rows();
  r.n = static_cast<int>(n);
  // One staircase reduction per side, O(n³); observability is controllability of (Aᵀ, Cᵀ).
  const auto reachable = slicot::controllable_split(A, B, kPbhRelativeTolerance);
  const auto observed =
      slicot::controllable_split(A.transpose(), C.transpose(), kPbhRelativeTolerance);
  r.rank_controllability = reachable.controllable_order;
  r.rank_observability = observed.controllable_order;
  r.controllable = r.rank_controllability == r.n;
  r.observable = r.rank_observability == r.n;
  r.stabilizable = r.detectable = true;

  const double a_frobenius2 = A.squaredNorm();
  const Complex a_trace = A.trace();
  for (const Complex lambda : eigenvalues(A)) {
    ModeTest t;
    t.eigenvalue = lambda;
    t.stable = is_stable_eigenvalue(lambda, discrete);
    t.rank_controllable = pbh_rank(reachable, lambda, a_frobenius2, a_trace, B.squaredNorm(), n);
    t.rank_observable = pbh_rank(observed, lambda, a_frobenius2, a_trace, C.squaredNorm(), n);
    t.controllable = t.rank_controllable == r.n;
    t.observable = t.rank_observable == r.n;
    if (!t.stable && !t.controllable) r.stabilizable = false;
    if (!t.stable && !t.observable) r.detectable = false;
    r.modes.push_back(t);
  }
  return r;
}

std::string StructuralReport::describe_undetectable() const {
  std::string out;
  for (const auto& t : modes) {
    if (t.stable || t.observable) continue;
    out += fmt::format("mode λ = {} is unstable and unobservable: rank [A − λI; C] = {} < {}\n",
                       format_complex(t.eigenvalue), t.rank_observable, n);
  }
  return out;
}

std::string StructuralReport::describe_unstabilizable() const {
  std::string out;
  for (const auto& t : modes) {
    if (t.stable || t.controllable) continue;
    out += fmt::format("mode λ = {} is unstable and uncontrollable: rank [A − λI, B] = {} < {}\n",
                       format_complex(t.eigenvalue), t.rank_controllable, n);
  }
  return out;
}

}  // namespace ncs
