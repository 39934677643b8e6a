// Detection verdicts: the sequential binomial test against Monte Carlo oracles written
// here (i.i.d. Bernoulli alarm streams and the real detectors on null residuals), and the
// null model each detector gets.
#include <gtest/gtest.h>

#include <algorithm>
#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <functional>
#include <iostream>
#include <random>
#include <vector>

#include "ncs/core/system_design.hpp"
#include "ncs/estimator/detectors.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/evaluation.hpp"

using namespace ncs;

namespace {

constexpr double kConfidence = 0.99;

// The largest false-positive count a test of size ≤ 1 − kConfidence shows in `reps`
// windows, except with probability 0.1 %: more is evidence that its size is too large.
std::uint64_t max_false_positives(std::uint64_t reps) {
  return binomial_interval(reps, 1.0 - kConfidence, 0.998).second;
}

// Alarm positions of one i.i.d. Bernoulli(rate) window of n samples.
std::vector<std::uint64_t> bernoulli_window(std::mt19937_64& rng, std::uint64_t n, double rate) {
  std::bernoulli_distribution alarm(rate);
  std::vector<std::uint64_t> pos;
  for (std::uint64_t j = 0; j < n; ++j)
    if (alarm(rng)) pos.push_back(j);
  return pos;
}

// Brute-force the statistic of the header: min over prefixes of P(Bin(n, p) ≥ S_n),
// taken at every sample (not only at alarms), straight from Boost's binomial.
double min_prefix_p(const std::vector<std::uint64_t>& pos, std::uint64_t n, double p) {
  double m = 1.0;
  std::uint64_t s = 0;
  std::size_t next = 0;
  for (std::uint64_t j = 0; j < n; ++j) {
    if (next < pos.size() && pos[next] == j) ++s, ++next;
    if (s == 0) continue;
    const boost::math::binomial_distribution<double> bin(static_cast<double>(j + 1), p);
    m = std::min(m, boost::math::cdf(boost::math::complement(bin, static_cast<double>(s - 1))));
  }
  return m;
}

}  // namespace

TEST(DetectionVerdict, CrossingProbabilityMatchesAMonteCarlo) {
  // The DP's P_H0(min_n p_n ≤ level) against the frequency of that event in simulated
  // Bernoulli streams, statistic computed by brute force: inside a 99.9 % binomial interval.
  std::mt19937_64 rng(20261215);
  constexpr std::uint64_t kReps = 8000;
  for (const auto& [n, p, level] : {std::tuple{50ULL, 0.05, 0.01}, std::tuple{200ULL, 0.01, 0.002},
                                    std::tuple{300ULL, 0.02, 0.05}}) {
    const double exact = prefix_crossing_probability(n, p, level);
    std::uint64_t hits = 0;
    for (std::uint64_t r = 0; r < kReps; ++r)
      hits += min_prefix_p(bernoulli_window(rng, n, p), n, p) <= level ? 1 : 0;
    const auto [lo, hi] = binomial_interval(kReps, exact, 0.999);
    EXPECT_GE(hits, lo) << "n=" << n << " p=" << p << " level=" << level << " exact=" << exact;
    EXPECT_LE(hits, hi) << "n=" << n << " p=" << p << " level=" << level << " exact=" << exact;
    // Looking at every prefix costs: the crossing is likelier than the level itself.
    EXPECT_GT(exact, level);
  }
}

// The DP as first written: the boundary tested at every sample, straight from Boost's
// binomial. The library finds where the boundary rises by bisection instead; both must
// give the same number, bit for bit.
double crossing_probability_scanning_every_sample(std::uint64_t n, double p, double level) {
  auto tail = [&](std::uint64_t j, std::uint64_t c) {
    if (c > j) return 0.0;
    const boost::math::binomial_distribution<double> bin(static_cast<double>(j), p);
    return boost::math::cdf(boost::math::complement(bin, static_cast<double>(c - 1)));
  };
  std::vector<double> not_crossed{1.0}, next;
  std::uint64_t boundary = 1;
  double crossed = 0.0;
  for (std::uint64_t j = 1; j <= n; ++j) {
    next.assign(not_crossed.size() + 1, 0.0);
    for (std::size_t s = 0; s < not_crossed.size(); ++s) {
      next[s] += not_crossed[s] * (1.0 - p);
      next[s + 1] += not_crossed[s] * p;
    }
    while (tail(j, boundary) > level) ++boundary;
    for (std::size_t s = boundary; s < next.size(); ++s) crossed += next[s];
    if (next.size() > boundary) next.resize(boundary);
    not_crossed.swap(next);
  }
  return std::min(1.0, crossed);
}

