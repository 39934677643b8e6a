// The typed samples that travel between the loop's nodes, in both modes: `ncs sim` hands
// them through its virtual-time links, `ncs run` through the transports. Vectors are
// absolute, in the model's units; times are plant time [ns since the run's t0].
#pragma once

#include <string>
#include <vector>

#include "ncs/core/types.hpp"

namespace ncs {

/// The plant's measurement y_k, with the input it applied last before t_k.
struct SensorSample {
  SampleHeader header;
  Vector y;
  /// The input the plant applied over [t_{k−1}, t_k): its time average, or, where a known
  /// delay ends inside a period (known_delay_splits_the_period), the input in effect at
  /// t_k, which with the previous sample's gives both inputs of the period, the switch
  /// being that delay.
  Vector u_applied;
};

/// The estimator's x̂_{k|k} (header flags carry kFlagAlarm).
struct EstimateSample {
  SampleHeader header;
  Vector x_hat;
};

/// The filter's step at sample k, for scoring only: every k the estimator steps through,
/// measured or lost (a lost sample is bridged when the next one arrives), so estimation
/// metrics exist at every sample and not only at arrivals. Absolute model units.
struct FilterStep {
  SampleHeader header;
  bool measured = false;       ///< the measurement update ran (false: time update only)
  Vector x_prior;              ///< x̂_{k|k−1}
  Vector x_post;               ///< x̂_{k|k} (= x̂_{k|k−1} when not measured)
  double trace_P_prior = 0.0;  ///< tr P_{k|k−1}, the filter's own error covariance [state units²]
};

/// The controller's command answering sample k.
struct ActuationSample {
  SampleHeader header;
  Vector u;
};

/// Ground truth at t_k, for scoring only: the true state, the input in effect over
/// [t_{k−1}, t_k) and the measurement the plant produced (before any link or attacker).
struct TruthSample {
  SampleHeader header;
  Vector x;
  Vector u_applied;
  Vector y;
};

/// One detector's state after a sample (or a tick without one).
struct DetectorReading {
  std::string name;
  double statistic = 0.0, threshold = 0.0;
  bool alarm = false;
};

/// The monitor's verdict on sample k. Without an innovation (the tick's report for a
/// sample that never came) z is NaN and r is empty.
struct ResidualReport {
  SampleHeader header;
  double z = 0.0;  ///< r_kᵀ S_k⁻¹ r_k
  Vector r;        ///< y_k − C x̂_{k|k−1}, output units
  std::vector<DetectorReading> detectors;
  bool any_alarm() const {
    for (const auto& d : detectors)
      if (d.alarm) return true;
    return false;
  }
};

/// The attacker's ground truth for one intercepted sample, for scoring only.
struct AttackEvent {
  std::uint64_t k = 0;
  bool on_sensor = true;  ///< sensor link, else actuation
  bool active = false;    ///< inside the attack window
  bool tampered = false;  ///< the values passed on differ from the genuine ones
  int action = 0;         ///< AttackVerdict::Action
  Vector delta;           ///< y' − y or u' − u as injected
};

}  // namespace ncs
