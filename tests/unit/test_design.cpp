// Discretisation, structural tests, pole placement, observers and the separation principle.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <random>
#include <unsupported/Eigen/KroneckerProduct>

#include "ncs/core/design.hpp"
#include "ncs/core/models.hpp"
#include "ncs/core/slicot.hpp"

using namespace ncs;

namespace {

Matrix mat(int r, int c, std::initializer_list<double> xs) {
  Matrix M(r, c);
  auto it = xs.begin();
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) M(i, j) = *it++;
  return M;
}

}  // namespace

TEST(Discretization, DoubleIntegratorClosedForm) {
  const double T = 0.1;
  StateSpace c{mat(2, 2, {0, 1, 0, 0}), mat(2, 1, {0, 1}), mat(1, 2, {1, 0}), Matrix::Zero(1, 1),
               0};
  const auto d = discretize_zoh(c, T);
  EXPECT_TRUE(d.A.isApprox(mat(2, 2, {1, T, 0, 1}), 1e-14));
  EXPECT_TRUE(d.B.isApprox(mat(2, 1, {T * T / 2, T}), 1e-14));
  EXPECT_DOUBLE_EQ(d.Ts, T);
}

TEST(Discretization, FirstOrderLagClosedForm) {
  // ẋ = −x/τ + u/τ: A_d = e^{−T/τ}, B_d = 1 − e^{−T/τ}.
  const double tau = 0.7, T = 0.05;
  StateSpace c{mat(1, 1, {-1 / tau}), mat(1, 1, {1 / tau}), mat(1, 1, {1}), mat(1, 1, {0}), 0};
  const auto d = discretize_zoh(c, T);
  EXPECT_NEAR(d.A(0, 0), std::exp(-T / tau), 1e-15);
  EXPECT_NEAR(d.B(0, 0), 1 - std::exp(-T / tau), 1e-15);
}

TEST(Discretization, ExponentialOfRotationGenerator) {
  const double w = 2.0, t = 0.3;
  const Matrix E = expm(mat(2, 2, {0, -w, w, 0}), t);
  EXPECT_TRUE(E.isApprox(
      mat(2, 2, {std::cos(w * t), -std::sin(w * t), std::sin(w * t), std::cos(w * t)}), 1e-14));
  // Eigen's Padé and SLICOT's MB05OD agree.
  EXPECT_TRUE(E.isApprox(slicot::matrix_exponential(mat(2, 2, {0, -w, w, 0}), t), 1e-13));
}

TEST(Structure, ControllableAndObservable) {
  const auto r =
      analyze_structure(mat(2, 2, {0, 1, 0, 0}), mat(2, 1, {0, 1}), mat(1, 2, {1, 0}), false);
  EXPECT_TRUE(r.controllable);
  EXPECT_TRUE(r.observable);
  EXPECT_EQ(r.rank_controllability, 2);
  for (const auto& m : r.modes) EXPECT_TRUE(m.controllable && m.observable);
}

TEST(Structure, UncontrollableButStabilizable) {
  // Mode −3 is not reachable from u but stable; mode +1 is reachable.
  const auto r =
      analyze_structure(mat(2, 2, {1, 0, 0, -3}), mat(2, 1, {1, 0}), mat(1, 2, {1, 1}), false);
  EXPECT_FALSE(r.controllable);
  EXPECT_EQ(r.rank_controllability, 1);
  EXPECT_TRUE(r.stabilizable);
  ASSERT_EQ(r.modes.size(), 2u);
  EXPECT_DOUBLE_EQ(r.modes[0].eigenvalue.real(), -3.0);
  EXPECT_FALSE(r.modes[0].controllable);
  EXPECT_TRUE(r.modes[1].controllable);
}

