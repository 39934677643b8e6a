#include "ncs/core/design.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <future>
#include <unsupported/Eigen/KroneckerProduct>
#include <utility>
#include <vector>

#include "ncs/core/slicot.hpp"
#include "ncs/core/symmetrize.hpp"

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

LqrDesign design_lqr(const StateSpace& d, const Matrix& Q, const Matrix& R,
                     const StructuralReport* structure) {
  d.validate("controller model");
  if (!d.discrete()) throw std::invalid_argument("design_lqr: needs the discrete model");
  require_square(Q, d.n(), "controller.Q");
  require_square(R, d.m(), "controller.R");
  if (!is_positive_definite(R)) {
    throw DesignError(
        "controller: R is singular or not positive definite; every input needs a cost");
  }
  const StructuralReport s = structure ? *structure : analyze_structure(d.A, d.B, d.C, true);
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
  // P = F P Fᵀ + G with F = A(I − MC), G = A M V Mᵀ Aᵀ + W.
  const auto n = A.rows();
  const Matrix F = A * (Matrix::Identity(n, n) - M * C);
  const Matrix AM = A * M;
  const Matrix G = AM * V * AM.transpose() + W;
  return discrete_lyapunov(F, G);
}

ObserverDesign design_kalman(const StateSpace& d, const Matrix& W, const Matrix& V,
                             const StructuralReport* structure) {
  d.validate("estimator model");
  require_square(W, d.n(), "estimator.W");
  require_square(V, d.p(), "estimator.V");
  if (!is_positive_definite(V)) {
    throw DesignError(
        "estimator: V is singular or not positive definite; a Kalman filter needs every "
        "measurement to carry noise");
  }
  const StructuralReport s = structure ? *structure : analyze_structure(d.A, d.B, d.C, true);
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
                                 const Matrix& V, const StructuralReport* structure) {
  d.validate("estimator model");
  const StructuralReport s = structure ? *structure : analyze_structure(d.A, d.B, d.C, true);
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
  return slicot::solve_stein(F, 0.5 * (G + G.transpose()));
}

