// The residual monitor's detectors: thresholds from α (analytic quantiles, MEWMA by Monte
// Carlo), false-alarm calibration in a closed loop with 20 % sensor loss, detection of a
// bias, the watermark test under replay, network-level checks on crafted gaps, and the
// controller's watermark and alarm reactions.
//
// Every statistical check uses fixed seeds and states its confidence: with a correct
// implementation each such check fails with at most the stated probability, and the
// fixed seed makes the outcome deterministic.
#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "ncs/controller/state_feedback.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/core/watermark.hpp"
#include "ncs/estimator/detectors.hpp"
#include "ncs/estimator/estimator.hpp"
#include "ncs/launch/evaluation.hpp"
#include "ncs/launch/simulation.hpp"

using namespace ncs;
namespace fs = std::filesystem;

namespace {

// A stable 2-state, 2-output, 1-input discrete plant whose outputs respond strongly to the
// input (C B = [0, 0.5]ᵀ), so a small watermark is visible in one window.
std::string loop_scenario(
    const std::string& extra_controller = "", const std::string& estimator_input = "applied",
    const std::string& detectors =
        R"(["chi2", "cusum", "window_chi2", "mewma", "watermark", "sequence", "arrival"])") {
  return R"(
name = "detector_loop"
seed = 3
duration_s = 1.0
[plant]
model = "linear"
discrete = true
Ts = 0.01
A = [[0.95, 0.1], [0.0, 0.9]]
B = [[0.0], [0.5]]
C = [[1.0, 0.0], [0.0, 1.0]]
W = [0.01, 0.01]
V = [0.04, 0.04]
safe_u = [0.25]
[controller]
Q = [1.0, 1.0]
R = [1.0]
watermark_sigma = 0.3
)" + extra_controller +
         R"(
[estimator]
input = ")" +
         estimator_input + R"("
[monitor]
alpha = 0.01
window = 10
watermark_window = 20
detectors = )" +
         detectors + "\n";
}

// Per detector, per accepted sample: alarm and statistic; plus network alarms on ticks.
struct Trace {
  std::vector<std::string> names;
  std::vector<std::vector<char>> alarm;  // [detector][accepted sample]
  std::vector<std::vector<double>> stat;
  std::vector<std::uint64_t> k;            // sample index of each accepted sample
  std::vector<std::uint64_t> tick_alarms;  // per detector, alarms raised on ticks
  std::uint64_t ticks = 0;
  double cost = 0.0;  // mean of xᵀQx + uᵀRu in deviations (the scenario's Q, R)
  std::size_t index(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return i;
    throw std::runtime_error("no detector " + name);
  }
};

struct LoopOptions {
  double loss = 0.0;
  std::uint64_t samples = 10000;
  std::uint64_t seed = 1;
  // Replay: from replay_start on, the sensor message of sample k carries the one recorded
  // at k − replay_offset (y only, or y and the reported input).
  std::uint64_t replay_start = ~0ull, replay_offset = 0;
  bool replay_input = false;
  // Sensor bias added to y from bias_start on.
  std::uint64_t bias_start = ~0ull;
  Vector bias;
};

// The closed loop in discrete time with the real Estimator and controller: exact linear
// Gaussian plant, the sensor sample lost with probability `loss`, the plant holding its
// last command when none arrives. The estimator ticks once per period.
Trace run_loop(const Scenario& s, const LoopOptions& o) {
  const SystemDesign d = design_system(s);
  Estimator est(s, d);
  StateFeedbackController ctl(s, d);
  const StateSpace& m = d.discrete;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> nd;
  std::bernoulli_distribution lost(o.loss);
  const Eigen::LLT<Matrix> w(s.plant.W), v(s.plant.V);
  const std::int64_t Ts_ns = static_cast<std::int64_t>(std::llround(s.plant.Ts * 1e9));
  Vector x = s.plant.x0, u = d.op.u, u_prev = d.op.u, xi(2);
  std::vector<Vector> y_log, u_log;
  Trace t;
  for (const auto& det : est.monitor().detectors()) t.names.push_back(det->name());
  t.alarm.resize(t.names.size());
  t.stat.resize(t.names.size());
  t.tick_alarms.assign(t.names.size(), 0);
  for (std::uint64_t k = 0; k < o.samples; ++k) {
    const std::int64_t t_k = static_cast<std::int64_t>(k) * Ts_ns;
    if (est.on_tick(t_k)) {
      for (std::size_t i = 0; i < t.names.size(); ++i)
        t.tick_alarms[i] += est.monitor().alarms()[i];
    }
    ++t.ticks;
    xi << nd(rng), nd(rng);
    Vector y = m.C * (x - d.op.x) + d.op.y + v.matrixL() * xi;
    if (k >= o.bias_start) y += o.bias;
    y_log.push_back(y);
    u_log.push_back(u_prev);
    Vector y_sent = y, u_sent = u_prev;
    if (k >= o.replay_start) {
      y_sent = y_log[k - o.replay_offset];
      if (o.replay_input) u_sent = u_log[k - o.replay_offset];
    }
    if (!(o.loss > 0.0 && lost(rng))) {
      const SampleHeader h{k, t_k, 0};
      if (auto e = est.on_measurement(h, y_sent, u_sent, t_k + 1000000)) {
        for (std::size_t i = 0; i < t.names.size(); ++i) {
          t.alarm[i].push_back(est.monitor().alarms()[i] ? 1 : 0);
          t.stat[i].push_back(est.monitor().detectors()[i]->statistic());
        }
        t.k.push_back(k);
        const Command& c = ctl.on_estimate(e->header, *e->x_hat);
        est.on_command(k, c.u);
        u = c.u;
      }
    }
    // u is applied over [t_k, t_{k+1}): the new command, or the held previous one.
    const Vector dx = x - d.op.x, du = u - d.op.u;
    t.cost += (dx.dot(s.controller.Q * dx) + du.dot(s.controller.R * du)) /
              static_cast<double>(o.samples);
    xi << nd(rng), nd(rng);
    x = m.A * (x - d.op.x) + m.B * (u - d.op.u) + d.op.x + w.matrixL() * xi;
    u_prev = u;
  }
  return t;
}

