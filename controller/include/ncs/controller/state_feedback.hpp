// The controller process's logic: certainty-equivalent state feedback on the estimate,
// u = u⁰ + Nu r − K (x̂ − x⁰ − Nx r), with set-point feedforward, the private watermark
// excitation e_k added to every command, and the scenario's reaction to monitor alarms.
#pragma once

#include <optional>

#include "ncs/core/system_design.hpp"
#include "ncs/core/watermark.hpp"

namespace ncs {

struct Command {
  SampleHeader header;  ///< header of the estimate (so of the sensor sample) it answers
  Vector u;             ///< commanded input, absolute units of the model
};

class StateFeedbackController {
 public:
  StateFeedbackController(const Scenario& scenario, const SystemDesign& design);

  /// The command for an estimate x̂_{k|k} (absolute): feedback, or the alarm reaction when
  /// an alarm is active (the estimate's kFlagAlarm, or on_alarm()), plus e_k. Saturation
  /// is the plant's job.
  const Command& on_estimate(const SampleHeader& h, const Vector& x_hat);
  /// An alarm report from the monitor's alarm channel for the sample at t_ns (plant time
  /// [ns], the clock of SampleHeader::t_ns): active = any detector in alarm.
  void on_alarm(bool active, std::int64_t t_ns);
  /// The command the reaction dictates at h without a new estimate (e.g. when the alarm
  /// comes while the sensor link is down): hold or safe input plus e_k; with "ignore" or
  /// no alarm active, the last command again.
  const Command& react(const SampleHeader& h);

  /// True when the alarm reaction is in force at plant time t_ns.
  bool reacting(std::int64_t t_ns) const;
  AlarmReaction reaction() const { return reaction_; }
  const WatermarkGenerator& watermark() const { return watermark_; }

 private:
  void finish(const SampleHeader& h);  // adds e_k and stamps the header

  Matrix K_;
  Vector x_target_, u_ff_;  ///< x⁰ + Nx r and u⁰ + Nu r, absolute
  Vector safe_u_;           ///< the plant's safe input, absolute
  AlarmReaction reaction_;
  std::int64_t hold_ns_;
  WatermarkGenerator watermark_;
  bool channel_alarm_ = false;                 // the latest on_alarm() report
  std::optional<std::int64_t> last_alarm_ns_;  // plant time of the latest alarm seen
  Vector u_normal_;  ///< the last feedback command issued outside an alarm (no e)
  Vector dx_, e_;
  Command cmd_;
};

/// The increase of the per-sample cost E[Δxᵀ Q Δx + Δuᵀ R Δu] (deviations from the
/// target) that the watermark e_k ~ N(0, σ² I) causes in the loop u = −K x̂ + e, in the
/// LQG setting: the estimator knows e, so the estimation error does not depend on it, and
/// the e-driven part of the state obeys δx_{k+1} = (A − BK) δx_k + B e_k. With
/// X = F X Fᵀ + σ² B Bᵀ, F = A − BK, the increase is tr(Q X) + tr(R K X Kᵀ) + σ² tr(R)
/// (for the LQR gain of the same Q, R this equals Mo & Sinopoli's σ² tr(R + Bᵀ P B)).
/// With the design's known loop delay d·Ts + τ the same on the delayed plant's augmented
/// state, charging the input as applied over each period (the scorer's ū). Assumes a
/// command every sample. Input units squared times the weights; +inf when the delayed
/// loop is unstable.
double watermark_cost_increase(const SystemDesign& design, const Matrix& Q, const Matrix& R,
                               double sigma);

}  // namespace ncs
