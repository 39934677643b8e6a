// Unit tests for the SLICOT wrappers: published reference values plus residual checks on
// seeded random systems.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "ncs/core/slicot.hpp"

namespace {

using ncs::Complex;
using ncs::ComplexVector;
using ncs::Matrix;
using ncs::slicot::TimeDomain;

constexpr std::uint64_t kSeed = 20240611;  // fixed: every run sees the same systems
constexpr double kResidualTol = 1e-12;     // relative Riccati residual
constexpr double kPrinted4 = 5e-5;         // half a unit in the 4th printed decimal
constexpr double kSpectrumTol = 1e-8;      // relative agreement of eigenvalue sets
constexpr double kExactTol = 1e-12;        // results known in closed form
constexpr double kQRegularisation = 1e-3;  // Q = CᵀC + εI is positive definite

Matrix random_matrix(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index cols) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j) {
    for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  }
  return M;
}

ComplexVector eig(const Matrix& M) {
  const Eigen::VectorXcd values = Eigen::EigenSolver<Matrix>(M, false).eigenvalues();
  return {values.begin(), values.end()};
}

double spectral_radius(const Matrix& M) {
  double rho = 0.0;
  for (const Complex& lambda : eig(M)) rho = std::max(rho, std::abs(lambda));
  return rho;
}

double max_real_part(const Matrix& M) {
  double top = -std::numeric_limits<double>::infinity();
  for (const Complex& lambda : eig(M)) top = std::max(top, lambda.real());
  return top;
}

// Largest distance between `expected` and its greedily matched entry of `actual`,
// relative to max(1, |expected|).
double set_mismatch(const ComplexVector& expected, ComplexVector actual) {
  EXPECT_EQ(expected.size(), actual.size());
  double worst = 0.0;
  for (const Complex& e : expected) {
    if (actual.empty()) return std::numeric_limits<double>::infinity();
    const auto nearest = std::min_element(actual.begin(), actual.end(), [e](Complex x, Complex y) {
      return std::abs(x - e) < std::abs(y - e);
    });
    worst = std::max(worst, std::abs(*nearest - e) / std::max(1.0, std::abs(e)));
    actual.erase(nearest);
  }
  return worst;
}

Matrix dare_gain(const Matrix& A, const Matrix& B, const Matrix& R, const Matrix& X) {
  return (R + B.transpose() * X * B).ldlt().solve(B.transpose() * X * A);
}

double dare_residual(const Matrix& A, const Matrix& B, const Matrix& Q, const Matrix& R,
                     const Matrix& X) {
  const Matrix res = A.transpose() * X * A - X - A.transpose() * X * B * dare_gain(A, B, R, X) + Q;
  return res.norm() / X.norm();
}

// Normalised by the size of the terms (the usual CARE backward-error measure): the
// terms scale with ‖A‖‖X‖ and ‖Q‖, so dividing by ‖X‖ alone is not scale invariant.
double care_residual(const Matrix& A, const Matrix& B, const Matrix& Q, const Matrix& R,
                     const Matrix& X) {
  const Matrix quadratic = X * B * R.ldlt().solve(B.transpose() * X);
  const Matrix res = A.transpose() * X + X * A - quadratic + Q;
  return res.norm() / (Q.norm() + 2.0 * A.norm() * X.norm() + quadratic.norm());
}

// ---- Riccati ------------------------------------------------------------------------

TEST(Riccati, MatlabDareExample) {
  Matrix A(2, 2), B(2, 1), Q(2, 2), R(1, 1);
  A << -0.9, -0.3, 0.7, 0.1;
  B << 1, 1;
  Q << 1, 0, 0, 3;
  R << 0.1;
  const auto sol = ncs::slicot::solve_riccati(TimeDomain::kDiscrete, A, B, Q, R);
  EXPECT_NEAR(sol.X(0, 0), 4.7687, kPrinted4);
  EXPECT_NEAR(sol.X(0, 1), 0.9438, kPrinted4);
  EXPECT_NEAR(sol.X(1, 0), 0.9438, kPrinted4);
  EXPECT_NEAR(sol.X(1, 1), 3.2369, kPrinted4);
  const Matrix G = dare_gain(A, B, R, sol.X);
  EXPECT_NEAR(G(0, 0), -0.2216, kPrinted4);
  EXPECT_NEAR(G(0, 1), -0.1297, kPrinted4);
  const ComplexVector expected{Complex(-0.4460, 0.0), Complex(-0.0027, 0.0)};
  EXPECT_LE(set_mismatch(expected, eig(A - B * G)), kPrinted4);
  EXPECT_LE(set_mismatch(expected, sol.closed_loop_eigenvalues), kPrinted4);
  EXPECT_LE(dare_residual(A, B, Q, R, sol.X), kResidualTol);
  EXPECT_GT(sol.rcond, 0.0);
}