TEST(DetectionVerdict, CrossingProbabilityIsTheDirectScanBitForBit) {
  for (const std::uint64_t n : {1ULL, 2ULL, 7ULL, 100ULL, 1000ULL, 5000ULL})
    for (const double p : {0.001, 0.01, 0.05, 0.3, 0.9})
      for (const double level : {1e-6, 1e-3, 0.01, 0.2, 0.9}) {
        const double direct = crossing_probability_scanning_every_sample(n, p, level);
        EXPECT_EQ(prefix_crossing_probability(n, p, level), direct)
            << "n=" << n << " p=" << p << " level=" << level;
      }
}

TEST(DetectionVerdict, CrossingProbabilityOfOneSampleIsExact) {
  EXPECT_DOUBLE_EQ(prefix_crossing_probability(1, 0.01, 0.02), 0.01);  // one alarm: p_1 = p
  EXPECT_DOUBLE_EQ(prefix_crossing_probability(1, 0.01, 0.005), 0.0);  // p_1 = 0.01 > level
  EXPECT_DOUBLE_EQ(prefix_crossing_probability(0, 0.01, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(prefix_crossing_probability(10, 0.01, 1.0), 1.0);
}

TEST(DetectionVerdict, ChanceAloneRarelyPasses) {
  // i.i.d. Bernoulli(α) windows: the verdict's false-positive rate is ≤ 1 %, also for long
  // windows where "at least one alarm" passes 95 % of the time (α = 0.01, 300 samples).
  std::mt19937_64 rng(7);
  constexpr std::uint64_t kReps = 2000;
  for (const auto& [n, alpha] : {std::pair{300ULL, 0.01}, std::pair{1000ULL, 0.01},
                                 std::pair{100ULL, 0.05}, std::pair{20ULL, 0.1}}) {
    std::uint64_t positives = 0, any_alarm = 0;
    for (std::uint64_t r = 0; r < kReps; ++r) {
      const auto pos = bernoulli_window(rng, n, alpha);
      positives += sequential_binomial_test(pos, n, alpha, kConfidence).detected ? 1 : 0;
      any_alarm += pos.empty() ? 0 : 1;
    }
    EXPECT_LE(positives, max_false_positives(kReps)) << "n=" << n << " alpha=" << alpha;
    std::cout << "Bernoulli(" << alpha << "), " << n << " samples: " << positives << " of " << kReps
              << " detected; at least one alarm in " << any_alarm << "\n";
    if (n * alpha >= 3.0) {
      EXPECT_GT(any_alarm, kReps / 2) << "the old verdict, for contrast";
    }
  }
}

TEST(DetectionVerdict, ARealShiftIsDetectedEarly) {
  // The alarm rate rises from α = 0.01 to 0.3 at the window start: detected in every
  // window, after a handful of alarms — well before the count a whole-window test needs.
  std::mt19937_64 rng(11);
  constexpr std::uint64_t kN = 300, kReps = 500;
  const boost::math::binomial_distribution<double> null(kN, 0.01);
  const double needed_whole_window = boost::math::quantile(boost::math::complement(null, 0.01));
  std::uint64_t detected = 0;
  std::vector<double> decided;
  for (std::uint64_t r = 0; r < kReps; ++r) {
    const auto pos = bernoulli_window(rng, kN, 0.3);
    const auto v = sequential_binomial_test(pos, kN, 0.01, kConfidence);
    if (!v.detected) continue;
    ++detected;
    ASSERT_TRUE(v.decided_at.has_value());
    EXPECT_TRUE(std::binary_search(pos.begin(), pos.end(), *v.decided_at));
    EXPECT_LE(v.p_value, 1.0 - kConfidence);
    decided.push_back(static_cast<double>(*v.decided_at));
  }
  EXPECT_EQ(detected, kReps);
  std::sort(decided.begin(), decided.end());
  const double median = decided[decided.size() / 2];
  EXPECT_LT(median, needed_whole_window / 0.3) << "whole-window count " << needed_whole_window;
  EXPECT_LT(median, 20.0);
}

TEST(DetectionVerdict, DecisionIsTheFirstPrefixThatRejects) {
  // Alarms at 0, 1, 2 out of 300 at α = 0.01: p_3 = 10⁻⁶ rejects; the verdict is reached at
  // the alarm after which the sequential p-value first drops below 1 %.
  const std::vector<std::uint64_t> pos{0, 1, 2, 150};
  const auto v = sequential_binomial_test(pos, 300, 0.01, kConfidence);
  ASSERT_TRUE(v.detected);
  EXPECT_LE(*v.decided_at, 2u);
  // One alarm earlier the prefix did not yet reject.
  std::vector<std::uint64_t> before(pos.begin(), std::find(pos.begin(), pos.end(), *v.decided_at));
  EXPECT_FALSE(sequential_binomial_test(before, 300, 0.01, kConfidence).detected);
  EXPECT_EQ(v.counted_alarms, 4u);
  EXPECT_DOUBLE_EQ(v.expected_alarms, 3.0);
}

TEST(DetectionVerdict, EdgeCases) {
  const auto none = sequential_binomial_test({}, 100, 0.01, kConfidence);
  EXPECT_FALSE(none.detected);
  EXPECT_EQ(none.p_value, 1.0);
  const auto impossible = sequential_binomial_test({42}, 100, 0.0, kConfidence);
  EXPECT_TRUE(impossible.detected);
  EXPECT_EQ(impossible.p_value, 0.0);
  EXPECT_EQ(*impossible.decided_at, 42u);
  // Every sample alarms under the null: nothing is evidence.
  EXPECT_FALSE(sequential_binomial_test({0, 1, 2}, 3, 1.0, kConfidence).detected);
  EXPECT_THROW(sequential_binomial_test({3, 2}, 10, 0.01, kConfidence), std::invalid_argument);
  EXPECT_THROW(sequential_binomial_test({10}, 10, 0.01, kConfidence), std::invalid_argument);
  EXPECT_THROW(sequential_binomial_test({1}, 10, -0.1, kConfidence), std::invalid_argument);
  EXPECT_THROW(sequential_binomial_test({1}, 10, 0.01, 1.0), std::invalid_argument);
  EXPECT_THROW(prefix_crossing_probability(10, std::nan(""), 0.1), std::invalid_argument);
}

namespace {

// The verdict's false-positive count over `reps` null windows of `n` samples of a real
// detector, after a burn-in so the window starts in its stationary regime, as in a run.
// `feed` draws one null sample and returns the detector's alarm.
template <class Feed>
std::uint64_t detector_false_positives(const Detector& det, double alpha, std::uint64_t n,
                                       std::uint64_t reps, Feed feed) {
  const AlarmNullModel null = alarm_null_model(det, alpha, 0, 0, kConfidence);
  EXPECT_TRUE(null.usable);
  std::uint64_t positives = 0;
  for (std::uint64_t r = 0; r < reps; ++r) {
    for (int k = 0; k < 200; ++k) feed();
    std::vector<std::uint64_t> pos;
    for (std::uint64_t j = 0; j < n; ++j)
      if (feed() && j % null.stride == 0) pos.push_back(j / null.stride);
    const std::uint64_t counted = (n + null.stride - 1) / null.stride;
    positives += sequential_binomial_test(pos, counted, null.rate, null.test_confidence).detected;
  }
  // The measured size, for the docs (bounded by the EXPECTs of the callers).
  std::cout << det.name() << ": " << positives << " of " << reps << " null windows detected\n";
  return positives;
}

}  // namespace

TEST(DetectionVerdict, RealDetectorsOnNullResidualsRarelyPass) {
  // The null models of the residual detectors against the detectors themselves, fed the
  // residual statistics they see without attack (z ~ χ²₂, whitened r ~ N(0, I₂)).
  constexpr double kAlpha = 0.01;
  constexpr std::uint64_t kN = 300, kReps = 2000;
  std::mt19937_64 rng(99);
  std::chi_squared_distribution<double> chi2(2.0);
  std::normal_distribution<double> normal;
  ChiSquareDetector c(2, kAlpha);
  EXPECT_LE(detector_false_positives(c, kAlpha, kN, kReps, [&] { return c.update(chi2(rng)); }),
            max_false_positives(kReps));
  CusumDetector cusum(2, kAlpha);
  EXPECT_LE(
      detector_false_positives(cusum, kAlpha, kN, kReps, [&] { return cusum.update(chi2(rng)); }),
      max_false_positives(kReps));
  MewmaDetector mewma(2, kAlpha, 0.2);
  Vector w(2);
  EXPECT_LE(detector_false_positives(mewma, kAlpha, kN, kReps,
                                     [&] {
                                       w << normal(rng), normal(rng);
                                       return mewma.update_whitened(w);
                                     }),
            max_false_positives(kReps));
  WindowChiSquareDetector window(2, kAlpha, 10);
  EXPECT_LE(
      detector_false_positives(window, kAlpha, kN, kReps, [&] { return window.update(chi2(rng)); }),
      max_false_positives(kReps));
}

TEST(DetectionVerdict, WindowedAlarmsNeedTheStride) {
  // Why window_chi2 is counted at every W-th sample: its alarms cluster over W samples, and
  // a binomial test of every sample at α passes by chance far more often than 1 %.
  constexpr double kAlpha = 0.01;
  constexpr std::uint64_t kN = 300, kReps = 2000;
  std::mt19937_64 rng(5);
  std::chi_squared_distribution<double> chi2(2.0);
  WindowChiSquareDetector window(2, kAlpha, 10);
  std::uint64_t positives = 0;
  for (std::uint64_t r = 0; r < kReps; ++r) {
    for (int k = 0; k < 50; ++k) window.update(chi2(rng));
    std::vector<std::uint64_t> pos;
    for (std::uint64_t j = 0; j < kN; ++j)
      if (window.update(chi2(rng))) pos.push_back(j);
    positives += sequential_binomial_test(pos, kN, kAlpha, kConfidence).detected ? 1 : 0;
  }
  std::cout << "window_chi2 counted at every sample: " << positives << " of " << kReps
            << " null windows detected\n";
  EXPECT_GT(positives, 3 * max_false_positives(kReps));
  EXPECT_EQ(alarm_null_model(window, kAlpha, 0, 0).stride, 10u);
}

TEST(DetectionVerdict, RealDetectorsSeeARealShift) {
  // A one-σ bias on each residual axis: z becomes noncentral χ²₂(λ = 2), the whitened
  // residual N(1, I). Every residual detector's verdict is "detected" in (almost) every
  // window: the verdict has power, not only size.
  constexpr double kAlpha = 0.01;
  constexpr std::uint64_t kN = 300, kReps = 200;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  auto shifted_z = [&] {
    const double a = normal(rng) + 1.0, b = normal(rng) + 1.0;
    return a * a + b * b;
  };
  CusumDetector cusum(2, kAlpha);
  ChiSquareDetector c(2, kAlpha);
  for (Detector* det : std::initializer_list<Detector*>{&cusum, &c}) {
    const AlarmNullModel null = alarm_null_model(*det, kAlpha, 0, 0);
    std::uint64_t detected = 0;
    for (std::uint64_t r = 0; r < kReps; ++r) {
      std::vector<std::uint64_t> pos;
      for (std::uint64_t j = 0; j < kN; ++j) {
        const double z = shifted_z();
        const bool alarm = det == &cusum ? cusum.update(z) : c.update(z);
        if (alarm) pos.push_back(j);
      }
      detected += sequential_binomial_test(pos, kN, null.rate, null.test_confidence).detected;
    }
    EXPECT_GE(detected, kReps * 99 / 100) << det->name();
  }
}

TEST(DetectionVerdict, NullModels) {
  AuthFailureDetector auth;
  const auto a = alarm_null_model(auth, 0.01, 0, 0);
  EXPECT_TRUE(a.usable);
  EXPECT_EQ(a.rate, 0.0);
  ArrivalDetector arrival(0.05);
  EXPECT_FALSE(alarm_null_model(arrival, 0.01, 0, 0).usable);  // nothing to measure it on
  // 0 alarms in 500 samples before the attack: the one-sided 99.5 % Clopper–Pearson bound
  // 1 − 0.005^(1/500), and the test at 99.5 % so both errors together stay ≤ 1 %.
  const auto f = alarm_null_model(arrival, 0.01, 0, 500);
  EXPECT_NEAR(f.rate, 1.0 - std::pow(0.005, 1.0 / 500.0), 1e-9);
  EXPECT_DOUBLE_EQ(f.test_confidence, 0.995);
  ChiSquareDetector c(2, 0.01);
  EXPECT_EQ(alarm_null_model(c, 0.01, 7, 10).rate, 0.01);  // calibrated: α, whatever came before
  EXPECT_EQ(alarm_null_model(c, 0.01, 7, 10).stride, 1u);
}

TEST(Wilson, MatchesTheScoreEquation) {
  // The interval's ends are the two roots p of (p̂ − p)² = z² p (1 − p) / n, solved here by
  // bisection on each side of p̂.
  const double z = boost::math::quantile(boost::math::normal(), 0.975);
  for (const auto& [x, n] : {std::pair{95ULL, 100ULL}, std::pair{20ULL, 20ULL},
                             std::pair{0ULL, 20ULL}, std::pair{13ULL, 20ULL}}) {
    const double ph = static_cast<double>(x) / static_cast<double>(n);
    const double trials = static_cast<double>(n);  // Clang 14 cannot capture a binding
    auto g = [&](double p) { return (ph - p) * (ph - p) - z * z * p * (1 - p) / trials; };
    auto root = [&](double a, double b) {  // g(a) and g(b) of opposite signs (or zero)
      for (int i = 0; i < 200; ++i) {
        const double m = 0.5 * (a + b);
        ((g(a) > 0) == (g(m) > 0) ? a : b) = m;
      }
      return 0.5 * (a + b);
    };
    const auto [lo, hi] = wilson_interval(x, n, 0.95);
    EXPECT_NEAR(lo, x == 0 ? 0.0 : root(0.0, ph), 1e-9) << x << "/" << n;
    EXPECT_NEAR(hi, x == n ? 1.0 : root(ph, 1.0), 1e-9) << x << "/" << n;
  }
}

TEST(MeanInterval, MatchesTheTableAndCoversTheMeanAsOften) {
  // Student's t table: t(0.975; 4) = 2.7764, so for 1..5 the half-width is
  // 2.7764 · √2.5 / √5.
  const MeanInterval m = mean_interval({1.0, 2.0, 3.0, 4.0, 5.0});
  EXPECT_EQ(m.n, 5U);
  EXPECT_DOUBLE_EQ(m.mean, 3.0);
  EXPECT_NEAR(m.half, 2.7764451051977987 * std::sqrt(2.5 / 5.0), 1e-12);
  EXPECT_TRUE(std::isnan(mean_interval({7.0}).half));
  EXPECT_TRUE(std::isnan(mean_interval({}).mean));
  // Coverage by Monte Carlo: 20000 samples of 5 normal values; the interval holds the true
  // mean in 95 % of them. 99.9 % binomial band: ±3.29 √(0.95 · 0.05 / 20000) = ±0.0051.
  std::mt19937_64 rng(20261215);
  std::normal_distribution<double> normal(1.5, 2.0);
  int covered = 0;
  constexpr int kTrials = 20000;
  for (int t = 0; t < kTrials; ++t) {
    std::vector<double> v(5);
    for (double& x : v) x = normal(rng);
    const MeanInterval s = mean_interval(v, 0.95);
    covered += std::abs(s.mean - 1.5) <= s.half ? 1 : 0;
  }
  EXPECT_NEAR(covered / static_cast<double>(kTrials), 0.95, 0.0051);
}

namespace {

// The cart-pole bias scenario (Ts = 0.01 s, attack window [5 s, 10 s) = samples
// [500, 1000), detectors chi2, cusum, window_chi2 with W = 10), scored from alarm
// patterns written here instead of a run.
struct ScoredPattern {
  Scenario scenario =
      load_scenario_file(std::string(NCS_SOURCE_DIR) + "/scenarios/attacks/cart_pole_bias.toml");
  SystemDesign design = design_system(scenario);
  RunEvaluator::Result score(const std::function<std::vector<bool>(std::uint64_t)>& alarms) {
    RunEvaluator eval(scenario, design, {"chi2", "cusum", "window_chi2"});
    for (std::uint64_t k = 0; k < 1500; ++k) eval.on_alarms(k, alarms(k));
    return eval.finish();
  }
};

const RunEvaluator::Result::DetectorResult& find(const RunEvaluator::Result& r,
                                                 const std::string& name) {
  for (const auto& d : r.detectors)
    if (d.name == name) return d;
  throw std::runtime_error("no detector " + name);
}

}  // namespace

TEST(DetectionVerdict, TheEvaluatorCountsTheWindowAndTimesTheDecisiveAlarm) {
  ScoredPattern p;
  ASSERT_EQ(p.scenario.attack_window(), (std::pair<std::uint64_t, std::uint64_t>{500, 1000}));
  const auto r = p.score([](std::uint64_t k) {
    const bool burst = k >= 500 && k < 505;                  // chi2: five alarms at the start
    const bool sustained = k >= 600 && k < 700;              // window_chi2: a second of alarms
    const bool outside = k == 100 || k == 200 || k == 1200;  // cusum: only outside the window
    return std::vector<bool>{burst, outside, sustained};
  });
  const auto& chi2 = find(r, "chi2");
  ASSERT_TRUE(chi2.verdict.detected);
  EXPECT_EQ(chi2.verdict.counted_samples, 500u);
  EXPECT_EQ(chi2.verdict.counted_alarms, 5u);
  EXPECT_DOUBLE_EQ(chi2.verdict.expected_alarms, 5.0);
  // The delay is that of the alarm at which the same test on the same positions decided.
  const auto direct = sequential_binomial_test({0, 1, 2, 3, 4}, 500, 0.01, kConfidence);
  EXPECT_NEAR(*chi2.detection_delay_s, 0.01 * static_cast<double>(*direct.decided_at), 1e-9);
  const auto& window = find(r, "window_chi2");
  ASSERT_TRUE(window.verdict.detected);
  EXPECT_EQ(window.null_model.stride, 10u);
  EXPECT_EQ(window.verdict.counted_samples, 50u);  // every 10th of 500
  EXPECT_EQ(window.verdict.counted_alarms, 10u);   // samples 600, 610, …, 690
  // Decided at a counted sample, i.e. a whole number of windows after 6 s.
  const double after = *window.detection_delay_s - 1.0;
  EXPECT_GE(after, -1e-9);
  EXPECT_NEAR(after / 0.1, std::round(after / 0.1), 1e-6);
  const auto& cusum = find(r, "cusum");
  EXPECT_FALSE(cusum.verdict.detected);
  EXPECT_FALSE(cusum.detection_delay_s.has_value());
  EXPECT_EQ(cusum.alarms, 3u);  // the false alarms, outside the window
  // The scenario claims chi2 and cusum: the failure names cusum and its evidence.
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_NE(r.failures.front().find("cusum did not detect"), std::string::npos);
  EXPECT_NE(r.failures.front().find("p = 1"), std::string::npos);
  // summary.json carries the evidence.
  const auto j = RunEvaluator::to_json(r);
  EXPECT_EQ(j["detectors"]["window_chi2"]["detection"]["stride"], 10);
  EXPECT_EQ(j["detectors"]["chi2"]["detection"]["confidence"], kConfidence);
  EXPECT_LE(j["detectors"]["chi2"]["detection"]["p_value"].get<double>(), 0.01);
}

TEST(DetectionVerdict, OneAlarmInTheWindowIsNotADetection) {
  // The old verdict's case: a single alarm in 500 samples, which α = 0.01 explains.
  ScoredPattern p;
  const auto r = p.score([](std::uint64_t k) {
    const bool one = k == 700;
    return std::vector<bool>{one, one, one};
  });
  for (const auto& d : r.detectors) {
    EXPECT_FALSE(d.verdict.detected) << d.name;
    EXPECT_GT(d.verdict.p_value, 0.01) << d.name;
  }
}
