#include "ncs/core/analysis.hpp"

#include <fmt/format.h>

#include <limits>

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

StructuralReport analyze_structure(const Matrix& A, const Matrix& B, const Matrix& C,
                                   bool discrete) {
  StructuralReport r;
  const auto n = A.rows();
  r.n = static_cast<int>(n);
  r.rank_controllability = numerical_rank(controllability_matrix(A, B));
  r.rank_observability = numerical_rank(observability_matrix(A, C));
  r.controllable = r.rank_controllability == r.n;
  r.observable = r.rank_observability == r.n;
  r.stabilizable = r.detectable = true;

  const Eigen::MatrixXcd Ac = A.cast<Complex>();
  const Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(n, n);
  for (const Complex lambda : eigenvalues(A)) {
    ModeTest t;
    t.eigenvalue = lambda;
    t.stable = is_stable_eigenvalue(lambda, discrete);
    Eigen::MatrixXcd ctrb(n, n + B.cols());
    ctrb << Ac - lambda * I, B.cast<Complex>();
    Eigen::MatrixXcd obsv(n + C.rows(), n);
    obsv << Ac - lambda * I, C.cast<Complex>();
    t.rank_controllable = numerical_rank(ctrb, kPbhRelativeTolerance);
    t.rank_observable = numerical_rank(obsv, kPbhRelativeTolerance);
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
