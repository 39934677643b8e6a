// Detector thresholds and calibration: χ² quantiles, CUSUM run lengths, false-alarm rate.
#include <gtest/gtest.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <random>

#include "ncs/estimator/detectors.hpp"
#include "ncs/estimator/observer.hpp"
#include "ncs/launch/evaluation.hpp"

using namespace ncs;

TEST(ChiSquare, ThresholdsMatchTheTable) {
  // REFERENCE.md §3, to the printed digits.
  const double table[4][3] = {
      {3.841, 6.635, 10.83}, {5.991, 9.210, 13.82}, {7.815, 11.34, 16.27}, {9.488, 13.28, 18.47}};
  const double alpha[3] = {0.05, 0.01, 0.001};
  for (int m = 1; m <= 4; ++m) {
    for (int j = 0; j < 3; ++j) {
      const double tau = chi_square_threshold(m, alpha[j]);
      const double printed = table[m - 1][j];
      const double digits = printed >= 10 ? 0.005 : 0.0005;
      EXPECT_NEAR(tau, printed, digits) << "m=" << m << " alpha=" << alpha[j];
    }
  }
}

TEST(Cusum, RunLengthsMatchSiegmund) {
  // REFERENCE.md §4: unit-variance Gaussian, reference k = 0.5; one-sided ARL₀ 338 (h=4) and
  // 938 (h=5) by Siegmund's approximation, which the Markov-chain value matches to ~2 %.
  const boost::math::normal n01;
  auto cdf0 = [&](double x) { return boost::math::cdf(n01, x); };
  auto cdf1 = [&](double x) { return boost::math::cdf(n01, x - 1.0); };  // 1σ shift
  EXPECT_NEAR(cusum_average_run_length(cdf0, 0.5, 4.0), 338, 338 * 0.02);
  EXPECT_NEAR(cusum_average_run_length(cdf0, 0.5, 5.0), 938, 938 * 0.02);
  EXPECT_NEAR(cusum_average_run_length(cdf1, 0.5, 4.0), 8.3, 8.3 * 0.05);
  EXPECT_NEAR(cusum_average_run_length(cdf1, 0.5, 5.0), 10.3, 10.3 * 0.05);
}

TEST(Cusum, ThresholdGivesTheTargetRunLength) {
  const boost::math::chi_squared chi(2);
  for (double alpha : {0.01, 0.001}) {
    CusumDetector c(2, alpha);
    auto cdf = [&](double x) { return x <= 0 ? 0.0 : boost::math::cdf(chi, x); };
    EXPECT_NEAR(cusum_average_run_length(cdf, c.bias(), c.threshold()), 1 / alpha, 1e-3 / alpha);
  }
}

// The search's contract over a spread of cases, checked on the ARL function itself: the
// threshold reaches the target, and 2e-5 below it the run length falls short. With a bias
// far above the χ² bulk (dof 1, b = 12: ARL 1880 at h = 0) the smallest threshold is 0.
TEST(Cusum, ThresholdIsTheSmallestThatReachesTheTarget) {
  struct Case {
    int dof;
    double b, arl;
  };
  for (const Case c : {Case{1, 1.0 + std::sqrt(2.0), 100.0}, Case{2, 4.0, 1000.0},
                       Case{5, 5.0 + std::sqrt(10.0), 100.0}, Case{12, 18.0, 1e4},
                       Case{3, 3.5, 50.0}, Case{1, 12.0, 20.0}}) {
    SCOPED_TRACE(testing::Message() << "dof " << c.dof << ", b " << c.b << ", ARL " << c.arl);
    const boost::math::chi_squared chi(c.dof);
    auto cdf = [&](double x) { return x <= 0 ? 0.0 : boost::math::cdf(chi, x); };
    const double h = cusum_threshold_for_arl(c.dof, c.b, c.arl);
    const double at_zero = 1.0 / (1.0 - cdf(c.b));
    if (at_zero >= c.arl) {
      EXPECT_EQ(h, 0.0);
      continue;
    }
    EXPECT_GE(cusum_average_run_length(cdf, c.b, h), c.arl);
    EXPECT_LT(cusum_average_run_length(cdf, c.b, h * (1.0 - 2e-5)), c.arl);
  }
}

namespace {

// A nominal 2-state, 2-output plant with its steady Kalman filter: residuals are white
// with covariance S, so z_k ~ χ²₂ and alarms are Bernoulli(α).
struct NominalLoop {
  StateSpace d;
  Matrix W, V;
  ObserverDesign o;
  NominalLoop() {
    d.A = (Matrix(2, 2) << 0.95, 0.1, 0.0, 0.9).finished();
    d.B = (Matrix(2, 1) << 0.0, 0.1).finished();
    d.C = Matrix::Identity(2, 2);
    d.D = Matrix::Zero(2, 1);
    d.Ts = 0.1;
    W = 0.01 * Matrix::Identity(2, 2);
    V = 0.04 * Matrix::Identity(2, 2);
    o = design_kalman(d, W, V);
  }
};

}  // namespace