TEST(Structure, UnstableUnobservableModeIsUndetectableAndNamed) {
  // The mode at s = 2 is unstable and the output cannot see it.
  const Matrix A = mat(3, 3, {-1, 0, 0, 0, 2, 0, 0, 0, -4});
  const Matrix B = mat(3, 1, {1, 1, 1});
  const Matrix C = mat(1, 3, {1, 0, 1});
  const auto r = analyze_structure(A, B, C, false);
  EXPECT_FALSE(r.observable);
  EXPECT_FALSE(r.detectable);
  EXPECT_TRUE(r.stabilizable);
  EXPECT_NE(r.describe_undetectable().find("λ = 2 "), std::string::npos)
      << r.describe_undetectable();
  // The design refuses it and says which mode.
  const auto d = discretize_zoh({A, B, C, Matrix::Zero(1, 1), 0}, 0.1);
  try {
    design_kalman(d, Matrix::Identity(3, 3), Matrix::Identity(1, 1));
    FAIL() << "an undetectable pair was accepted";
  } catch (const DesignError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("not detectable"), std::string::npos) << what;
    EXPECT_NE(what.find(format_complex(std::exp(2.0 * 0.1))), std::string::npos) << what;
  }
}

TEST(Design, LqrRefusesUnstabilizableAndSingularR) {
  const StateSpace d{mat(2, 2, {1.2, 0, 0, 0.5}), mat(2, 1, {0, 1}), mat(1, 2, {1, 1}),
                     Matrix::Zero(1, 1), 0.1};
  EXPECT_THROW(design_lqr(d, Matrix::Identity(2, 2), Matrix::Identity(1, 1)), DesignError);
  const StateSpace ok{mat(2, 2, {1.2, 0, 0, 0.5}), mat(2, 1, {1, 1}), mat(1, 2, {1, 1}),
                      Matrix::Zero(1, 1), 0.1};
  EXPECT_THROW(design_lqr(ok, Matrix::Identity(2, 2), Matrix::Zero(1, 1)), DesignError);
  const auto lqr = design_lqr(ok, Matrix::Identity(2, 2), Matrix::Identity(1, 1));
  EXPECT_TRUE(is_stable(lqr.eig, true));
}

TEST(PolePlacement, AckermannAgreesWithSb01bd) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 4;
    Matrix A(n, n), B(n, 1);
    for (int i = 0; i < n * n; ++i) A(i) = nd(rng);
    for (int i = 0; i < n; ++i) B(i) = nd(rng);
    ComplexVector poles;
    for (int i = 0; i < n; ++i) poles.emplace_back(-1.0 - 0.5 * i, 0.0);
    const Matrix K1 = place(A, B, poles, false);
    const Matrix K2 = ackermann(A, B, poles);
    EXPECT_TRUE(K1.isApprox(K2, 1e-6)) << "trial " << trial << "\n" << K1 << "\n" << K2;
    EXPECT_LT(eigenvalue_set_distance(eigenvalues(A - B * K1), poles), 1e-8 * 5);
  }
}

TEST(PolePlacement, MultiInputPlacesRequestedPoles) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 3 + trial % 5, m = 2;
    Matrix A(n, n), B(n, m);
    for (int i = 0; i < n * n; ++i) A(i) = nd(rng);
    for (int i = 0; i < n * m; ++i) B(i) = nd(rng);
    ComplexVector poles;
    for (int i = 0; i + 1 < n; i += 2) {
      poles.emplace_back(0.3 + 0.05 * i, 0.2);
      poles.emplace_back(0.3 + 0.05 * i, -0.2);
    }
    if (poles.size() < static_cast<std::size_t>(n)) poles.emplace_back(-0.4, 0.0);
    const Matrix K = place(A, B, poles, true);
    for (const auto& lambda : eigenvalues(A - B * K)) {
      double best = 1e300;
      for (auto p : poles) best = std::min(best, std::abs(lambda - p) / std::abs(p));
      EXPECT_LT(best, 1e-8) << "trial " << trial;
    }
  }
}

TEST(Observer, KalmanGainsAreConsistent) {
  const StateSpace d = discretize_zoh(
      {mat(2, 2, {0, 1, 0, 0}), mat(2, 1, {0, 1}), mat(1, 2, {1, 0}), Matrix::Zero(1, 1), 0}, 0.1);
  const Matrix W = 1e-3 * Matrix::Identity(2, 2), V = mat(1, 1, {1e-2});
  const auto o = design_kalman(d, W, V);
  EXPECT_TRUE(o.L.isApprox(d.A * o.M, 1e-12));
  // P solves the filter Riccati equation.
  const Matrix S = d.C * o.P_prior * d.C.transpose() + V;
  const Matrix P_next =
      d.A * (o.P_prior - o.P_prior * d.C.transpose() * S.inverse() * d.C * o.P_prior) *
          d.A.transpose() +
      W;
  EXPECT_LT((P_next - o.P_prior).norm() / o.P_prior.norm(), 1e-12);
  EXPECT_TRUE(is_stable(o.eig, true));
  // The Joseph-form fixed point for this M is the same P.
  EXPECT_TRUE(steady_error_covariance(d.A, d.C, o.M, W, V).isApprox(o.P_prior, 1e-9));
}