namespace {

// Up to this joint order q the lossy loop's second moment is solved in its Kronecker form
// (q² unknowns, O(q⁶)): exact and cheap for the shipped plants (q ≤ 10) and the oracle of
// the matrix-free path above it, which is O(q³) per operator application.
constexpr Eigen::Index kKroneckerMaxOrder = 20;

// 𝓛(X) = Σ pᵢ Fᵢ X Fᵢᵀ over the modes with pᵢ > 0.
struct JumpOperator {
  std::vector<double> p;
  std::vector<const Matrix*> F;
  Matrix operator()(const Matrix& X) const {
    Matrix out = Matrix::Zero(X.rows(), X.cols());
    for (std::size_t i = 0; i < p.size(); ++i)
      out.noalias() += p[i] * (*F[i] * X * F[i]->transpose());
    return out;
  }
};

// Collatz–Wielandt bracket of ρ(𝓛) from a positive definite X: 𝓛 maps the PSD cone into
// itself, so αX ≤ 𝓛(X) ≤ βX (Loewner order) gives α ≤ ρ ≤ β, with α and β the extreme
// eigenvalues of X^{-1/2} 𝓛(X) X^{-1/2}. False when X is not positive definite.
bool perron_bracket(const JumpOperator& L, Matrix X, double& lower, double& upper) {
  symmetrize(X);
  if (X.trace() < 0.0) X = -X;
  const Eigen::LLT<Matrix> chol(X);
  if (chol.info() != Eigen::Success) return false;
  const Matrix Y = L(X);
  const Matrix left = chol.matrixL().solve(Y);
  const Matrix M = chol.matrixL().solve(left.transpose());  // L⁻¹ 𝓛(X) L⁻ᵀ
  const Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return false;
  lower = es.eigenvalues()(0);
  upper = es.eigenvalues()(es.eigenvalues().size() - 1);
  return true;
}

// ρ(𝓛) by Arnoldi on the symmetric matrices (𝓛 maps them to themselves, and its Perron
// eigenvalue ρ has a positive semidefinite eigenvector, so the Krylov space of I holds it).
// The dominant Ritz pair is accepted once its residual is below 1e-10·ρ and, where its
// vector is positive definite, the Collatz–Wielandt bracket it gives is within 1e-6·ρ: the
// operator is far from normal, and a small residual alone once accepted a value 2e-6 off.
// The basis grows to 300 vectors (or 512 MiB) before a restart from the best Ritz vector.
double jump_spectral_radius(const JumpOperator& L, Eigen::Index q) {
  const Eigen::Index dim = q * q;
  constexpr Eigen::Index kMaxBytes = Eigen::Index{512} << 20;
  const Eigen::Index k =
      std::min<Eigen::Index>({dim, 300, std::max<Eigen::Index>(20, kMaxBytes / (8 * dim))});
  constexpr Eigen::Index kCheckEvery = 20;
  constexpr int kRestarts = 10;
  constexpr double kResidualTol = 1e-10, kBracketTol = 1e-6;
  Vector start = Eigen::Map<const Vector>(Matrix::Identity(q, q).eval().data(), dim);
  double estimate = 0.0;
  Matrix V(dim, k + 1);
  Matrix H(k + 1, k);
  for (int restart = 0; restart < kRestarts; ++restart) {
    V.setZero();
    H.setZero();
    V.col(0) = start.normalized();
    Eigen::VectorXcd y;
    for (Eigen::Index j = 0; j < k; ++j) {
      const Matrix X = Eigen::Map<const Matrix>(V.col(j).data(), q, q);
      const Matrix Y = L(X);
      Vector w = Eigen::Map<const Vector>(Y.data(), dim);
      for (int pass = 0; pass < 2; ++pass) {  // Gram–Schmidt twice keeps V orthonormal
        const Vector h = V.leftCols(j + 1).transpose() * w;
        w.noalias() -= V.leftCols(j + 1) * h;
        H.col(j).head(j + 1) += h;
      }
      H(j + 1, j) = w.norm();
      const bool invariant = H(j + 1, j) <= 1e-14 * H.col(j).head(j + 1).norm();
      if (!invariant) V.col(j + 1) = w / H(j + 1, j);
      const Eigen::Index steps = j + 1;
      if (!invariant && steps % kCheckEvery != 0 && steps != k) continue;
      const Eigen::EigenSolver<Matrix> es(H.topLeftCorner(steps, steps), true);
      if (es.info() != Eigen::Success)
        throw NumericalError("mean-square radius: Hessenberg QR failed");
      Eigen::Index best = 0;
      for (Eigen::Index i = 1; i < steps; ++i)
        if (std::abs(es.eigenvalues()(i)) > std::abs(es.eigenvalues()(best))) best = i;
      estimate = std::abs(es.eigenvalues()(best));
      y = es.eigenvectors().col(best);
      const double residual = invariant ? 0.0 : H(steps, j) * std::abs(y(j)) / y.norm();
      const Vector x = V.leftCols(steps) * y.real();
      start = x.norm() > 0.0 ? x : Vector(V.leftCols(steps) * y.imag());
      if (residual > kResidualTol * std::max(estimate, 1e-300)) {
        if (invariant) break;
        continue;
      }
      double lower = 0.0, upper = 0.0;
      if (!perron_bracket(L, Eigen::Map<const Matrix>(start.data(), q, q), lower, upper))
        return estimate;  // a singular Perron vector: no bracket, the residual decides
      if (upper - lower <= kBracketTol * upper) return std::clamp(estimate, lower, upper);
      if (invariant) break;
    }
  }
  throw NumericalError(fmt::format(
      "mean-square radius: Arnoldi on the {}-dimensional jump operator did not converge in {} "
      "restarts (estimate {})",
      dim, kRestarts, estimate));
}

// Σ = 𝓛(Σ) + Q by the regular splitting 𝓛 = 𝓛₀ + 𝓛₁ with 𝓛₀(X) = p₀F₀XF₀ᵀ: each step one
// Stein solve on a single Schur factorisation of √p₀F₀. It converges iff ρ(𝓛) < 1.
Matrix jump_second_moment(const JumpOperator& L, const Matrix& Q) {
  const slicot::SteinSolver stein(std::sqrt(L.p[0]) * *L.F[0]);
  JumpOperator rest = L;
  rest.p.erase(rest.p.begin());
  rest.F.erase(rest.F.begin());
  Matrix X = stein.solve(Q);
  // ρ(E[F⊗F]) < 1 was established first, so this converges; a budget keeps a loop at the
  // very edge of mean-square stability from running unbounded.
  constexpr int kMaxSteps = 5000;
  for (int step = 0; step < kMaxSteps; ++step) {
    const Matrix R = rest(X) + Q;
    Matrix next = stein.solve(0.5 * (R + R.transpose()));
    const double change = (next - X).norm();
    X = std::move(next);
    if (change <= 1e-13 * X.norm()) return X;
  }
  throw NumericalError(fmt::format(
      "stationary covariance: the splitting iteration did not converge in {} steps (the loop "
      "is at the edge of mean-square stability)",
      kMaxSteps));
}

// Every sample arrives: F_arrived is block triangular in (x, e) with a zero u column, so the
// second moment splits into two n×n Stein equations (e, then x) and one Sylvester equation
// (x, e) on the Schur forms of A − BK and A(I − MC), instead of one Stein equation of order
// 2n + m; the u blocks follow from u_k = H (x, e)_k + G_u w_k. Its radius is
// max(ρ(A − BK), ρ(A(I − MC)))².
StationaryCovariance every_sample_arrives(const StateSpace& d, const Matrix& GNG,
                                          StationaryCovariance out) {
  const auto n = d.A.rows(), m = d.B.cols();
  const Matrix& F = out.F_arrived;
  const Matrix A_cl = F.topLeftCorner(n, n);    // A − BK
  const Matrix coupling = F.block(0, n, n, n);  // BK(I − MC)
  const Matrix F_e = F.block(n, n, n, n);       // A(I − MC)
  // The two blocks' Schur forms side by side: DGEES takes no lock (a task is deferred when
  // no thread can be made). An error of x_side's still comes first.
  auto e_factored = std::async(std::launch::async | std::launch::deferred,
                               [&F_e] { return slicot::SteinSolver(F_e); });
  const slicot::SteinSolver x_side(A_cl);
  const slicot::SteinSolver e_side = e_factored.get();
  const double rho = std::max(x_side.spectral_radius(), e_side.spectral_radius());
  out.mean_square_radius = rho * rho;
  out.exists = out.mean_square_radius < 1.0;
  if (!out.exists) return out;
  const Matrix S_ee = e_side.solve(GNG.block(n, n, n, n));
  const Matrix S_xe =
      x_side.solve_sylvester(e_side, coupling * S_ee * F_e.transpose() + GNG.block(0, n, n, n));
  const Matrix cross = A_cl * S_xe * coupling.transpose();
  const Matrix S_xx = x_side.solve(GNG.topLeftCorner(n, n) + cross + cross.transpose() +
                                   coupling * S_ee * coupling.transpose());
  Matrix S_z(2 * n, 2 * n);
  S_z << S_xx, S_xe, S_xe.transpose(), S_ee;
  const Matrix H = F.bottomLeftCorner(m, 2 * n);  // u_k = H (x, e)_k − KM v_k
  // GNG = G N Gᵀ holds the noise's (x, e)–u and u–u blocks already.
  out.joint.resize(2 * n + m, 2 * n + m);
  out.joint.topLeftCorner(2 * n, 2 * n) = S_z;
  out.joint.topRightCorner(2 * n, m) =
      F.topLeftCorner(2 * n, 2 * n) * S_z * H.transpose() + GNG.topRightCorner(2 * n, m);
  out.joint.bottomLeftCorner(m, 2 * n) = out.joint.topRightCorner(2 * n, m).transpose();
  out.joint.bottomRightCorner(m, m) = H * S_z * H.transpose() + GNG.bottomRightCorner(m, m);
  symmetrize(out.joint);
  return out;
}

}  // namespace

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
  JumpOperator L;
  Matrix GNG = Matrix::Zero(q, q);
  for (int i = 0; i < 3; ++i) {
    if (pr[i] == 0.0) continue;
    L.p.push_back(pr[i]);
    L.F.push_back(F[i]);
    GNG += pr[i] * (*G[i]) * noise * G[i]->transpose();
  }
  symmetrize(GNG);
  // The most likely mode leads: the splitting iteration converges fastest around it.
  const auto lead = std::max_element(L.p.begin(), L.p.end()) - L.p.begin();
  std::swap(L.p[0], L.p[static_cast<std::size_t>(lead)]);
  std::swap(L.F[0], L.F[static_cast<std::size_t>(lead)]);
  if (pr[0] == 1.0) return every_sample_arrives(d, GNG, std::move(out));
  if (L.p.size() == 1) {
    // One mode: E[F ⊗ F] = p F ⊗ F has eigenvalues p λᵢλⱼ, so the radius is p ρ(F)², and
    // Σ solves one Stein equation.
    const slicot::SteinSolver stein(std::sqrt(L.p[0]) * *L.F[0]);
    out.mean_square_radius = stein.spectral_radius() * stein.spectral_radius();
    out.exists = out.mean_square_radius < 1.0;
    if (out.exists) out.joint = stein.solve(GNG);
    return out;
  }
  if (q <= kKroneckerMaxOrder) {
    Matrix FF = Matrix::Zero(q * q, q * q);
    for (std::size_t i = 0; i < L.p.size(); ++i)
      FF += L.p[i] * Eigen::kroneckerProduct(*L.F[i], *L.F[i]).eval();
    const Eigen::EigenSolver<Matrix> eig(FF, false);
    out.mean_square_radius = eig.eigenvalues().cwiseAbs().maxCoeff();
    out.exists = out.mean_square_radius < 1.0;
    if (!out.exists) return out;
    const Matrix I_minus_FF = Matrix::Identity(q * q, q * q) - FF;
    Eigen::Map<const Vector> g(GNG.data(), q * q);
    const Vector x = I_minus_FF.partialPivLu().solve(g);
    const Matrix X = Eigen::Map<const Matrix>(x.data(), q, q);
    out.joint = 0.5 * (X + X.transpose());
    return out;
  }
  out.mean_square_radius = jump_spectral_radius(L, q);
  out.exists = out.mean_square_radius < 1.0;
  if (out.exists) out.joint = jump_second_moment(L, GNG);
  return out;
}