TEST(Riccati, DareResidualOnRandomSystems) {
  std::mt19937_64 rng(kSeed);
  constexpr double kUnstableRadius = 1.3;  // spectral radius of A: at least one unstable mode
  for (const int n : {1, 2, 3, 5, 8, 13, 20, 30, 50}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    std::uniform_int_distribution<int> inputs(1, n / 2 + 1);
    std::uniform_int_distribution<int> outputs(1, n);
    const int m = inputs(rng);
    Matrix A = random_matrix(rng, n, n);
    A *= kUnstableRadius / spectral_radius(A);
    const Matrix B = random_matrix(rng, n, m);
    const Matrix C = random_matrix(rng, outputs(rng), n);
    const Matrix Q = C.transpose() * C + kQRegularisation * Matrix::Identity(n, n);
    const Matrix R = Matrix::Identity(m, m);
    const auto sol = ncs::slicot::solve_riccati(TimeDomain::kDiscrete, A, B, Q, R);
    EXPECT_LE(dare_residual(A, B, Q, R, sol.X), kResidualTol);
    EXPECT_TRUE(sol.X == sol.X.transpose());
    const Matrix closed = A - B * dare_gain(A, B, R, sol.X);
    EXPECT_LT(spectral_radius(closed), 1.0);
    EXPECT_LE(set_mismatch(eig(closed), sol.closed_loop_eigenvalues), kSpectrumTol);
  }
}

TEST(Riccati, CareResidualOnRandomSystems) {
  std::mt19937_64 rng(kSeed + 1);
  constexpr double kUnstableAbscissa = 0.5;  // largest real part of eig(A)
  for (const int n : {1, 2, 3, 5, 8, 13, 20, 30, 50}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    // At least n/4 inputs: one input driving 30 random states is nearly uncontrollable
    // (‖X‖ ~ 1e7, rcond ~ 1e-6), which measures the problem's conditioning, not the solver.
    std::uniform_int_distribution<int> inputs(std::max(1, n / 4), n / 2 + 1);
    const int m = inputs(rng);
    Matrix A = random_matrix(rng, n, n) / std::sqrt(n);
    A += (kUnstableAbscissa - max_real_part(A)) * Matrix::Identity(n, n);
    const Matrix B = random_matrix(rng, n, m);
    const Matrix C = random_matrix(rng, n, n);
    const Matrix Q = C.transpose() * C + kQRegularisation * Matrix::Identity(n, n);
    const Matrix R = Matrix::Identity(m, m);
    const auto sol = ncs::slicot::solve_riccati(TimeDomain::kContinuous, A, B, Q, R);
    EXPECT_LE(care_residual(A, B, Q, R, sol.X), kResidualTol);
    const Matrix closed = A - B * R.ldlt().solve(B.transpose() * sol.X);
    EXPECT_LT(max_real_part(closed), 0.0);
    EXPECT_LE(set_mismatch(eig(closed), sol.closed_loop_eigenvalues), kSpectrumTol);
  }
}

TEST(Riccati, ContinuousSingularRThrowsDesignError) {
  const Matrix A = Matrix::Identity(2, 2);
  const Matrix B = Matrix::Identity(2, 2);
  const Matrix Q = Matrix::Identity(2, 2);
  Matrix singular(2, 2);
  singular << 1, 0, 0, 0;
  EXPECT_THROW(ncs::slicot::solve_riccati(TimeDomain::kContinuous, A, B, Q, singular),
               ncs::DesignError);
  Matrix indefinite(2, 2);
  indefinite << 1, 0, 0, -1;
  EXPECT_THROW(ncs::slicot::solve_riccati(TimeDomain::kContinuous, A, B, Q, indefinite),
               ncs::DesignError);
}

