// Scoring of a run from ground truth: control cost, estimation error, stability, alarms,
// and the check of the scenario's [expect] block.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ncs/core/impaired_link.hpp"
#include "ncs/core/latency_recorder.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/estimator/estimator.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/roc.hpp"

namespace ncs {

class RunEvaluator {
 public:
  RunEvaluator(const Scenario& scenario, const SystemDesign& design,
               std::vector<std::string> detector_names);

  /// One sample: true state x_k and the input applied over [t_k, t_{k+1}) (absolute).
  void on_truth(std::uint64_t k, const Vector& x, const Vector& u_applied);
  /// The estimate x̂_{k|k} the estimator produced for sample k (absolute).
  void on_estimate(std::uint64_t k, const Vector& x, const Vector& x_hat);
  /// The filter's step at sample k (measured or bridged) beside the true state x_k.
  void on_filter_step(std::uint64_t k, const Vector& x, const FilterStep& step);
  /// Detector alarms at sample k (one flag per detector, in the constructor's order).
  void on_alarms(std::uint64_t k, const std::vector<bool>& alarms);
  /// Each detector's statistic and threshold at sample k beside its alarm, for the ROC
  /// (roc.hpp): counted where alarm ⇔ statistic > threshold > 0, else a disagreement.
  void on_statistics(std::uint64_t k, const std::vector<double>& statistic,
                     const std::vector<double>& threshold, const std::vector<bool>& alarms);

  struct Result {
    std::uint64_t samples = 0;
    std::uint64_t unscored = 0;  ///< samples without the truth of k and k + 1 (set by RunRecorder)
    /// Messages RunRecorder refused: for a sample outside 0..N, for one already scored
    /// (late; `late_signed` of them from the plant or the estimator), and further ahead of the
    /// plant's newest truth than its window keeps.
    struct RecorderRefusals {
      std::uint64_t outside_run = 0, late = 0, late_signed = 0, ahead_of_truth = 0;
    } refused;
    bool stable = true;
    std::string unstable_reason;
    double cost = 0.0;
    Vector rms_estimation_error, max_abs_state;
    std::optional<double> diverged_at_s;  ///< when the stability verdict turned
    bool estimate_diverged = false;       ///< the filter's covariance or error ran away
    std::string estimate_diverged_reason;
    /// Set when a state, estimate or cost overflowed (NaN or ±inf): every statistic is then
    /// NaN (null in JSON), since no finite number describes such a run.
    std::string overflow_reason;
    /// Estimation at every sample k (measured or lost), from the filter's own steps.
    struct EstimationMetrics {
      std::uint64_t samples = 0;  ///< samples with a filter step and the truth
      struct Part {
        std::uint64_t samples = 0;
        Vector rms_prediction_error;               ///< per state, x_k − x̂_{k|k−1}
        Vector rms_filtered_error;                 ///< per state, x_k − x̂_{k|k}
        double mean_trace_P_prior = std::nan("");  ///< mean of tr P_{k|k−1}
      };
      Part all, first_half, second_half;  ///< halves split at N / 2
      /// second_half / first_half of each figure: about 1 while bounded, > 1 while growing.
      Vector growth_prediction_error, growth_filtered_error;
      double growth_trace_P = std::nan("");
    } estimation;
    struct DetectorResult {
      std::string name;
      std::uint64_t alarms = 0, monitored = 0;
      double false_alarm_rate = 0.0;
      std::optional<double> first_alarm_s;
      // With an attack: alarms inside its window are detections, the rest false alarms
      // (alarms and monitored then count outside the window only).
      std::uint64_t window_alarms = 0, window_monitored = 0;
      std::uint64_t pre_attack_alarms = 0, pre_attack_monitored = 0;  ///< before the start
      /// With an attack: the window's alarms tested against the detector's null model
      /// (detection_verdict.hpp); detection_delay_s is the time of the alarm with which
      /// the evidence became sufficient − the attack start (set only when detected).
      AlarmNullModel null_model;
      DetectionVerdict verdict;
      std::optional<double> detection_delay_s;
      /// statistic / threshold per sample: before the attack (every sample without one) and
      /// inside its window. A detector whose alarm is not "statistic > threshold > 0"
      /// (watermark, auth) counts disagreements instead and has no ROC.
      StatisticHistogram null_statistics, window_statistics;
      std::uint64_t threshold_disagreements = 0;
      std::uint64_t statistics_excluded = 0;  ///< samples without a statistic (not counted)
    };
    std::vector<DetectorResult> detectors;
    bool attacked = false;
    /// From the attack start on, per state: max |x − x_target| and max |x̂ − x|.
    Vector max_state_deviation, max_estimation_bias;
    /// stealthy only (else empty): the reachable bound per state (stealthy_plan.hpp) and
    /// max_state_deviation / bound. The bound is noise-free; the measured deviation is not.
    Vector reachable_bound, impact_over_bound;
    std::vector<std::string> failures;  ///< failed expectations, human-readable
    bool passed() const { return failures.empty(); }
  };
  /// Final figures with the [expect] checks applied.
  Result finish() const;