SeparationCheck check_separation(const StateSpace& d, const Matrix& K,
                                 const ObserverDesign& observer,
                                 const ComplexVector* eig_controller) {
  const auto by_real_then_imaginary = [](Complex a, Complex b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  };
  SeparationCheck c;
  const Matrix J = joint_closed_loop(d, K, observer.M);
  // Composed right, J is block upper triangular in (x, e) up to rounding, and then its
  // spectrum is that of its diagonal blocks: two n×n eigenproblems instead of one 2n×2n.
  const auto n = d.A.rows();
  if (J.bottomLeftCorner(n, n).norm() <= 1e-12 * (1.0 + J.norm())) {
    c.eig_joint = eigenvalues(J.topLeftCorner(n, n));
    const auto lower = eigenvalues(J.bottomRightCorner(n, n));
    c.eig_joint.insert(c.eig_joint.end(), lower.begin(), lower.end());
    std::sort(c.eig_joint.begin(), c.eig_joint.end(), by_real_then_imaginary);
  } else {
    c.eig_joint = eigenvalues(J);
  }
  c.eig_union = eig_controller ? *eig_controller : eigenvalues(d.A - d.B * K);
  c.eig_union.insert(c.eig_union.end(), observer.eig.begin(), observer.eig.end());
  std::sort(c.eig_union.begin(), c.eig_union.end(), by_real_then_imaginary);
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