TEST(Riccati, DiscreteSingularRAcceptedWhenRPlusBtXBInvertible) {
  Matrix A(2, 2), B(2, 1), Q(2, 2);
  A << -0.9, -0.3, 0.7, 0.1;
  B << 1, 1;
  Q << 1, 0, 0, 3;
  const Matrix R = Matrix::Zero(1, 1);
  const auto sol = ncs::slicot::solve_riccati(TimeDomain::kDiscrete, A, B, Q, R);
  EXPECT_LE(dare_residual(A, B, Q, R, sol.X), kResidualTol);
}

TEST(Riccati, UnstabilisablePairThrowsNumericalError) {
  Matrix A(2, 2), B(2, 1);
  A << 2.0, 0.0, 0.0, 0.5;  // mode 2 is unstable and B cannot reach it
  B << 0.0, 1.0;
  const Matrix Q = Matrix::Identity(2, 2);
  const Matrix R = Matrix::Identity(1, 1);
  EXPECT_THROW(ncs::slicot::solve_riccati(TimeDomain::kDiscrete, A, B, Q, R), ncs::NumericalError);
}

TEST(Riccati, RejectsMismatchedSizesNamingTheArgument) {
  const Matrix A = Matrix::Identity(3, 3);
  const Matrix Q = Matrix::Identity(3, 3);
  const Matrix R = Matrix::Identity(1, 1);
  try {
    ncs::slicot::solve_riccati(TimeDomain::kDiscrete, A, Matrix::Ones(2, 1), Q, R);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("B must be 3x1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ncs::slicot::solve_riccati(TimeDomain::kDiscrete, A, Matrix::Ones(3, 1),
                                          Matrix::Identity(2, 2), R),
               std::invalid_argument);
}

// ---- SB01BD pole placement -------------------------------------------------------------

struct PlacementCase {
  TimeDomain domain;
  int n;
  int m;
  ComplexVector poles;
};

TEST(PolePlacement, PlacesRequestedPolesOnRandomSystems) {
  using namespace std::complex_literals;
  const std::vector<PlacementCase> cases{
      {TimeDomain::kContinuous, 4, 1, {-1.0, -2.0, -3.0, -4.0}},
      {TimeDomain::kContinuous, 5, 1, {-1.0 + 2i, -3.0, -0.5 - 0.5i, -1.0 - 2i, -0.5 + 0.5i}},
      {TimeDomain::kContinuous,
       8,
       3,
       {-1.0, -2.0, -1.5 + 1i, -1.5 - 1i, -4.0, -0.5 + 3i, -0.5 - 3i, -2.5}},
      {TimeDomain::kDiscrete, 3, 1, {0.5, -0.2 + 0.3i, -0.2 - 0.3i}},
      {TimeDomain::kDiscrete, 6, 2, {0.5, -0.3, 0.2 + 0.4i, 0.2 - 0.4i, 0.1 + 0.1i, 0.1 - 0.1i}},
  };
  std::mt19937_64 rng(kSeed + 2);
  for (const PlacementCase& c : cases) {
    SCOPED_TRACE("n = " + std::to_string(c.n) + ", m = " + std::to_string(c.m));
    const Matrix A = random_matrix(rng, c.n, c.n) / std::sqrt(c.n);
    const Matrix B = random_matrix(rng, c.n, c.m);
    const Matrix F = ncs::slicot::place_poles_sb01bd(c.domain, A, B, c.poles);
    ASSERT_EQ(F.rows(), c.m);
    ASSERT_EQ(F.cols(), c.n);
    EXPECT_LE(set_mismatch(c.poles, eig(A + B * F)), kSpectrumTol);
  }
}

TEST(PolePlacement, UncontrollableUnstableModeThrowsNamingIt) {
  Matrix A(2, 2), B(2, 1);
  A << 1.75, 0.0, 1.0, -1.0;  // x1 evolves on its own: eigenvalue 1.75 is uncontrollable
  B << 0.0, 1.0;
  try {
    ncs::slicot::place_poles_sb01bd(TimeDomain::kContinuous, A, B, {-1.0, -2.0});
    FAIL() << "expected ncs::DesignError";
  } catch (const ncs::DesignError& e) {
    EXPECT_NE(std::string(e.what()).find("1.75"), std::string::npos) << e.what();
  }
}