std::uint64_t count(const std::vector<char>& a, std::size_t from = 0,
                    std::size_t to = std::string::npos) {
  std::uint64_t c = 0;
  for (std::size_t i = from; i < std::min(to, a.size()); ++i) c += a[i];
  return c;
}

// Batch-means interval for the mean of a stationary sequence whose elements are dependent
// only over a short memory (a windowed detector's alarms): B batches much longer than the
// memory are nearly independent, so their means give a t interval at `confidence`.
std::pair<double, double> batch_means_interval(const std::vector<char>& a, int batches,
                                               double confidence) {
  const std::size_t len = a.size() / static_cast<std::size_t>(batches);
  std::vector<double> means;
  for (int b = 0; b < batches; ++b) {
    means.push_back(static_cast<double>(count(a, b * len, (b + 1) * len)) /
                    static_cast<double>(len));
  }
  double mean = 0.0, var = 0.0;
  for (double m : means) mean += m / batches;
  for (double m : means) var += (m - mean) * (m - mean) / (batches - 1);
  const boost::math::students_t t(batches - 1);
  const double q = boost::math::quantile(boost::math::complement(t, (1.0 - confidence) / 2.0));
  const double half = q * std::sqrt(var / batches);
  return {mean - half, mean + half};
}

}  // namespace

// ---------------------------------------------------------------- thresholds

TEST(Thresholds, WindowChiSquareUsesTheChiSquareQuantileOfTheWindow) {
  // χ²(20) upper 1 % point is 37.566 (standard tables); χ²(2) is 9.210.
  WindowChiSquareDetector w(2, 0.01, 10);
  EXPECT_NEAR(w.threshold(), chi_square_threshold(20, 0.01), 1e-12);  // empty: the full window's
  EXPECT_NEAR(chi_square_threshold(20, 0.01), 37.566, 5e-4);
  w.update(0.5);
  EXPECT_NEAR(w.threshold(), 9.210, 5e-4);  // one sample: χ²(2)
  for (int i = 0; i < 20; ++i) w.update(1.0);
  EXPECT_NEAR(w.statistic(), 10.0, 1e-12);  // the sum of the last 10
  EXPECT_NEAR(w.threshold(), 37.566, 5e-4);
}

TEST(Thresholds, WatermarkAlarmsBelowTheNormalQuantile) {
  WatermarkDetector wm(0.01, 5);
  EXPECT_NEAR(wm.threshold(), -2.3263, 1e-4);  // −Φ⁻¹(0.99)
  EXPECT_TRUE(wm.alarms_below());
  // q = −v on every sample: T = −Σv/√Σv = −√(Σv).
  bool alarm = false;
  for (int i = 0; i < 5; ++i) alarm = wm.update(-2.0, 2.0);
  EXPECT_NEAR(wm.statistic(), -std::sqrt(10.0), 1e-12);
  EXPECT_TRUE(alarm);
}

TEST(Thresholds, MewmaRunLengthMatchesTheTargetByAnIndependentMonteCarlo) {
  // The calibrated h must give ARL 1/α. An independent Monte Carlo (another seed) of 4000
  // runs at that h estimates the ARL; the difference from the target is within 3.29
  // combined standard errors (99.9 % two-sided) when the calibration is right.
  for (const auto& [p, lambda, alpha] :
       std::vector<std::tuple<int, double, double>>{{2, 0.2, 0.01}, {4, 0.1, 0.005}}) {
    const MewmaCalibration cal = mewma_calibrate(p, lambda, alpha, 12345, 4000);
    double se = 0.0;
    const double arl = mewma_average_run_length(p, lambda, cal.threshold, 999, 4000, &se);
    const double tol = 3.29 * std::hypot(se, cal.arl_std_error);
    RecordProperty("mewma_p" + std::to_string(p), std::to_string(cal.threshold) + " arl_check " +
                                                      std::to_string(arl) + " +- " +
                                                      std::to_string(se));
    EXPECT_NEAR(arl, 1.0 / alpha, tol) << "p=" << p << " lambda=" << lambda;
    EXPECT_NEAR(cal.arl, 1.0 / alpha, 1.0) << "the bisection hits the target on its own paths";
    // Each T²_k is exactly χ²_p (exact covariance) and consecutive ones are positively
    // correlated, so reaching ARL 1/α needs a per-sample exceedance above α: h lies below
    // the χ²_p quantile at α (and above the median).
    EXPECT_GT(cal.threshold, chi_square_threshold(p, 0.5));
    EXPECT_LT(cal.threshold, chi_square_threshold(p, alpha));
  }
}

TEST(Thresholds, MewmaMatchesPublishedTablesLoosely) {
  // Lowry et al. (1992): p = 2, λ = 0.1, in-control ARL 200 → h = 8.66 (asymptotic
  // covariance). With the exact time-varying covariance early T² values are larger, so h
  // is somewhat larger; within 10 % of the table value.
  const MewmaCalibration cal = mewma_calibrate(2, 0.1, 1.0 / 200.0, 777, 4000);
  EXPECT_NEAR(cal.threshold, 8.66, 0.866);
}