  static nlohmann::json to_json(const Result& r);

 private:
  void check_attack(Result& r) const;
  /// [lo, hi] alarm counts a calibrated detector may show in n samples at `confidence`:
  /// binomial for independent alarms, widened by the detector's alarm dispersion where its
  /// alarms cluster (windows), and [0, binomial hi] for detectors with fixed limits.
  std::pair<std::uint64_t, std::uint64_t> alarm_interval(const std::string& name, std::uint64_t n,
                                                         double confidence) const;
  /// The stability check of one true state: sets left_region_ and reason_ when it fails.
  void check_stability(std::uint64_t k, const Vector& x);
  double mahalanobis(const Matrix& inverse, const Vector& v) const;
  const Scenario& scenario_;
  Estimator probe_;  // the run's detectors as configured: their calibration facts
  Vector x_target_, u_target_;
  Matrix Q_, R_;
  double divergence_bound_ = 0.0;  // the coarse 10³ rule: no covariance, or inside an attack
  // The covariance rule: Σ_xx⁻¹, Σ_ee⁻¹ of the stationary loop, and 2·d₀ + k.
  bool covariance_rule_ = false;
  Matrix Sxx_inv_, See_inv_;
  double sigma_bound_ = 0.0, d0_ = 0.0;
  double sigma_multiple_ = 0.0;  ///< k of the covariance rule (Chebyshev's under loss)
  double trace_P_steady_ = 0.0;
  std::optional<double> diverged_at_s_;
  std::string overflow_;
  struct StepSums {
    std::uint64_t n = 0;
    Vector pred, filt;
    double trace = 0.0;
  };
  StepSums steps_[2];  // first and second half
  Vector e_, estimate_error_;
  mutable Vector weighted_;  // mahalanobis()'s product
  std::uint64_t truth_samples_ = 0, estimate_samples_ = 0;
  double cost_sum_ = 0.0;
  Vector sq_err_sum_, max_abs_;
  bool left_region_ = false;
  bool estimate_diverged_ = false;
  std::string estimate_reason_;
  std::string reason_;
  std::vector<std::string> names_;
  std::vector<std::uint64_t> alarms_, monitored_, window_alarms_, window_monitored_;
  std::vector<std::uint64_t> pre_alarms_, pre_monitored_;
  /// Per detector: the alarms inside the attack window, as (index among the window's
  /// monitored samples, time [s]).
  struct WindowAlarm {
    std::uint64_t index;
    double t_s;
  };
  std::vector<std::vector<WindowAlarm>> window_alarm_list_;
  /// The verdict on detector i's window alarms (fills null_model, verdict, delay).
  void judge_detection(std::size_t i, Result::DetectorResult& d) const;
  std::uint64_t attack_first_ = 0, attack_last_ = 0;
  Vector max_deviation_, max_bias_;
  Vector reachable_bound_;  // stealthy: the plan's bound per state
  std::vector<std::optional<double>> first_alarm_;
  std::vector<StatisticHistogram> null_statistics_, window_statistics_;
  std::vector<std::uint64_t> threshold_disagreements_, statistics_excluded_;
  Vector dx_, du_, Qdx_, Rdu_;
};

/// Latencies [ns] of one hop, summarised as percentiles in µs.
/// {"p50", "p99", "max"} in µs (nulls without samples), "exact" (false: p50 and p99 are
/// within 2^-11, LatencyRecorder::Summary) and "histogram": {"edges_us", "counts"}, 10
/// bins per decade from 1 µs to 10 s.
nlohmann::json latency_json_us(const LatencyRecorder::Summary& summary);
inline nlohmann::json summary_us(const LatencyRecorder& latency) {
  return latency_json_us(latency.summary());
}

/// summary.json's links.NAME: the link's counters and its one-way latency.
nlohmann::json link_json(const LinkCounters& counters, const LatencyRecorder& latency);

/// Two-sided binomial interval [lo, hi] for the count of Bin(n, p) at `confidence`.
std::pair<std::uint64_t, std::uint64_t> binomial_interval(std::uint64_t n, double p,
                                                          double confidence);

}  // namespace ncs