TEST(PolePlacement, RequestKeepingTheUncontrollableModeSucceeds) {
  Matrix A(2, 2), B(2, 1);
  A << 1.75, 0.0, 1.0, -1.0;
  B << 0.0, 1.0;
  const ComplexVector poles{1.75, -2.0};
  const Matrix F = ncs::slicot::place_poles_sb01bd(TimeDomain::kContinuous, A, B, poles);
  EXPECT_LE(set_mismatch(poles, eig(A + B * F)), kSpectrumTol);
}

TEST(PolePlacement, RejectsSetsNotClosedUnderConjugation) {
  using namespace std::complex_literals;
  const Matrix A = Matrix::Identity(2, 2);
  const Matrix B = Matrix::Identity(2, 2);
  EXPECT_THROW(ncs::slicot::place_poles_sb01bd(TimeDomain::kContinuous, A, B, {-1.0 + 1i, -2.0}),
               std::invalid_argument);
  EXPECT_THROW(
      ncs::slicot::place_poles_sb01bd(TimeDomain::kContinuous, A, B, {-1.0 + 1i, -1.0 - 1.5i}),
      std::invalid_argument);
  EXPECT_THROW(ncs::slicot::place_poles_sb01bd(TimeDomain::kContinuous, A, B, {-1.0}),
               std::invalid_argument);
}

// ---- AB08ND invariant zeros ------------------------------------------------------------

TEST(InvariantZeros, SisoControllableCanonicalForm) {
  // (s + 2) / ((s + 1)(s + 3)) = (s + 2) / (s² + 4s + 3)
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 0, 1, -3, -4;
  B << 0, 1;
  C << 2, 1;
  const ComplexVector zeros = ncs::slicot::invariant_zeros(A, B, C, Matrix::Zero(1, 1));
  ASSERT_EQ(zeros.size(), 1u);
  EXPECT_NEAR(zeros[0].real(), -2.0, kExactTol);
  EXPECT_EQ(zeros[0].imag(), 0.0);
}

TEST(InvariantZeros, SisoWithFeedthrough) {
  // 1 + 1/(s + 1) = (s + 2)/(s + 1)
  const Matrix A = -Matrix::Ones(1, 1);
  const Matrix one = Matrix::Ones(1, 1);
  const ComplexVector zeros = ncs::slicot::invariant_zeros(A, one, one, one);
  ASSERT_EQ(zeros.size(), 1u);
  EXPECT_NEAR(zeros[0].real(), -2.0, kExactTol);
}

TEST(InvariantZeros, NonSquareSystemWithoutZeros) {
  // [1/(s + 1), 1/(s + 2)]: the system matrix keeps full row rank for every s.
  Matrix A(2, 2), C(1, 2);
  A << -1, 0, 0, -2;
  C << 1, 1;
  const ComplexVector zeros =
      ncs::slicot::invariant_zeros(A, Matrix::Identity(2, 2), C, Matrix::Zero(1, 2));
  EXPECT_TRUE(zeros.empty());
}

// Johansson (2000), "The quadruple-tank process", IEEE TCST 8(3): linearised model.
struct QuadrupleTank {
  std::array<double, 4> h0;     // operating levels [cm]
  std::array<double, 2> k;      // pump gains [cm³/(V s)]
  std::array<double, 2> gamma;  // valve splits
};

struct TankModel {
  std::array<double, 4> T;  // time constants [s]
  Matrix A, B, C;
};