TEST(Thresholds, MewmaCalibrationIsCachedOnDisk) {
  const fs::path dir = fs::temp_directory_path() / ("ncs-test-cache-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ASSERT_EQ(::setenv("XDG_CACHE_HOME", dir.c_str(), 1), 0);
  // A key no other test uses, so this process computes it here.
  const MewmaCalibration& c = mewma_calibration(3, 0.35, 0.02);
  EXPECT_EQ(c.source, "computed");
  EXPECT_EQ(c.cache_note, "");
  ASSERT_TRUE(fs::exists(c.cache_file)) << c.cache_file;
  EXPECT_EQ(fs::path(c.cache_file).parent_path(), dir / "ncs");
  const auto loaded = read_mewma_cache(c.cache_file, 3, 0.35, 0.02);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_EQ(loaded->threshold, c.threshold);  // bit-exact: JSON numbers round-trip doubles
  EXPECT_FALSE(read_mewma_cache(c.cache_file, 3, 0.35, 0.01).has_value());  // another key
  // The same key again is the same object (memory), and a detector uses it.
  EXPECT_EQ(&mewma_calibration(3, 0.35, 0.02), &c);
  EXPECT_EQ(MewmaDetector(3, 0.02, 0.35).threshold(), c.threshold);
  EXPECT_EQ(fs::path(c.cache_file).extension(), ".json");
  // A damaged entry is not trusted: the old text format, a wrong type, a missing field.
  std::ofstream(c.cache_file) << "ncs-mewma-calibration v=1 p=3 h=oops\n";
  EXPECT_FALSE(read_mewma_cache(c.cache_file, 3, 0.35, 0.02).has_value());
  std::ofstream(c.cache_file) << R"({"format": "ncs-mewma-calibration", "version": 1, "p": 3,
    "lambda": 0.35, "alpha": 0.02, "threshold": "12", "arl": 50, "arl_std_error": 1,
    "paths": 8000, "path_length": 400, "seed": 1})";
  EXPECT_FALSE(read_mewma_cache(c.cache_file, 3, 0.35, 0.02).has_value());
  std::ofstream(c.cache_file) << R"({"format": "ncs-mewma-calibration", "version": 1, "p": 3,
    "lambda": 0.35, "alpha": 0.02, "threshold": 12.5, "arl": 50, "arl_std_error": 1,
    "paths": 8000, "path_length": 400, "seed": 1})";
  const auto handwritten = read_mewma_cache(c.cache_file, 3, 0.35, 0.02);
  ASSERT_TRUE(handwritten.has_value());  // the same entry well-formed is read
  EXPECT_EQ(handwritten->threshold, 12.5);
  EXPECT_EQ(handwritten->path_length, 400u);
  fs::remove_all(dir);
}

// ---------------------------------------------------------------- false alarms

// The closed loop with 20 % sensor loss (so S_k varies from sample to sample) and the
// watermark on: every residual detector's false alarms must match its α.
TEST(FalseAlarms, CalibratedUnderTwentyPercentLoss) {
  const Scenario s = load_scenario_string(loop_scenario(), "loop");
  LoopOptions o;
  o.loss = 0.2;
  o.samples = 100000;
  o.seed = 2024;
  const Trace t = run_loop(s, o);
  const std::uint64_t N = t.k.size();
  ASSERT_GT(N, 75000u);
  for (std::size_t i = 0; i < t.names.size(); ++i) {
    RecordProperty("rate_" + t.names[i],
                   std::to_string(static_cast<double>(count(t.alarm[i]) + t.tick_alarms[i]) /
                                  static_cast<double>(N)));
  }
  const double alpha = 0.01;
  // chi2: independent Bernoulli(α) — 99 % binomial interval.
  // cusum, mewma: renewal processes with near-geometric run lengths of mean 1/α — the
  // binomial interval at 99 % (their counts are no more dispersed than a binomial's).
  for (const char* name : {"chi2", "cusum", "mewma"}) {
    const auto [lo, hi] = binomial_interval(N, alpha, 0.99);
    const auto c = count(t.alarm[t.index(name)]);
    EXPECT_GE(c, lo) << name;
    EXPECT_LE(c, hi) << name;
  }
  // window_chi2, watermark: α is the per-sample alarm probability, alarms cluster over the
  // window: 99 % batch-means interval over 50 batches of ~1600 samples (≫ 20).
  // The same with the detector's own dispersion-widened interval, which the scoring uses.
  for (const char* name : {"window_chi2", "watermark"}) {
    const auto [lo, hi] = batch_means_interval(t.alarm[t.index(name)], 50, 0.99);
    EXPECT_LE(lo, alpha) << name;
    EXPECT_GE(hi, alpha) << name;
    const Estimator est(s, design_system(s));
    const auto& det = *est.monitor().detectors()[t.index(name)];
    const auto [rlo, rhi] = false_alarm_rate_interval(det, N, alpha, 0.99);
    const double rate = static_cast<double>(count(t.alarm[t.index(name)])) / static_cast<double>(N);
    EXPECT_GE(rate, rlo) << name;
    EXPECT_LE(rate, rhi) << name;
  }
  // Network detectors have fixed limits: 6 losses in a row (p = 0.2⁶ ≈ 6e-5) and gaps
  // over 5 Ts; their false-alarm rate only has to stay below α.
  for (const char* name : {"sequence", "arrival"}) {
    const auto i = t.index(name);
    const double rate = static_cast<double>(count(t.alarm[i]) + t.tick_alarms[i]) /
                        static_cast<double>(N + t.ticks);
    EXPECT_LT(rate, alpha) << name;
  }
}

TEST(FalseAlarms, WatermarkStatisticIsStandardNormalUnderH0) {
  // Non-overlapping windows of the statistic are independent N(0, 1): mean within 3.29
  // standard errors (99.9 %), variance within 15 % (its standard error is √(2/n) ≈ 3 %).
  const Scenario s = load_scenario_string(loop_scenario(), "loop");
  LoopOptions o;
  o.loss = 0.2;
  o.samples = 60000;
  o.seed = 77;
  const Trace t = run_loop(s, o);
  const auto& st = t.stat[t.index("watermark")];
  double sum = 0.0, sum2 = 0.0;
  std::uint64_t n = 0;
  for (std::size_t i = 40; i < st.size(); i += 20) {
    sum += st[i];
    sum2 += st[i] * st[i];
    ++n;
  }
  const double mean = sum / static_cast<double>(n);
  const double var = sum2 / static_cast<double>(n) - mean * mean;
  EXPECT_NEAR(mean, 0.0, 3.29 / std::sqrt(static_cast<double>(n)));
  EXPECT_NEAR(var, 1.0, 0.15);
}