TEST(Observer, LuenbergerPlacesObserverPoles) {
  const StateSpace d = discretize_zoh(
      {mat(2, 2, {0, 1, 0, 0}), mat(2, 1, {0, 1}), mat(1, 2, {1, 0}), Matrix::Zero(1, 1), 0}, 0.1);
  const ComplexVector poles{{0.5, 0.1}, {0.5, -0.1}};
  const auto o = design_luenberger(d, poles, 1e-3 * Matrix::Identity(2, 2), Matrix::Identity(1, 1));
  EXPECT_LT(eigenvalue_set_distance(eigenvalues(d.A - o.L * d.C), poles), 1e-10);
  EXPECT_TRUE(o.L.isApprox(d.A * o.M, 1e-12));
}

TEST(Models, AnalyticLinearisationsMatchNumericalJacobians) {
  for (const auto& kind : {"cart_pole", "dc_motor", "quadruple_tank", "double_integrator"}) {
    const auto model = make_model(kind, {});
    const auto op = model->operating_point();
    Vector f(model->n());
    model->dynamics(op.x, op.u, f);
    EXPECT_LT(f.cwiseAbs().maxCoeff(), 1e-12)
        << kind << ": the operating point is not an equilibrium";
    const auto a = model->linearization();
    const auto n = numerical_linearization(*model, op.x, op.u);
    EXPECT_TRUE(a.A.isApprox(n.A, 1e-7)) << kind << "\n" << a.A << "\n" << n.A;
    EXPECT_TRUE(a.B.isApprox(n.B, 1e-7)) << kind;
    EXPECT_TRUE(a.C.isApprox(n.C, 1e-7)) << kind;
  }
}

// Johansson (2000), REFERENCE.md §2, linearised at the published levels h⁰.
struct TankCase {
  const char* setting;
  std::vector<double> h0, T, zeros;
};

TEST(Models, QuadrupleTankTimeConstantsAndZeros) {
  for (const TankCase& c :
       {TankCase{"P-", {12.4, 12.7, 1.8, 1.4}, {62.7, 90.3, 23.9, 30.0}, {-0.0580, -0.0172}},
        TankCase{"P+", {12.6, 13.0, 4.8, 4.9}, {63.2, 91.4, 39.0, 56.1}, {-0.0562, 0.0128}}}) {
    const auto model = make_model("quadruple_tank", {{"setting", std::string(c.setting)}});
    Vector h0(4);
    for (int i = 0; i < 4; ++i) h0(i) = c.h0[static_cast<std::size_t>(i)];
    const auto ss = model->linearize(h0, model->operating_point().u);
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(-1.0 / ss.A(i, i), c.T[static_cast<std::size_t>(i)], 0.05) << c.setting;
    auto z = slicot::invariant_zeros(ss.A, ss.B, ss.C, ss.D);
    ASSERT_EQ(z.size(), 2u) << c.setting;
    std::sort(z.begin(), z.end(), [](Complex a, Complex b) { return a.real() < b.real(); });
    EXPECT_NEAR(z[0].real(), std::min(c.zeros[0], c.zeros[1]), 5e-5) << c.setting;
    EXPECT_NEAR(z[1].real(), std::max(c.zeros[0], c.zeros[1]), 5e-5) << c.setting;
    EXPECT_EQ(z[0].imag(), 0.0);
  }
}

namespace {

// A random (A, B, C) with A scaled so some modes are unstable; random dense systems are
// almost surely controllable and observable.
StateSpace random_system(int n, int m, int p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd;
  StateSpace d;
  d.A.resize(n, n);
  d.B.resize(n, m);
  d.C.resize(p, n);
  for (int i = 0; i < n * n; ++i) d.A(i) = nd(rng) / std::sqrt(static_cast<double>(n)) * 1.1;
  for (int i = 0; i < n * m; ++i) d.B(i) = nd(rng);
  for (int i = 0; i < p * n; ++i) d.C(i) = nd(rng);
  d.D = Matrix::Zero(p, m);
  d.Ts = 0.1;
  return d;
}

}  // namespace