TankModel linearise(const QuadrupleTank& op) {
  constexpr std::array<double, 4> kArea{28.0, 32.0, 28.0, 32.0};        // A_i [cm²]
  constexpr std::array<double, 4> kOutlet{0.071, 0.057, 0.071, 0.057};  // a_i [cm²]
  constexpr double kSensor = 0.5;                                       // k_c [V/cm]
  constexpr double kGravity = 981.0;                                    // g [cm/s²]
  TankModel model;
  for (std::size_t i = 0; i < 4; ++i) {
    model.T[i] = kArea[i] / kOutlet[i] * std::sqrt(2.0 * op.h0[i] / kGravity);
  }
  const auto& [A1, A2, A3, A4] = kArea;
  const auto& [T1, T2, T3, T4] = model.T;
  const auto& [k1, k2] = op.k;
  const auto& [g1, g2] = op.gamma;
  // clang-format off
  model.A = Matrix(4, 4);
  model.A << -1 / T1, 0,       A3 / (A1 * T3), 0,
             0,       -1 / T2, 0,              A4 / (A2 * T4),
             0,       0,       -1 / T3,        0,
             0,       0,       0,              -1 / T4;
  model.B = Matrix(4, 2);
  model.B << g1 * k1 / A1,       0,
             0,                  g2 * k2 / A2,
             0,                  (1 - g2) * k2 / A3,
             (1 - g1) * k1 / A4, 0;
  model.C = Matrix(2, 4);
  model.C << kSensor, 0,       0, 0,
             0,       kSensor, 0, 0;
  // clang-format on
  return model;
}

void expect_tank(const QuadrupleTank& op, const std::array<double, 4>& time_constants,
                 const std::array<double, 2>& expected_zeros) {
  constexpr double kPrintedTimeConstant = 0.05;  // printed to 0.1 s
  const TankModel model = linearise(op);
  for (std::size_t i = 0; i < 4; ++i)
    EXPECT_NEAR(model.T[i], time_constants[i], kPrintedTimeConstant);
  const ComplexVector zeros =
      ncs::slicot::invariant_zeros(model.A, model.B, model.C, Matrix::Zero(2, 2));
  ASSERT_EQ(zeros.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(zeros[i].real(), expected_zeros[i], kPrinted4);
    EXPECT_EQ(zeros[i].imag(), 0.0);
  }
}

TEST(InvariantZeros, QuadrupleTankMinimumPhase) {
  expect_tank({{12.4, 12.7, 1.8, 1.4}, {3.33, 3.35}, {0.70, 0.60}}, {62.7, 90.3, 23.9, 30.0},
              {-0.0580, -0.0172});
}

TEST(InvariantZeros, QuadrupleTankNonMinimumPhase) {
  expect_tank({{12.6, 13.0, 4.8, 4.9}, {3.14, 3.29}, {0.43, 0.34}}, {63.2, 91.4, 39.0, 56.1},
              {-0.0562, 0.0128});
}

// ---- MB05OD matrix exponential ---------------------------------------------------------

TEST(MatrixExponential, NilpotentJordanBlock) {
  Matrix A(2, 2);
  A << 0, 1, 0, 0;
  constexpr double t = 2.5;
  Matrix expected(2, 2);
  expected << 1, t, 0, 1;
  EXPECT_LE((ncs::slicot::matrix_exponential(A, t) - expected).norm(), kExactTol);
}

TEST(MatrixExponential, RotationGenerator) {
  constexpr double w = 1.7;  // angular rate [rad/s]
  constexpr double t = 0.9;
  Matrix A(2, 2);
  A << 0, -w, w, 0;
  Matrix expected(2, 2);
  expected << std::cos(w * t), -std::sin(w * t), std::sin(w * t), std::cos(w * t);
  EXPECT_LE((ncs::slicot::matrix_exponential(A, t) - expected).norm(), kExactTol);
}

TEST(MatrixExponential, AgreesWithEigenOnRandomMatrix) {
  std::mt19937_64 rng(kSeed + 3);
  const Matrix A = random_matrix(rng, 6, 6);
  constexpr double t = 0.7;
  const Matrix expected = (A * t).exp();
  const Matrix actual = ncs::slicot::matrix_exponential(A, t);
  EXPECT_LE((actual - expected).norm() / expected.norm(), kExactTol);
}

TEST(MatrixExponential, RejectsNonSquare) {
  EXPECT_THROW(ncs::slicot::matrix_exponential(Matrix::Ones(2, 3), 1.0), std::invalid_argument);
}

// The wrappers validate every argument, so only a direct call reaches XERBLA. The reference
// one prints and stops the process; the project's records the complaint and returns, and the
// routine returns INFO < 0.
extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info,
             std::size_t uplo_len);