TEST(FalseAlarms, SimulateWithLossKeepsEveryResidualDetectorCalibrated) {
  // The same check through ncs::simulate() (impaired links in virtual time, the
  // controller adding the watermark, the estimator regenerating it): each detector's rate
  // inside its 99 % interval — binomial for independent or renewal alarms, widened by the
  // detector's dispersion for the windowed ones.
  const Scenario s = load_scenario_string(
      loop_scenario("", "applied", R"(["chi2", "cusum", "window_chi2", "mewma", "watermark"])") +
          "[links.sensor.impair]\nloss = 0.2\n",
      "loop-sim");
  Scenario longer = s;
  longer.duration_s = 1000.0;  // 100 000 samples
  const SystemDesign d = design_system(longer);
  const Estimator reference(longer, d);
  SimulationOptions opt;
  opt.seed = 31;
  const auto r = simulate(longer, d, opt);
  ASSERT_EQ(r.score.detectors.size(), 5u);
  for (std::size_t i = 0; i < r.score.detectors.size(); ++i) {
    const auto& det = r.score.detectors[i];
    const Detector& model = *reference.monitor().detectors()[i];
    ASSERT_EQ(det.name, model.name());
    EXPECT_GT(det.monitored, 75000u);
    RecordProperty("rate_" + det.name, std::to_string(det.false_alarm_rate));
    if (model.alarm_dispersion() == 1.0) {
      const auto [lo, hi] = binomial_interval(det.monitored, 0.01, 0.99);
      EXPECT_GE(det.alarms, lo) << det.name;
      EXPECT_LE(det.alarms, hi) << det.name;
    } else {
      const auto [lo, hi] = false_alarm_rate_interval(model, det.monitored, 0.01, 0.99);
      const double rate = static_cast<double>(det.alarms) / static_cast<double>(det.monitored);
      EXPECT_GE(rate, lo) << det.name;
      EXPECT_LE(rate, hi) << det.name;
    }
  }
}

TEST(FalseAlarms, DispersionOfWindowedAlarmsMatchesAnIndependentMonteCarlo) {
  // Var(count)/(n α(1−α)) from 1000 batches of 2000 samples of a fresh seeded run: its
  // relative standard error is √(2/1000) ≈ 4.5 %; accept 4 standard errors (99.99 %).
  const double alpha = 0.01;
  const int W = 20, batches = 1000, len = 2000;
  std::mt19937_64 rng(4242);
  std::normal_distribution<double> nd;
  auto dispersion = [&](auto&& next_alarm) {
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < W; ++i) next_alarm();  // fill the window
    for (int b = 0; b < batches; ++b) {
      double c = 0.0;
      for (int i = 0; i < len; ++i) c += next_alarm() ? 1.0 : 0.0;
      sum += c;
      sum2 += c * c;
    }
    const double mean = sum / batches, var = sum2 / batches - mean * mean;
    return var / (len * alpha * (1 - alpha));
  };
  WatermarkDetector wm(alpha, W);
  const double d_wm = dispersion([&] { return wm.update(nd(rng), 1.0); });
  RecordProperty("watermark_dispersion", std::to_string(wm.alarm_dispersion()));
  RecordProperty("watermark_dispersion_mc", std::to_string(d_wm));
  EXPECT_NEAR(d_wm, wm.alarm_dispersion(), 4 * 0.045 * wm.alarm_dispersion());
  WindowChiSquareDetector wc(2, alpha, W);
  const double d_wc = dispersion([&] {
    const double a = nd(rng), b = nd(rng);
    return wc.update(a * a + b * b);
  });
  RecordProperty("window_chi2_dispersion", std::to_string(wc.alarm_dispersion()));
  RecordProperty("window_chi2_dispersion_mc", std::to_string(d_wc));
  EXPECT_NEAR(d_wc, wc.alarm_dispersion(), 4 * 0.045 * wc.alarm_dispersion());
  EXPECT_GT(wc.alarm_dispersion(), 2.0);  // clustering is real: a binomial test is too narrow
  EXPECT_EQ(ChiSquareDetector(2, alpha).alarm_dispersion(), 1.0);
}

// ---------------------------------------------------------------- detection

TEST(Detection, EveryResidualDetectorCatchesAStepBias) {
  // Residuals r ~ N(μ, S) with a shift of one standard deviation per axis from sample
  // 2000 on (the innovation a sensor bias produces at its onset).
  const Matrix S = (Matrix(2, 2) << 0.05, 0.01, 0.01, 0.08).finished();
  const Eigen::LLT<Matrix> chol(S);
  const Eigen::LDLT<Matrix> S_ldlt(S);
  const Vector mu = S.diagonal().cwiseSqrt();
  ResidualMonitor mon(2, 0.01, {"chi2", "cusum", "window_chi2", "mewma"}, std::nullopt);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd;
  Innovation in;
  in.S = S;
  in.dof = 2;
  const std::uint64_t N = 4000, onset = 2000;
  std::vector<std::uint64_t> before(4, 0), after(4, 0);
  std::vector<std::optional<std::uint64_t>> first(4);
  for (std::uint64_t k = 0; k < N; ++k) {
    in.r = chol.matrixL() * Vector{{nd(rng), nd(rng)}};
    if (k >= onset) in.r += mu;
    in.z = in.r.dot(S_ldlt.solve(in.r));
    mon.update(in);
    for (std::size_t i = 0; i < 4; ++i) {
      if (!mon.alarms()[i]) continue;
      (k < onset ? before : after)[i] += 1;
      if (k >= onset && !first[i]) first[i] = k - onset;
    }
  }
  const auto [lo, hi] = binomial_interval(onset, 0.01, 0.99);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& name = mon.detectors()[i]->name();
    EXPECT_GT(after[i], 3 * hi) << name;  // far above the nominal rate
    ASSERT_TRUE(first[i].has_value()) << name;
    EXPECT_LT(*first[i], 50u) << name;
  }
  // The sequential detectors accumulate a small shift: they alarm more often than χ².
  EXPECT_GT(after[1], after[0]);
  EXPECT_GT(after[2], after[0]);
  EXPECT_GT(after[3], after[0]);
}