RC_GTEST_PROP(Separation, JointEigenvaluesAreTheUnion, ()) {
  const int n = *rc::gen::inRange(1, 9);
  const int m = *rc::gen::inRange(1, n + 1);
  const int p = *rc::gen::inRange(1, n + 1);
  const auto seed = *rc::gen::arbitrary<std::uint32_t>();
  const auto d = random_system(n, m, p, seed);
  const auto s = analyze_structure(d.A, d.B, d.C, true);
  RC_PRE(s.controllable && s.observable);
  const auto lqr = design_lqr(d, Matrix::Identity(n, n), Matrix::Identity(m, m));
  const auto obs = design_kalman(d, Matrix::Identity(n, n), Matrix::Identity(p, p));
  const auto sep = check_separation(d, lqr.K, obs);
  // Eigenvalue perturbation scales with the conditioning of the joint matrix.
  const double scale = 1.0 + joint_closed_loop(d, lqr.K, obs.M).norm();
  RC_ASSERT(sep.error <= 1e-7 * scale);
}

namespace {

// The PBH test as the structure analysis used to run it, kept as the oracle: the rank of
// [A − λI, B] by a complex SVD (numerical_rank) per eigenvalue.
int pbh_rank_by_svd(const Matrix& A, const Matrix& B, Complex lambda) {
  const auto n = A.rows();
  Eigen::MatrixXcd M(n, n + B.cols());
  M << A.cast<Complex>() - lambda * Eigen::MatrixXcd::Identity(n, n), B.cast<Complex>();
  return numerical_rank(M, kPbhRelativeTolerance);
}

Matrix random_orthogonal(int n, std::mt19937& rng) {
  std::normal_distribution<double> g;
  Matrix G(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) G(i, j) = g(rng);
  return Eigen::HouseholderQR<Matrix>(G).householderQ();
}

Matrix random_matrix(int r, int c, std::mt19937& rng) {
  std::normal_distribution<double> g;
  Matrix M(r, c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) M(i, j) = g(rng);
  return M;
}

}  // namespace

TEST(Structure, StaircaseAgreesWithPbhOnRandomHiddenStructure) {
  // (A, B) = T ([A_c A₁₂; 0 A_u], [B_c; 0]) Tᵀ with k hidden modes and a random rotation T:
  // the staircase must find n − k and, per eigenvalue, the same verdict and rank as the SVD.
  std::mt19937 rng(20261221);
  int hidden_total = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 2 + trial % 7;
    const int k = static_cast<int>(rng() % static_cast<unsigned>(n));
    const int m = 1 + static_cast<int>(rng() % 2u);
    Matrix S = random_matrix(n, n, rng);
    S.bottomLeftCorner(k, n - k).setZero();
    Matrix Bs = Matrix::Zero(n, m);
    Bs.topRows(n - k) = random_matrix(n - k, m, rng);
    const Matrix T = random_orthogonal(n, rng);
    const Matrix A = T * S * T.transpose();
    const Matrix B = T * Bs;
    const Matrix C = random_matrix(1, n, rng);
    const auto r = analyze_structure(A, B, C, true);
    ASSERT_EQ(r.rank_controllability, n - k) << "trial " << trial;
    int uncontrollable = 0;
    for (const auto& mode : r.modes) {
      const int oracle = pbh_rank_by_svd(A, B, mode.eigenvalue);
      EXPECT_EQ(mode.rank_controllable, oracle) << "trial " << trial << " λ = " << mode.eigenvalue;
      uncontrollable += mode.controllable ? 0 : 1;
      // Observability is the same test on the dual pair.
      EXPECT_EQ(mode.rank_observable,
                pbh_rank_by_svd(A.transpose(), C.transpose(), mode.eigenvalue));
    }
    EXPECT_EQ(uncontrollable, k) << "trial " << trial;
    hidden_total += k;
  }
  EXPECT_GT(hidden_total, 300);  // the sample really hides modes
}