void mb05od_(const char* balanc, const int* n, const int* ndiag, const double* delta, double* a,
             const int* lda, int* mdig, int* idig, int* iwork, double* dwork, const int* ldwork,
             int* iwarn, int* info, std::size_t balanc_len);
void dgemv_(const char* trans, const int* m, const int* n, const double* alpha, const double* a,
            const int* lda, const double* x, const int* incx, const double* beta, double* y,
            const int* incy, std::size_t trans_len);
}

// Fortran's STOP exits with status 0, which ctest would count as a pass of the tests below:
// here a child process must get past the call to exit with a status of its own.
TEST(XerblaDeathTest, TheProcessGoesOnAfterAnIllegalArgument) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto call_and_exit = [] {
    double a[1] = {1.0};
    int info = 0;
    const int minus_one = -1, one = 1;
    dpotrf_("L", &minus_one, a, &one, &info, 1);
    std::_Exit(info == -2 ? 42 : 1);
  };
  EXPECT_EXIT(call_and_exit(), testing::ExitedWithCode(42), "");
}

TEST(Xerbla, AnIllegalArgumentIsReportedAndTheProcessGoesOn) {
  using ncs::slicot::detail::take_illegal_argument;
  double a[4] = {1.0, 0.0, 0.0, 1.0};
  int info = 0;
  const int minus_one = -1, one = 1, two = 2;
  EXPECT_TRUE(take_illegal_argument().routine.empty());

  dpotrf_("L", &minus_one, a, &two, &info, 1);  // LAPACK: N < 0 is argument 2
  EXPECT_EQ(info, -2);
  auto report = take_illegal_argument();
  EXPECT_EQ(report.routine, "DPOTRF");
  EXPECT_EQ(report.argument, 2);
  EXPECT_TRUE(take_illegal_argument().routine.empty()) << "taking the report clears it";

  const double delta = 1.0;
  int mdig = 0, idig = 0, iwarn = 0, iwork[2] = {};
  double dwork[64] = {};
  const int ldwork = 64, ndiag = 9;
  mb05od_("N", &two, &ndiag, &delta, a, &one, &mdig, &idig, iwork, dwork, &ldwork, &iwarn, &info,
          1);  // SLICOT: LDA < N is argument 6
  EXPECT_EQ(info, -6);
  report = take_illegal_argument();
  EXPECT_EQ(report.routine, "MB05OD");
  EXPECT_EQ(report.argument, 6);

  const double x[2] = {1.0, 1.0}, alpha = 1.0, beta = 0.0;
  double y[2] = {};
  dgemv_("?", &two, &two, &alpha, a, &two, x, &one, &beta, y, &one, 1);  // BLAS: TRANS
  report = take_illegal_argument();
  EXPECT_EQ(report.routine, "DGEMV");
  EXPECT_EQ(report.argument, 1);
}

// A report no wrapper took (left by a routine nested in a call that then returned INFO > 0)
// is forgotten by the next call, so it cannot be blamed on that call's failure.
TEST(Xerbla, AWrapperCallForgetsAnEarlierReport) {
  using ncs::slicot::detail::take_illegal_argument;
  double a[4] = {1.0, 0.0, 0.0, 1.0};
  int info = 0;
  const int minus_one = -1, two = 2;
  dpotrf_("L", &minus_one, a, &two, &info, 1);  // reported, and not taken
  ASSERT_EQ(info, -2);
  const Matrix expm = ncs::slicot::matrix_exponential(Matrix::Identity(2, 2), 1.0);
  EXPECT_NEAR(expm(0, 0), std::exp(1.0), 1e-12);
  EXPECT_TRUE(take_illegal_argument().routine.empty()) << "MB05OD's call kept DPOTRF's report";
}

// The reports are per thread: the design solves its Riccati equations on two.
TEST(Xerbla, ReportsStayOnTheirThread) {
  using ncs::slicot::detail::take_illegal_argument;
  double a[4] = {1.0, 0.0, 0.0, 1.0};
  int info = 0;
  const int minus_one = -1, two = 2;
  std::thread([&] { dpotrf_("L", &minus_one, a, &two, &info, 1); }).join();
  EXPECT_EQ(info, -2);
  EXPECT_TRUE(take_illegal_argument().routine.empty());
}

}  // namespace