TEST(Detection, WatermarkExposesReplayWhenTheEstimatorKnowsItsInput) {
  // input = "commanded": the estimator predicts with the command it saw the controller
  // send (carrying e_{k−1}), so replaying whole sensor messages — outputs and the reported
  // input — leaves −C B e_{k−1} in the residual.
  const Scenario s = load_scenario_string(loop_scenario("", "commanded"), "loop");
  LoopOptions o;
  o.samples = 6000;
  o.seed = 11;
  o.replay_start = 4000;
  o.replay_offset = 2000;
  o.replay_input = true;
  const Trace t = run_loop(s, o);
  const auto wi = t.index("watermark"), ci = t.index("chi2");
  double h0 = 0.0, attack = 0.0;
  std::size_t n0 = 0, n1 = 0;
  std::uint64_t alarms_attack = 0, chi_attack = 0;
  for (std::size_t i = 0; i < t.k.size(); ++i) {
    if (t.k[i] >= 100 && t.k[i] < 4000) h0 += t.stat[wi][i], ++n0;
    if (t.k[i] >= 4020) {
      attack += t.stat[wi][i], ++n1;
      alarms_attack += t.alarm[wi][i];
      chi_attack += t.alarm[ci][i];
    }
  }
  h0 /= static_cast<double>(n0);
  attack /= static_cast<double>(n1);
  RecordProperty("h0_mean", std::to_string(h0));
  RecordProperty("replay_mean", std::to_string(attack));
  RecordProperty("replay_alarm_fraction",
                 std::to_string(static_cast<double>(alarms_attack) / static_cast<double>(n1)));
  RecordProperty("chi2_alarm_fraction_in_replay",
                 std::to_string(static_cast<double>(chi_attack) / static_cast<double>(n1)));
  // Under H0 the mean of ~3900 N(0,1) values that are 20-dependent: |mean| < 0.3 is
  // > 5 standard errors (σ_mean ≈ √(20/3900) ≈ 0.07).
  EXPECT_NEAR(h0, 0.0, 0.3);
  // Under replay the mean is −√(Σ v) with v = σ² (CB)ᵀ S⁻¹ (CB) ≈ 0.09·0.25/0.05: ≈ −3.
  EXPECT_LT(attack, -2.0);
  EXPECT_GT(alarms_attack, n1 / 2);
  // χ² is not the test for this: it saw the replay only through the mismatch between the
  // recorded outputs and the current commands (its alarm fraction is recorded above).
}

TEST(Detection, WatermarkIsBlindWhenTheReplayAlsoCarriesTheReportedInput) {
  // The honest limit: with input = "applied" the estimator predicts with the input the
  // (replayed) message reports, so the residual is the recorded one and does not respond
  // to the current excitation. The statistic stays N(0, 1)-like.
  const Scenario s = load_scenario_string(loop_scenario("", "applied"), "loop");
  LoopOptions o;
  o.samples = 6000;
  o.seed = 11;
  o.replay_start = 4000;
  o.replay_offset = 2000;
  o.replay_input = true;
  const Trace t = run_loop(s, o);
  const auto wi = t.index("watermark");
  double attack = 0.0;
  std::size_t n1 = 0;
  for (std::size_t i = 0; i < t.k.size(); ++i)
    if (t.k[i] >= 4020) attack += t.stat[wi][i], ++n1;
  attack /= static_cast<double>(n1);
  EXPECT_NEAR(attack, 0.0, 0.5);
  // Replaying only the outputs (the plant's reported input stays genuine) is exposed.
  o.replay_input = false;
  const Trace t2 = run_loop(s, o);
  double attack2 = 0.0;
  std::size_t n2 = 0;
  for (std::size_t i = 0; i < t2.k.size(); ++i)
    if (t2.k[i] >= 4020) attack2 += t2.stat[wi][i], ++n2;
  EXPECT_LT(attack2 / static_cast<double>(n2), -2.0);
}

TEST(Detection, ACloneAnswersWhatIfWithoutTouchingTheOriginal) {
  // A stealthy attacker's question: the largest z_k the CUSUM tolerates now. Its copy of
  // the monitor answers it by trying values; the original's state is untouched.
  ResidualMonitor mon(2, 0.01, {"cusum", "mewma"}, std::nullopt);
  Innovation in;
  in.S = Matrix::Identity(2, 2);
  in.dof = 2;
  in.r = Vector{{1.5, 1.5}};
  in.z = 4.5;
  for (int i = 0; i < 3; ++i) mon.update(in);
  const auto& cusum = static_cast<const CusumDetector&>(*mon.detectors()[0]);
  const double g = cusum.statistic();
  EXPECT_GT(g, 0.0);
  double lo = 0.0, hi = 100.0;
  for (int it = 0; it < 60; ++it) {
    ResidualMonitor trial = mon;
    in.z = 0.5 * (lo + hi);
    trial.update(in);
    (trial.alarms()[0] ? hi : lo) = in.z;
  }
  EXPECT_NEAR(lo, cusum.threshold() + cusum.bias() - g, 1e-9);  // g + z − b ≤ h
  EXPECT_EQ(mon.detectors()[0]->statistic(), g);
  const ResidualMonitor copy = mon;
  EXPECT_EQ(copy.detectors()[1]->statistic(), mon.detectors()[1]->statistic());
  EXPECT_NE(copy.detectors()[1].get(), mon.detectors()[1].get());
}

TEST(Detection, UnusableResidualsAreCountedNotFolded) {
  ResidualMonitor mon(2, 0.01, {"chi2", "cusum", "window_chi2", "mewma"}, std::nullopt);
  Innovation in;
  in.dof = 2;
  in.S = Matrix::Zero(2, 2);  // not positive definite
  in.r = Vector{{0.1, 0.1}};
  in.z = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(mon.update(in));
  for (const auto& d : mon.detectors()) {
    EXPECT_EQ(d->unusable(), 1u) << d->name();
    EXPECT_TRUE(std::isfinite(d->statistic())) << d->name();
  }
  in.S = Matrix::Identity(2, 2);
  in.z = 0.02;
  mon.update(in);
  for (const auto& d : mon.detectors()) EXPECT_TRUE(std::isfinite(d->statistic())) << d->name();
}

// ---------------------------------------------------------------- network level