TEST(Structure, AChainOfSixtyIntegratorsIsControllableWhereKrylovRankFails) {
  // x⁺ = (I + N) x + e₆₀ u (a discretised chain): controllable, but the columns of
  // [B, AB, …] grow like binomial coefficients up to 1e17, so an SVD of that matrix cannot
  // see its rank. The staircase works on A and B themselves.
  const int n = 60;
  Matrix A = Matrix::Identity(n, n);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  Matrix B = Matrix::Zero(n, 1);
  B(n - 1, 0) = 1.0;
  Matrix C = Matrix::Zero(1, n);
  C(0, 0) = 1.0;
  EXPECT_LT(numerical_rank(controllability_matrix(A, B)), n);
  const auto r = analyze_structure(A, B, C, true);
  EXPECT_EQ(r.rank_controllability, n);
  EXPECT_EQ(r.rank_observability, n);
  EXPECT_TRUE(r.controllable && r.observable && r.stabilizable && r.detectable);
}

TEST(Lyapunov, SteinSolverAgreesWithTheKroneckerFormAndSolvesLargeEquations) {
  std::mt19937 rng(7);
  for (int n = 1; n <= 12; ++n) {
    Matrix F = random_matrix(n, n, rng);
    double rho = 0.0;
    for (const auto z : eigenvalues(F)) rho = std::max(rho, std::abs(z));
    F *= 0.95 / rho;
    const Matrix R = random_matrix(n, n, rng);
    const Matrix Q = R * R.transpose();
    const Matrix K = Matrix::Identity(n * n, n * n) - Eigen::kroneckerProduct(F, F).eval();
    const Vector x = K.partialPivLu().solve(Eigen::Map<const Vector>(Q.data(), n * n));
    const Matrix oracle = Eigen::Map<const Matrix>(x.data(), n, n);
    EXPECT_TRUE(discrete_lyapunov(F, Q).isApprox(oracle, 1e-9)) << "n = " << n;
  }
  const int n = 150;
  Matrix F = random_matrix(n, n, rng) / (1.2 * std::sqrt(n));
  const Matrix Q = Matrix::Identity(n, n);
  const slicot::SteinSolver stein(F);
  for (double scale : {1.0, 3.0}) {
    const Matrix X = stein.solve(scale * Q);
    EXPECT_LT((F * X * F.transpose() + scale * Q - X).norm(), 1e-10 * X.norm());
  }
  // λ₁λ₂ = 1: X = F X Fᵀ + Q is singular there and the routine says so.
  EXPECT_THROW(slicot::solve_stein(mat(2, 2, {2.0, 0.0, 0.0, 0.5}), Matrix::Identity(2, 2)),
               NumericalError);
}