// χ² alarms over `samples` steps of the nominal loop, each measurement lost with
// probability `loss` (a lost one is a time update only).
struct AlarmCount {
  std::uint64_t alarms = 0, updates = 0;
};
AlarmCount run_nominal(LinearObserver::Gain gain, double loss, std::uint64_t seed,
                       std::uint64_t samples) {
  NominalLoop L;
  LinearObserver obs(L.d, L.W, L.V, gain, L.o, Vector::Zero(2), L.o.P_prior);
  ChiSquareDetector chi(2, 0.01);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd;
  std::bernoulli_distribution lost(loss);
  const Eigen::LLT<Matrix> w(L.W), v(L.V);
  Vector x = Vector::Zero(2), u = Vector::Zero(1), xi(2);
  AlarmCount c;
  for (std::uint64_t k = 0; k < samples; ++k) {
    xi << nd(rng), nd(rng);
    const Vector y = L.d.C * x + v.matrixL() * xi;
    if (k > 0) obs.predict(u);
    if (loss > 0.0 && lost(rng)) {
      obs.skip();
    } else {
      ++c.updates;
      c.alarms += chi.update(obs.correct(y).z) ? 1 : 0;
    }
    xi << nd(rng), nd(rng);
    x = L.d.A * x + L.d.B * u + w.matrixL() * xi;
  }
  return c;
}

TEST(Monitor, ChiSquareFalseAlarmRateIsCalibrated) {
  const auto c = run_nominal(LinearObserver::Gain::kTimeVarying, 0.0, 12345, 200000);
  // 99 % two-sided binomial interval of Bin(N, α): a failure here has 1 % probability
  // under a correct monitor; the seed is fixed so the test is deterministic.
  const auto [lo, hi] = binomial_interval(c.updates, 0.01, 0.99);
  EXPECT_GE(c.alarms, lo);
  EXPECT_LE(c.alarms, hi);
}

TEST(Monitor, ChiSquareStaysCalibratedUnderLoss) {
  const auto c = run_nominal(LinearObserver::Gain::kFixed, 0.3, 99, 200000);
  const auto [lo, hi] = binomial_interval(c.updates, 0.01, 0.99);
  EXPECT_GE(c.alarms, lo);
  EXPECT_LE(c.alarms, hi);
}

TEST(Observer, ReturnsToTheSteadyFixedPointAfterALoss) {
  // The cheap steady path must be left on a lost sample and re-entered once P converges.
  NominalLoop L;
  LinearObserver obs(L.d, L.W, L.V, LinearObserver::Gain::kFixed, L.o, Vector::Zero(2),
                     L.o.P_prior);
  const Vector y = Vector::Zero(2), u = Vector::Zero(1);
  obs.correct(y);
  EXPECT_TRUE(obs.at_steady_state());
  obs.predict(u);
  obs.skip();
  obs.predict(u);
  EXPECT_FALSE(obs.at_steady_state());
  EXPECT_GT(obs.P_prior().trace(), L.o.P_prior.trace());  // a loss makes the monitor wider
  int steps = 0;
  for (; !obs.at_steady_state() && steps < 1000; ++steps) {
    obs.correct(y);
    obs.predict(u);
  }
  EXPECT_LT(steps, 1000);
  EXPECT_TRUE(obs.P_prior().isApprox(L.o.P_prior, 1e-12));
}

TEST(Monitor, OneSigmaBiasPerAxisIsCaught) {
  // Residuals r ~ N(μ, S) with μ one standard deviation on each axis: the mean shift an
  // injected sensor bias produces at its onset (a filter in the loop then partly absorbs
  // a constant bias, so the detectors must react to the shift itself).
  const Matrix S = (Matrix(2, 2) << 0.05, 0.01, 0.01, 0.08).finished();
  const Eigen::LLT<Matrix> chol(S);
  const Vector mu = S.diagonal().cwiseSqrt();
  const Eigen::LDLT<Matrix> S_ldlt(S);
  ResidualMonitor mon(2, 0.01, {"chi2", "cusum"}, std::nullopt);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd;
  Innovation in;
  in.S = S;
  in.dof = 2;
  const std::uint64_t N = 10000;
  std::uint64_t chi_alarms = 0, cusum_alarms = 0;
  std::optional<std::uint64_t> first_cusum;
  for (std::uint64_t k = 0; k < N; ++k) {
    in.r = chol.matrixL() * Vector{{nd(rng), nd(rng)}} + mu;
    in.z = in.r.dot(S_ldlt.solve(in.r));
    mon.update(in);
    chi_alarms += mon.alarms()[0] ? 1 : 0;
    cusum_alarms += mon.alarms()[1] ? 1 : 0;
    if (mon.alarms()[1] && !first_cusum) first_cusum = k;
  }
  // Both alarm far above the 99 % upper bound of their nominal rate α.
  const auto [lo, hi] = binomial_interval(N, 0.01, 0.99);
  EXPECT_GT(chi_alarms, 3 * hi);
  EXPECT_GT(cusum_alarms, 3 * hi);
  ASSERT_TRUE(first_cusum.has_value());
  EXPECT_LT(*first_cusum, 200u);
}

TEST(Binomial, IntervalCoversItsMean) {
  const auto [lo, hi] = binomial_interval(100000, 0.01, 0.99);
  EXPECT_LT(lo, 1000u);
  EXPECT_GT(hi, 1000u);
  EXPECT_NEAR(static_cast<double>(hi - lo), 2 * 2.576 * std::sqrt(100000 * 0.01 * 0.99), 6);
}