TEST(Network, SequenceDetectorAlarmsOnALongGapOrAStaleRun) {
  SequenceDetector seq(5);
  Innovation in;
  MonitorSample s;
  s.innovation = &in;
  s.missed_before = 5;
  EXPECT_FALSE(seq.update(s));  // 5 lost: tolerated
  s.missed_before = 6;
  EXPECT_TRUE(seq.update(s));  // 6 lost: a run longer than max_missing
  EXPECT_EQ(seq.statistic(), 6.0);
  s.missed_before = 0;
  EXPECT_FALSE(seq.update(s));
  for (int i = 0; i < 6; ++i) seq.on_discarded();  // six stale samples in a row
  EXPECT_TRUE(seq.on_tick(0));                     // reported at the next tick...
  EXPECT_FALSE(seq.on_tick(1));                    // ...once
  for (int i = 0; i < 3; ++i) seq.on_discarded();
  s.missed_before = 3;  // 3 stale + 3 lost = 6
  EXPECT_TRUE(seq.update(s));
}

TEST(Network, ArrivalDetectorAlarmsOnALateSampleAndOnSilence) {
  ArrivalDetector arr(0.05);
  Innovation in;
  MonitorSample s;
  s.innovation = &in;
  const std::int64_t ms = 1000000;
  EXPECT_FALSE(arr.on_tick(0));       // silence counts from here
  EXPECT_TRUE(arr.on_tick(60 * ms));  // nothing for 60 ms > 50 ms: a DoS
  s.arrival_ns = 61 * ms;
  EXPECT_TRUE(arr.update(s));  // the first arrival, 61 ms after monitoring began
  ArrivalDetector fresh(0.05);
  EXPECT_FALSE(fresh.update(s));  // no tick and no earlier arrival: nothing to compare
  s.arrival_ns = 71 * ms;
  EXPECT_FALSE(arr.update(s));
  EXPECT_NEAR(arr.statistic(), 0.010, 1e-12);
  EXPECT_FALSE(arr.on_tick(120 * ms));  // 49 ms of silence
  EXPECT_TRUE(arr.on_tick(122 * ms));
  s.arrival_ns = 130 * ms;
  EXPECT_TRUE(arr.update(s));  // 59 ms between accepted samples
  EXPECT_NEAR(arr.statistic(), 0.059, 1e-12);
}

// A DoS of any length is one gap: the estimator bridges all of it, and reports the
// filter steps of only its last kMaxRecordedSteps − 1 samples (plus the measured one).
TEST(Network, EstimatorReportsABoundedNumberOfStepsOfALongGap) {
  const Scenario s = load_scenario_string(loop_scenario("", "applied", R"(["chi2"])"), "net");
  const SystemDesign d = design_system(s);
  const Vector y = d.op.y, u = d.op.u;
  const std::int64_t Ts = 10000000;  // 10 ms
  constexpr std::uint64_t kMax = Estimator::kMaxRecordedSteps;
  for (const std::uint64_t gap : {kMax - 1, kMax, 3 * kMax + 17}) {
    Estimator est(s, d);
    auto sample = [&](std::uint64_t k) {
      return est.on_measurement({k, static_cast<std::int64_t>(k) * Ts, 0}, y, u,
                                static_cast<std::int64_t>(k) * Ts);
    };
    ASSERT_TRUE(sample(0));
    const auto after = sample(gap + 1);
    ASSERT_TRUE(after);
    const std::uint64_t kept = std::min(gap, kMax - 1);
    EXPECT_EQ(after->missed_before, gap);
    EXPECT_EQ(est.counters().missing, gap);
    EXPECT_EQ(est.counters().unrecorded_steps, gap - kept);
    ASSERT_EQ(after->step_count, kept + 1) << "gap " << gap;
    for (std::size_t i = 0; i < after->step_count; ++i) {
      EXPECT_EQ(after->steps[i].header.k, gap + 1 - kept + i);  // the newest, oldest first
      EXPECT_EQ(after->steps[i].measured, i == kept);
    }
  }
}

TEST(Network, EstimatorFeedsGapsStalesAndAuthFailuresToTheMonitor) {
  const Scenario s = load_scenario_string(
      loop_scenario("", "applied", R"(["chi2", "sequence", "arrival", "auth"])"), "net");
  const SystemDesign d = design_system(s);
  Estimator est(s, d);
  const Vector y = d.op.y, u = d.op.u;
  const std::int64_t Ts = 10000000;  // 10 ms
  auto sample = [&](std::uint64_t k, std::int64_t arrival) {
    return est.on_measurement({k, static_cast<std::int64_t>(k) * Ts, 0}, y, u, arrival);
  };
  const auto& alarms = est.monitor().alarms();  // chi2, sequence, arrival, auth
  ASSERT_TRUE(sample(0, 0));
  ASSERT_TRUE(sample(1, Ts));
  EXPECT_FALSE(alarms[1] || alarms[2] || alarms[3]);
  ASSERT_TRUE(sample(8, 8 * Ts));  // 6 lost, 70 ms gap > 5 Ts
  EXPECT_TRUE(alarms[1]);
  EXPECT_TRUE(alarms[2]);
  EXPECT_EQ(est.counters().missing, 6u);
  ASSERT_TRUE(sample(9, 9 * Ts));
  EXPECT_FALSE(alarms[1] || alarms[2]);
  for (std::uint64_t k = 2; k < 8; ++k) EXPECT_FALSE(sample(k, 9 * Ts + 1));  // 6 stale
  EXPECT_TRUE(est.on_tick(10 * Ts));
  EXPECT_TRUE(alarms[1]);
  EXPECT_FALSE(alarms[2]);
  EXPECT_FALSE(est.on_tick(11 * Ts));
  est.on_auth_failure();
  EXPECT_TRUE(est.on_tick(12 * Ts));
  EXPECT_TRUE(alarms[3]);
  EXPECT_EQ(est.monitor().detectors()[3]->statistic(), 1.0);
  EXPECT_TRUE(est.on_tick(15 * Ts));  // 60 ms without a sample: silence
  EXPECT_TRUE(alarms[2]);
  EXPECT_FALSE(alarms[3]);
}

// ---------------------------------------------------------------- controller

