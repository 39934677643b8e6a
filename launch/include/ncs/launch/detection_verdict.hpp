// Detection verdicts chance cannot pass: a detector has detected an attack when the alarms
// it raised inside the attack window are more than its false-alarm model explains at a
// stated confidence. "At least one alarm in the window" is not such a verdict: chance
// gives it with probability 1 − (1 − α)^N (95 % at α = 0.01 over 300 samples).
//
// The test (sequential_binomial_test) is a one-sided binomial test on the window's alarm
// indicators X_1..X_N, i.i.d. Bernoulli(p0) under the null, that looks at every prefix:
//   p_n = P(Bin(n, p0) ≥ S_n), S_n = X_1 + … + X_n (the fixed-sample p-value of [1, n]),
//   m   = min_n p_n                (the strongest evidence anywhere in the window),
//   p-value = P_H0(min_n p'_n ≤ m) (exact, by dynamic programming over the N looks).
// Rejecting when the p-value ≤ 1 − confidence keeps the false-positive rate of the whole
// window at 1 − confidence although every prefix is looked at. The detection time is the
// first n at which the prefix already rejects: P_H0(min_{n' ≤ N} p'_{n'} ≤ min_{j ≤ n} p_j)
// ≤ 1 − confidence (the same N looks, the evidence seen up to n). It is always an alarm —
// the one with which the evidence became sufficient — so a strong attack is detected
// after a few alarms, not after the count a test of the whole window would need.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ncs {

class Detector;

/// The confidence of every detection verdict unless a caller asks for another.
inline constexpr double kDetectionConfidence = 0.99;

/// How a detector's alarms behave without an attack: which samples of the window are
/// counted, and their per-sample alarm probability.
struct AlarmNullModel {
  /// Per-sample false-alarm probability p0 of the counted samples (0: impossible).
  double rate = 0.0;
  /// Count every stride-th monitored sample of the window, from its first: alarms this
  /// far apart are independent under H0 (1: every sample).
  std::uint64_t stride = 1;
  /// The test runs at this confidence (below the verdict's when part of the error budget
  /// went into estimating `rate`).
  double test_confidence = kDetectionConfidence;
  /// False when the detector has no false-alarm model here (no verdict can be reached).
  bool usable = true;
  std::string description;  ///< one line: what the null is and why (summary.json "null")
};

/// The null model of `detector` at the scenario's α. Fixed-limit detectors (not
/// α-calibrated) take their rate from the same run's samples before the attack:
/// `pre_alarms` alarms in `pre_samples`.
AlarmNullModel alarm_null_model(const Detector& detector, double alpha, std::uint64_t pre_alarms,
                                std::uint64_t pre_samples,
                                double confidence = kDetectionConfidence);

/// Result of one window's test.
struct DetectionVerdict {
  bool detected = false;
  double confidence = kDetectionConfidence;
  std::uint64_t counted_samples = 0;  ///< N: the counted samples of the window
  std::uint64_t counted_alarms = 0;   ///< S_N
  double expected_alarms = 0.0;       ///< N p0: the count the null explains on average
  double p_value = 1.0;               ///< the sequential p-value above
  /// 0-based index (among the counted samples) of the alarm at which the prefix rejected.
  std::optional<std::uint64_t> decided_at;
};

/// The sequential one-sided binomial test of the header comment. `alarm_positions`: the
/// 0-based indices of the alarms among the n counted samples, strictly increasing, each
/// < n. Throws std::invalid_argument on a bad rate, confidence or position.
DetectionVerdict sequential_binomial_test(const std::vector<std::uint64_t>& alarm_positions,
                                          std::uint64_t n, double rate, double confidence);

/// P_H0(min over n ≤ N of P(Bin(n, p0) ≥ S_n) ≤ level) for i.i.d. Bernoulli(p0) samples:
/// the probability that some prefix of N samples is at least as extreme as `level`.
double prefix_crossing_probability(std::uint64_t n, double rate, double level);

/// Wilson score interval [lo, hi] for a proportion of `successes` in `trials` at
/// `confidence` (two-sided); [0, 1] when trials is 0.
std::pair<double, double> wilson_interval(std::uint64_t successes, std::uint64_t trials,
                                          double confidence = 0.95);

/// A sample mean with the half-width of its two-sided Student-t interval at `confidence`
/// (half is NaN below two values).
struct MeanInterval {
  double mean = 0.0, half = 0.0;
  std::size_t n = 0;
};
MeanInterval mean_interval(const std::vector<double>& values, double confidence = 0.95);

}  // namespace ncs
