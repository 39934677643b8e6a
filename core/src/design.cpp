#include "ncs/core/design.hpp"

#include <fmt/format.h>

#include <unsupported/Eigen/KroneckerProduct>

#include "ncs/core/slicot.hpp"

namespace ncs {
namespace {

bool is_positive_definite(const Matrix& M) {
  if (M.rows() != M.cols() || M.rows() == 0) return false;
  if (!M.isApprox(M.transpose(), 1e-12)) return false;
  Eigen::LLT<Matrix> llt(M);
  return llt.info() == Eigen::Success;
}

void require_square(const Matrix& M, Eigen::Index n, const char* name) {
  if (M.rows() != n || M.cols() != n) {
    throw std::invalid_argument(
        fmt::format("{} is {}x{}, expected {}x{}", name, M.rows(), M.cols(), n, n));
  }
}

}  // namespace

LqrDesign design_lqr(const StateSpace& d, const Matrix& Q, const Matrix& R) {
  d.validate("controller model");
  if (!d.discrete()) throw std::invalid_argument("design_lqr: needs the discrete model");
  require_square(Q, d.n(), "controller.Q");
  require_square(R, d.m(), "controller.R");
  if (!is_positive_definite(R)) {
    throw DesignError(
        "controller: R is singular or not positive definite; every input needs a cost");
  }
  const auto s = analyze_structure(d.A, d.B, d.C, true);
  if (!s.stabilizable) {
    throw DesignError("controller: (A, B) is not stabilisable, no feedback can stabilise:\n" +
                      s.describe_unstabilizable());
  }
  const auto ric = slicot::solve_riccati(slicot::TimeDomain::kDiscrete, d.A, d.B, Q, R);
  LqrDesign out;
  out.X = ric.X;
  out.K = (R + d.B.transpose() * ric.X * d.B).ldlt().solve(d.B.transpose() * ric.X * d.A);
  out.eig = eigenvalues(d.A - d.B * out.K);
  return out;
}

Matrix place(const Matrix& A, const Matrix& B, const ComplexVector& poles, bool discrete) {
  if (static_cast<Eigen::Index>(poles.size()) != A.rows()) {
    throw DesignError(
        fmt::format("pole placement needs {} poles, {} given", A.rows(), poles.size()));
  }
  const auto domain = discrete ? slicot::TimeDomain::kDiscrete : slicot::TimeDomain::kContinuous;
  return -slicot::place_poles_sb01bd(domain, A, B, poles);
}

Matrix ackermann(const Matrix& A, const Matrix& B, const ComplexVector& poles) {
  const auto n = A.rows();
  if (B.cols() != 1) throw std::invalid_argument("ackermann: single input only");
  if (static_cast<Eigen::Index>(poles.size()) != n) {
    throw DesignError(fmt::format("ackermann needs {} poles, {} given", n, poles.size()));
  }
  // φ(A) = Π (A − p_i I), evaluated in complex arithmetic; the result is real for a
  // conjugate-closed set.
  const Eigen::MatrixXcd Ac = A.cast<Complex>();
  Eigen::MatrixXcd phi = Eigen::MatrixXcd::Identity(n, n);
  for (const auto p : poles) phi = phi * (Ac - p * Eigen::MatrixXcd::Identity(n, n));
  const Matrix W = controllability_matrix(A, B);
  Eigen::FullPivLU<Matrix> lu(W);
  if (!lu.isInvertible()) throw DesignError("ackermann: (A, b) is not controllable");
  Matrix en = Matrix::Zero(1, n);
  en(0, n - 1) = 1.0;
  return en * lu.inverse() * phi.real();
}

Matrix steady_error_covariance(const Matrix& A, const Matrix& C, const Matrix& M, const Matrix& W,
                               const Matrix& V) {
  // Discrete Lyapunov P = F P Fᵀ + G, F = A(I − MC), G = A M V Mᵀ Aᵀ + W, solved by the
  // Kronecker form: n ≤ ~20 here, so n² unknowns are cheap and exact.
  const auto n = A.rows();
  const Matrix F = A * (Matrix::Identity(n, n) - M * C);
  const Matrix G = A * M * V * M.transpose() * A.transpose() + W;
  const Matrix K = Matrix::Identity(n * n, n * n) - Eigen::kroneckerProduct(F, F).eval();
  Eigen::Map<const Vector> g(G.data(), n * n);
  const Vector p = K.partialPivLu().solve(g);
  Matrix P = Eigen::Map<const Matrix>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

ObserverDesign design_kalman(const StateSpace& d, const Matrix& W, const Matrix& V) {
  d.validate("estimator model");
  require_square(W, d.n(), "estimator.W");
  require_square(V, d.p(), "estimator.V");
  if (!is_positive_definite(V)) {
    throw DesignError(
        "estimator: V is singular or not positive definite; a Kalman filter needs every "
        "measurement to carry noise");
  }
  const auto s = analyze_structure(d.A, d.B, d.C, true);
  if (!s.detectable) {
    throw DesignError("estimator: (A, C) is not detectable, no observer can converge:\n" +
                      s.describe_undetectable());
  }
  // Dual problem: the a-priori covariance solves the DARE of (Aᵀ, Cᵀ, W, V).
  const auto ric =
      slicot::solve_riccati(slicot::TimeDomain::kDiscrete, d.A.transpose(), d.C.transpose(), W, V);
  ObserverDesign o;
  o.P_prior = ric.X;
  const Matrix S = d.C * ric.X * d.C.transpose() + V;
  o.M = S.ldlt().solve(d.C * ric.X).transpose();
  o.L = d.A * o.M;
  o.eig = eigenvalues(d.A - o.L * d.C);
  return o;
}

ObserverDesign design_luenberger(const StateSpace& d, const ComplexVector& poles, const Matrix& W,
                                 const Matrix& V) {
  d.validate("estimator model");
  const auto s = analyze_structure(d.A, d.B, d.C, true);
  if (!s.detectable) {
    throw DesignError("estimator: (A, C) is not detectable, no observer can converge:\n" +
                      s.describe_undetectable());
  }
  const Matrix CA = d.C * d.A;
  ObserverDesign o;
  o.M = place(d.A.transpose(), CA.transpose(), poles, true).transpose();
  o.L = d.A * o.M;
  o.eig = eigenvalues(d.A - o.L * d.C);
  if (eigenvalue_set_distance(o.eig, poles) > 1e-6 * (1.0 + d.A.norm())) {
    throw DesignError(
        "estimator: the observer poles could not be placed (A is singular on an "
        "unobservable direction of (A, CA)); use kind = \"kalman\" or other poles");
  }
  o.P_prior = steady_error_covariance(d.A, d.C, o.M, W, V);
  return o;
}

Matrix joint_closed_loop(const StateSpace& d, const Matrix& K, const Matrix& M) {
  const auto n = d.A.rows();
  const Matrix I = Matrix::Identity(n, n);
  // x̂_{k|k} = MC x + (I − MC) x̂,  x⁺ = A x − BK x̂_{k|k},  x̂⁺ = (A − BK) x̂_{k|k}.
  Matrix filt(n, 2 * n);
  filt << M * d.C, I - M * d.C;
  Matrix plant_x(n, 2 * n);
  plant_x << d.A, Matrix::Zero(n, n);
  Matrix Phi(2 * n, 2 * n);
  Phi.topRows(n) = plant_x - d.B * K * filt;
  Phi.bottomRows(n) = (d.A - d.B * K) * filt;
  // (x, e) = T (x, x̂) with T = [I 0; I −I], T⁻¹ = T.
  Matrix T(2 * n, 2 * n);
  T << I, Matrix::Zero(n, n), I, -I;
  return T * Phi * T;
}

Matrix discrete_lyapunov(const Matrix& F, const Matrix& G) {
  const auto n = F.rows();
  const Matrix K = Matrix::Identity(n * n, n * n) - Eigen::kroneckerProduct(F, F).eval();
  Eigen::Map<const Vector> g(G.data(), n * n);
  const Vector x = K.partialPivLu().solve(g);
  const Matrix X = Eigen::Map<const Matrix>(x.data(), n, n);
  return 0.5 * (X + X.transpose());
}

StationaryCovariance stationary_closed_loop_covariance(const StateSpace& d, const Matrix& K,
                                                       const Matrix& M, const Matrix& W,
                                                       const Matrix& V,
                                                       const LoopArrivals& arrivals) {
  for (const auto& [what, p] :
       {std::pair{"sensor", arrivals.sensor}, std::pair{"command", arrivals.command}}) {
    if (!(p >= 0.0 && p <= 1.0))
      throw std::invalid_argument(
          fmt::format("{} arrival probability {} is not in [0, 1]", what, p));
  }
  const auto n = d.A.rows(), p = d.C.rows(), m = d.B.cols();
  require_square(W, n, "plant.W");
  require_square(V, p, "plant.V");
  const Matrix I = Matrix::Identity(n, n);
  StationaryCovariance out;
  out.arrival = arrivals.sensor;
  out.command_arrival = arrivals.command;
  out.missing_command = arrivals.missing_command;
  // Without its command a period gets h·u_{k−1}: the held input, or u⁰ (h = 0).
  const double h = arrivals.missing_command == MissingCommand::kHold ? 1.0 : 0.0;
  // An arrival: x̂_{k|k} = x − (I − MC) e + M v and u_k = −K x̂_{k|k}, so
  //   x⁺ = (A − BK) x + BK (I − MC) e − BKM v + w,   e⁺ = A (I − MC) e − AM v + w.
  // Its command lost: the estimator heard no command either and predicts with h·u_{k−1}:
  //   x⁺ = A x + h B u_{k−1} + w,   e⁺ = A (I − MC) e − AM v + w,   u becomes h·u_{k−1}.
  // A lost measurement brings no command at all:
  //   x⁺ = A x + h B u_{k−1} + w,   e⁺ = A e + w.
  const Matrix IMC = I - M * d.C;
  const Matrix Znm = Matrix::Zero(n, m), Zmn = Matrix::Zero(m, n), Znp = Matrix::Zero(n, p);
  const Matrix hB = h * d.B, hI = h * Matrix::Identity(m, m);
  out.F_arrived = Matrix::Zero(2 * n + m, 2 * n + m);
  out.F_arrived << d.A - d.B * K, d.B * K * IMC, Znm, Matrix::Zero(n, n), d.A * IMC, Znm, -K,
      K * IMC, Matrix::Zero(m, m);
  out.G_arrived = Matrix::Zero(2 * n + m, n + p);
  out.G_arrived << I, -d.B * K * M, I, -d.A * M, Zmn, -K * M;
  out.F_undelivered = Matrix::Zero(2 * n + m, 2 * n + m);
  out.F_undelivered << d.A, Matrix::Zero(n, n), hB, Matrix::Zero(n, n), d.A * IMC, Znm, Zmn, Zmn,
      hI;
  out.G_undelivered = Matrix::Zero(2 * n + m, n + p);
  out.G_undelivered << I, Znp, I, -d.A * M, Matrix::Zero(m, n + p);
  out.F_lost = Matrix::Zero(2 * n + m, 2 * n + m);
  out.F_lost << d.A, Matrix::Zero(n, n), hB, Matrix::Zero(n, n), d.A, Znm, Zmn, Zmn, hI;
  out.G_lost = Matrix::Zero(2 * n + m, n + p);
  out.G_lost << I, Znp, I, Znp, Matrix::Zero(m, n + p);
  Matrix noise = Matrix::Zero(n + p, n + p);
  noise.topLeftCorner(n, n) = W;
  noise.bottomRightCorner(p, p) = V;
  const double pr[3] = {arrivals.sensor * arrivals.command,
                        arrivals.sensor * (1.0 - arrivals.command), 1.0 - arrivals.sensor};
  const Matrix* F[3] = {&out.F_arrived, &out.F_undelivered, &out.F_lost};
  const Matrix* G[3] = {&out.G_arrived, &out.G_undelivered, &out.G_lost};
  // Second moment of a Bernoulli jump linear system: Σ = E[F Σ Fᵀ] + E[G N Gᵀ], i.e.
  // (I − E[F ⊗ F]) vec Σ = vec E[G N Gᵀ]; it exists iff ρ(E[F ⊗ F]) < 1.
  const auto q = 2 * n + m;
  Matrix FF = Matrix::Zero(q * q, q * q);
  Matrix GNG = Matrix::Zero(q, q);
  for (int i = 0; i < 3; ++i) {
    if (pr[i] == 0.0) continue;
    FF += pr[i] * Eigen::kroneckerProduct(*F[i], *F[i]).eval();
    GNG += pr[i] * (*G[i]) * noise * G[i]->transpose();
  }
  const Eigen::EigenSolver<Matrix> eig(FF, false);
  out.mean_square_radius = eig.eigenvalues().cwiseAbs().maxCoeff();
  out.exists = out.mean_square_radius < 1.0;
  if (!out.exists) return out;
  const Matrix L = Matrix::Identity(q * q, q * q) - FF;
  Eigen::Map<const Vector> g(GNG.data(), q * q);
  const Vector x = L.partialPivLu().solve(g);
  const Matrix X = Eigen::Map<const Matrix>(x.data(), q, q);
  out.joint = 0.5 * (X + X.transpose());
  return out;
}

SeparationCheck check_separation(const StateSpace& d, const Matrix& K,
                                 const ObserverDesign& observer) {
  SeparationCheck c;
  c.eig_joint = eigenvalues(joint_closed_loop(d, K, observer.M));
  c.eig_union = eigenvalues(d.A - d.B * K);
  const auto eo = eigenvalues(d.A - observer.L * d.C);
  c.eig_union.insert(c.eig_union.end(), eo.begin(), eo.end());
  std::sort(c.eig_union.begin(), c.eig_union.end(), [](Complex a, Complex b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  c.error = eigenvalue_set_distance(c.eig_joint, c.eig_union);
  return c;
}

ComplexVector poles_s_to_z(const ComplexVector& s, double Ts) {
  ComplexVector z;
  z.reserve(s.size());
  for (auto p : s) z.push_back(std::exp(p * Ts));
  return z;
}

}  // namespace ncs