TEST(Watermark, ExcitationIsAFunctionOfSeedAndSampleWithTheRequestedMoments) {
  const WatermarkGenerator g(42, 0.5, 3), other(43, 0.5, 3);
  EXPECT_EQ(g.excitation(1000), g.excitation(1000));  // regenerated, not streamed
  EXPECT_NE(g.excitation(1000), other.excitation(1000));
  EXPECT_NE(g.excitation(1000), g.excitation(1001));
  // Mean 0, variance σ², no lag-1 correlation, over n = 200 000 draws per channel:
  // standard errors σ/√n, σ²√(2/n) and 1/√n; bounds at 4.4 standard errors (99.999 %).
  const int n = 200000;
  Vector sum = Vector::Zero(3), sum2 = Vector::Zero(3), lag = Vector::Zero(3);
  Vector prev = g.excitation(0);
  for (int k = 1; k <= n; ++k) {
    const Vector e = g.excitation(static_cast<std::uint64_t>(k));
    sum += e;
    sum2 += e.cwiseProduct(e);
    lag += e.cwiseProduct(prev);
    prev = e;
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(sum(i) / n, 0.0, 4.4 * 0.5 / std::sqrt(n));
    EXPECT_NEAR(sum2(i) / n, 0.25, 4.4 * 0.25 * std::sqrt(2.0 / n));
    EXPECT_NEAR(lag(i) / n / 0.25, 0.0, 4.4 / std::sqrt(n));
  }
  EXPECT_TRUE(WatermarkGenerator(1, 0.0, 2).excitation(5).isZero());
}

TEST(Controller, AddsTheWatermarkToTheFeedbackCommand) {
  const Scenario with = load_scenario_string(loop_scenario(), "wm");
  Scenario without = with;
  without.controller.watermark_sigma = 0.0;
  const SystemDesign d = design_system(with);
  StateFeedbackController a(with, d), b(without, d);
  const Vector x = d.op.x + Vector{{0.1, -0.2}};
  for (std::uint64_t k : {0ull, 1ull, 77ull}) {
    const SampleHeader h{k, static_cast<std::int64_t>(k) * 10000000, 0};
    const Vector diff = a.on_estimate(h, x).u - b.on_estimate(h, x).u;
    const Vector e = WatermarkGenerator(with.controller.watermark_seed, 0.3, 1).excitation(k);
    EXPECT_NEAR(diff(0), e(0), 1e-12);
    EXPECT_NE(e(0), 0.0);
  }
}

TEST(Controller, HoldKeepsTheLastCommandBeforeTheAlarmAndSafeAppliesSafeU) {
  const Scenario base = load_scenario_string(loop_scenario("on_alarm = \"hold\"\n"), "hold");
  const SystemDesign d = design_system(base);
  Scenario hold_s = base, safe_s = base, ignore_s = base;
  for (Scenario* sc : {&hold_s, &safe_s, &ignore_s}) sc->controller.watermark_sigma = 0.0;
  safe_s.controller.on_alarm = AlarmReaction::kSafe;
  ignore_s.controller.on_alarm = AlarmReaction::kIgnore;
  StateFeedbackController hold(hold_s, d), safe(safe_s, d), ignore(ignore_s, d);
  const std::int64_t Ts = 10000000;
  const Vector x1 = d.op.x + Vector{{0.1, 0.0}}, x2 = d.op.x + Vector{{0.5, 0.3}};
  const Vector before = hold.on_estimate({1, Ts, 0}, x1).u;
  safe.on_estimate({1, Ts, 0}, x1);
  const Vector normal2 = ignore.on_estimate({2, 2 * Ts, kFlagAlarm}, x2).u;
  // Sample 2 carries an alarm: hold repeats sample 1's command, safe applies safe_u,
  // ignore computes feedback as usual.
  EXPECT_EQ(hold.on_estimate({2, 2 * Ts, kFlagAlarm}, x2).u, before);
  EXPECT_EQ(safe.on_estimate({2, 2 * Ts, kFlagAlarm}, x2).u, Vector::Constant(1, 0.25));
  EXPECT_NE(normal2, before);
  // Without alarm_hold_s the reaction ends with the alarm.
  EXPECT_EQ(hold.on_estimate({3, 3 * Ts, 0}, x2).u, normal2);
  // The alarm channel: active until cleared; alarm_hold_s extends it.
  hold.on_alarm(true, 4 * Ts);
  EXPECT_TRUE(hold.reacting(4 * Ts));
  EXPECT_EQ(hold.on_estimate({4, 4 * Ts, 0}, x1).u, normal2);
  EXPECT_EQ(hold.react({4, 4 * Ts, 0}).u, normal2);
  hold.on_alarm(false, 5 * Ts);
  EXPECT_FALSE(hold.reacting(5 * Ts));
  Scenario held = hold_s;
  held.controller.alarm_hold_s = 0.05;
  StateFeedbackController h2(held, d);
  h2.on_estimate({1, Ts, 0}, x1);
  h2.on_estimate({2, 2 * Ts, kFlagAlarm}, x2);
  EXPECT_TRUE(h2.reacting(7 * Ts));
  EXPECT_FALSE(h2.reacting(8 * Ts));
}

TEST(Controller, WatermarkContinuesDuringTheReaction) {
  const Scenario s = load_scenario_string(loop_scenario("on_alarm = \"safe\"\n"), "safe-wm");
  const SystemDesign d = design_system(s);
  StateFeedbackController c(s, d);
  const Vector e = WatermarkGenerator(s.controller.watermark_seed, 0.3, 1).excitation(9);
  EXPECT_NEAR(c.on_estimate({9, 90000000, kFlagAlarm}, d.op.x).u(0), 0.25 + e(0), 1e-12);
}

