// The detector interface of the residual monitor: what one sample shows a detector and
// what every detector answers. The detectors are in detectors.hpp, one source file each
// under estimator/src/detectors/, registered by name in detector_registry().
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "ncs/core/detector_kinds.hpp"
#include "ncs/estimator/observer.hpp"

namespace ncs {

/// Everything a detector may look at for one accepted sample.
struct MonitorSample {
  const Innovation* innovation = nullptr;  ///< r_k, S_k, z_k, p (always set by the estimator)
  /// h_k = C B e_{k−1}: the residual's response to the watermark excitation if the
  /// measurement ignored it (see WatermarkDetector); nullptr when there is no watermark.
  const Vector* watermark_response = nullptr;
  std::uint64_t k = 0;          ///< sample index
  std::int64_t arrival_ns = 0;  ///< when the sample reached the estimator [ns], any monotonic clock
  std::uint64_t missed_before = 0;  ///< samples lost between the previous accepted one and this
};

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
  /// One accepted sample; returns true when the detector is in alarm at it.
  virtual bool update(const MonitorSample& sample) = 0;
  /// Time passes without a sample (now_ns in the clock of MonitorSample::arrival_ns);
  /// returns true when in alarm. Only the network detectors react.
  virtual bool on_tick(std::int64_t /*now_ns*/) { return false; }
  /// A sample was discarded as stale or duplicate.
  virtual void on_discarded() {}
  /// The transport rejected a frame that failed authentication.
  virtual void on_auth_failure() {}
  /// The transport's deadline QoS saw a sample period pass without a sample (DDS).
  virtual void on_deadline_missed() {}

  /// The monitored statistic after the last update (compared with threshold()).
  virtual double statistic() const = 0;
  virtual double threshold() const = 0;
  /// True when the alarm is statistic() < threshold() (the watermark test), not >.
  virtual bool alarms_below() const { return false; }
  /// True when the threshold comes from α (see the header comment); false for fixed limits.
  virtual bool alpha_calibrated() const { return true; }
  /// True when the detector cannot alarm without an attack (auth: a genuine sender never
  /// fails), so a single alarm is evidence.
  virtual bool alarms_only_under_attack() const { return false; }
  /// Alarms more than this many samples apart are independent under H0 (1: each sample's
  /// alarm is independent of the others; cusum/mewma alarms are a renewal process, also 1).
  virtual int alarm_memory() const { return 1; }
  /// Var(false-alarm count) / (n α (1 − α)) for long nominal runs: 1 for independent
  /// alarms (chi2; cusum and mewma, whose near-geometric run lengths make it ≈ 1), > 1
  /// for the windowed detectors whose alarms cluster. Widen a binomial interval by its
  /// square root (false_alarm_rate_interval()).
  virtual double alarm_dispersion() const { return 1.0; }
  virtual void reset() = 0;
  /// An independent copy with the same state: lets an attacker that knows the detector
  /// try a sample on the copy ("would this alarm?") without touching the original.
  virtual std::unique_ptr<Detector> clone() const = 0;
  /// Samples skipped because their residual could not be used (non-finite, or S_k not
  /// positive definite): counted, never silently folded into the statistic.
  std::uint64_t unusable() const { return unusable_; }

 protected:
  std::uint64_t unusable_ = 0;
};

/// Two-sided interval for a detector's false-alarm rate over n monitored samples at
/// `confidence` (normal approximation with the detector's alarm_dispersion()).
std::pair<double, double> false_alarm_rate_interval(const Detector& detector, std::uint64_t n,
                                                    double alpha, double confidence);
}  // namespace ncs