TEST(StationaryCovariance, TheMatrixFreePathAgreesWithTheKroneckerFormAboveItsLimit) {
  // n = 10, m = 1: the joint order 2n + m = 21 is just above the Kronecker limit (20), so
  // radius and covariance come from Arnoldi and the splitting iteration; the test solves the
  // same jump system in Kronecker form from the returned matrices.
  std::mt19937 rng(11);
  const int n = 10;
  Matrix A = random_matrix(n, n, rng) / std::sqrt(n);
  const Matrix B = random_matrix(n, 1, rng), C = random_matrix(2, n, rng);
  const StateSpace d{A, B, C, Matrix::Zero(2, 1), 0.01};
  const Matrix W = 0.01 * Matrix::Identity(n, n), V = 0.1 * Matrix::Identity(2, 2);
  const auto K = design_lqr(d, Matrix::Identity(n, n), Matrix::Identity(1, 1)).K;
  const auto o = design_kalman(d, W, V);
  int stable = 0, unstable = 0;
  for (const double arrival : {0.97, 0.8, 0.5, 0.2}) {
    for (const auto rule : {MissingCommand::kHold, MissingCommand::kZero}) {
      const LoopArrivals arrivals{arrival, 0.9, rule};
      const auto s = stationary_closed_loop_covariance(d, K, o.M, W, V, arrivals);
      const int q = 2 * n + 1;
      const double pr[3] = {arrival * 0.9, arrival * 0.1, 1.0 - arrival};
      const Matrix* F[3] = {&s.F_arrived, &s.F_undelivered, &s.F_lost};
      const Matrix* G[3] = {&s.G_arrived, &s.G_undelivered, &s.G_lost};
      Matrix N = Matrix::Zero(n + 2, n + 2);
      N.topLeftCorner(n, n) = W;
      N.bottomRightCorner(2, 2) = V;
      Matrix FF = Matrix::Zero(q * q, q * q), GNG = Matrix::Zero(q, q);
      for (int i = 0; i < 3; ++i) {
        FF += pr[i] * Eigen::kroneckerProduct(*F[i], *F[i]).eval();
        GNG += pr[i] * (*G[i]) * N * G[i]->transpose();
      }
      const double radius =
          Eigen::EigenSolver<Matrix>(FF, false).eigenvalues().cwiseAbs().maxCoeff();
      EXPECT_NEAR(s.mean_square_radius, radius, 1e-8 * radius) << arrival;
      ASSERT_EQ(s.exists, radius < 1.0) << arrival;
      if (!s.exists) {
        ++unstable;
        continue;
      }
      ++stable;
      const Matrix L = Matrix::Identity(q * q, q * q) - FF;
      const Vector x = L.partialPivLu().solve(Eigen::Map<const Vector>(GNG.data(), q * q));
      const Matrix oracle = Eigen::Map<const Matrix>(x.data(), q, q);
      EXPECT_TRUE(s.joint.isApprox(oracle, 1e-8)) << arrival;
    }
  }
  EXPECT_GT(stable, 0);
  EXPECT_GT(unstable, 0);  // both sides of the mean-square boundary were checked
}

TEST(StationaryCovariance, EverySampleArrivingSplitsIntoBlocksThatAgreeWithOneFullStein) {
  // The lossless loop is solved block by block (two n×n Stein equations and a Sylvester
  // equation); the oracle solves the whole (2n + m)-order Stein equation of F_arrived.
  std::mt19937 rng(3);
  for (const int n : {1, 3, 12, 40}) {
    const int m = 1 + n % 2, p = 1 + n % 3;
    const Matrix A = random_matrix(n, n, rng) / std::sqrt(n);
    const Matrix B = random_matrix(n, m, rng), C = random_matrix(p, n, rng);
    const StateSpace d{A, B, C, Matrix::Zero(p, m), 0.01};
    const Matrix W = 0.01 * Matrix::Identity(n, n), V = 0.1 * Matrix::Identity(p, p);
    const auto K = design_lqr(d, Matrix::Identity(n, n), Matrix::Identity(m, m)).K;
    const auto o = design_kalman(d, W, V);
    const auto s = stationary_closed_loop_covariance(d, K, o.M, W, V, LoopArrivals{});
    ASSERT_TRUE(s.exists) << "n = " << n;
    Matrix N = Matrix::Zero(n + p, n + p);
    N.topLeftCorner(n, n) = W;
    N.bottomRightCorner(p, p) = V;
    const Matrix Q = s.G_arrived * N * s.G_arrived.transpose();
    const Matrix oracle = slicot::solve_stein(s.F_arrived, 0.5 * (Q + Q.transpose()));
    EXPECT_TRUE(s.joint.isApprox(oracle, 1e-9)) << "n = " << n;
    const double rho =
        Eigen::EigenSolver<Matrix>(s.F_arrived, false).eigenvalues().cwiseAbs().maxCoeff();
    EXPECT_NEAR(s.mean_square_radius, rho * rho, 1e-10) << "n = " << n;
    // Without feedback an unstable plant has no stationary moment, and the radius says so.
    const Matrix unstable =
        A * (1.5 / Eigen::EigenSolver<Matrix>(A, false).eigenvalues().cwiseAbs().maxCoeff());
    const StateSpace u{unstable, B, C, Matrix::Zero(p, m), 0.01};
    const auto open = stationary_closed_loop_covariance(u, Matrix::Zero(m, n), o.M, W, V, {});
    EXPECT_FALSE(open.exists);
    EXPECT_NEAR(
        open.mean_square_radius,
        std::pow(
            Eigen::EigenSolver<Matrix>(open.F_arrived, false).eigenvalues().cwiseAbs().maxCoeff(),
            2),
        1e-9);
  }
}