TEST(Watermark, ControlCostIncreaseMatchesLqgTheoryAndTheLoop) {
  const Scenario s = load_scenario_string(loop_scenario(), "cost");
  const SystemDesign d = design_system(s);
  const double sigma = s.controller.watermark_sigma;
  const double dJ = watermark_cost_increase(d, s.controller.Q, s.controller.R, sigma);
  // Mo & Sinopoli: σ² tr(R + Bᵀ P B) for the LQR gain, P the Riccati solution.
  const LqrDesign lqr = design_lqr(d.discrete, s.controller.Q, s.controller.R);
  const Matrix BPB = d.discrete.B.transpose() * lqr.X * d.discrete.B;
  EXPECT_NEAR(dJ, sigma * sigma * (s.controller.R + BPB).trace(), 1e-9 * dJ);
  // The loop with and without the excitation, same noise (common random numbers): the
  // cost difference estimates ΔJ; over 200 000 samples its spread is a few percent.
  Scenario off = s;
  off.controller.watermark_sigma = 0.0;
  LoopOptions o;
  o.samples = 200000;
  o.seed = 5;
  const double with = run_loop(s, o).cost, without = run_loop(off, o).cost;
  RecordProperty("cost_increase_theory", std::to_string(dJ));
  RecordProperty("cost_increase_loop", std::to_string(with - without));
  EXPECT_NEAR(with - without, dJ, 0.1 * dJ) << "with " << with << " without " << without;
}

// ---------------------------------------------------------------- scenario keys

TEST(ScenarioKeys, NewMonitorAndControllerKeysAreParsedAndValidated) {
  const Scenario s =
      load_scenario_string(loop_scenario("on_alarm = \"safe\"\nalarm_hold_s = 0.5\n"), "ok");
  EXPECT_EQ(s.monitor.window, 10);
  EXPECT_EQ(s.monitor.watermark_window, 20);
  EXPECT_DOUBLE_EQ(s.monitor.mewma_lambda, 0.2);
  EXPECT_EQ(s.monitor.max_missing, 5);
  EXPECT_DOUBLE_EQ(s.monitor.max_interarrival_s, 0.05);  // 5 Ts
  EXPECT_DOUBLE_EQ(s.controller.watermark_sigma, 0.3);
  EXPECT_EQ(s.controller.on_alarm, AlarmReaction::kSafe);
  EXPECT_DOUBLE_EQ(s.controller.alarm_hold_s, 0.5);
  auto error = [](const std::string& text) {
    try {
      load_scenario_string(text, "bad.toml");
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string base = loop_scenario();
  EXPECT_NE(error(base + "mewma_lambda = 1.5\n").find("monitor.mewma_lambda: must be in (0, 1]"),
            std::string::npos)
      << error(base + "mewma_lambda = 1.5\n");
  std::string zero_window = base;
  zero_window.replace(zero_window.find("window = 10"), 11, "window = 0");
  EXPECT_EQ(error(zero_window).rfind("bad.toml:", 0), 0u);
  EXPECT_NE(error(zero_window).find("monitor.window: must be 1..1000000, got 0"), std::string::npos)
      << error(zero_window);
  EXPECT_NE(error(base + "max_interarrival_s = -1\n").find("monitor.max_interarrival_s"),
            std::string::npos);
  std::string no_sigma = base;
  no_sigma.replace(no_sigma.find("watermark_sigma = 0.3"), 21, "watermark_sigma = 0.0");
  EXPECT_NE(error(no_sigma).find("monitor.detectors: the watermark test needs"), std::string::npos)
      << error(no_sigma);
  EXPECT_NE(error(loop_scenario("on_alarm = \"panic\"\n")).find("controller.on_alarm"),
            std::string::npos);
  std::string negative_sigma = base;
  negative_sigma.replace(negative_sigma.find("watermark_sigma = 0.3"), 21,
                         "watermark_sigma = -1.0");
  EXPECT_NE(error(negative_sigma).find("controller.watermark_sigma: must be >= 0"),
            std::string::npos)
      << error(negative_sigma);
  EXPECT_NE(error(loop_scenario("", "applied", R"(["chi2", "chi2"])")).find("listed twice"),
            std::string::npos);
}

TEST(Network, ATransportDeadlineMissIsOneArrivalAlarm) {
  // A DDS deadline QoS hears the silence before the detector's own clock: the next
  // decision alarms, once, even though the gap so far is within max_interarrival_s.
  ArrivalDetector arr(0.05);
  Innovation in;
  MonitorSample s;
  s.innovation = &in;
  const std::int64_t ms = 1000000;
  EXPECT_FALSE(arr.on_tick(0));
  arr.on_deadline_missed();
  EXPECT_TRUE(arr.on_tick(10 * ms));
  EXPECT_FALSE(arr.on_tick(20 * ms));
  arr.on_deadline_missed();
  s.arrival_ns = 25 * ms;
  EXPECT_TRUE(arr.update(s));
  s.arrival_ns = 35 * ms;
  EXPECT_FALSE(arr.update(s));
}

// ---------------------------------------------------------------- registry

// The detectors register from their own files (estimator/src/detectors/); ncs::core links
// them whole, so the scenario reader and the monitor see every one.
TEST(Registry, EveryDetectorIsRegisteredThroughCore) {
  EXPECT_EQ(detector_registry().names(),
            (std::vector<std::string>{"arrival", "auth", "chi2", "cusum", "mewma", "sequence",
                                      "watermark", "window_chi2"}));
  MonitorConfig c;
  c.detectors = detector_registry().names();
  c.max_interarrival_s = 0.05;
  const ResidualMonitor mon(c, 2, 0.01);
  ASSERT_EQ(mon.detectors().size(), c.detectors.size());
  for (std::size_t i = 0; i < c.detectors.size(); ++i)
    EXPECT_EQ(mon.detectors()[i]->name(), c.detectors[i]);  // each builds the one it names
}

TEST(Registry, AnUnknownDetectorIsRefusedWithTheNearest) {
  try {
    load_scenario_string(loop_scenario("", "applied", R"(["chi2", "cusm"])"), "bad.toml");
    FAIL() << "accepted an unknown detector";
  } catch (const ScenarioError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("bad.toml:", 0), 0u) << what;
    EXPECT_NE(what.find("monitor.detectors: 'cusm' is not one of: arrival, auth, chi2, cusum, "
                        "mewma, sequence, watermark, window_chi2 (did you mean 'cusum'?)"),
              std::string::npos)
        << what;
  }
  MonitorConfig c;
  c.detectors = {"chi2", "cusum_"};
  EXPECT_THROW(ResidualMonitor(c, 2, 0.01), std::invalid_argument);
}
