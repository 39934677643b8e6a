// The estimator process's logic: event-driven state estimation with a residual monitor.
// Samples arrive with their header; gaps mean lost samples (time update only), older or
// repeated samples are discarded and counted.
#pragma once

#include <array>
#include <optional>

#include "ncs/core/samples.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/core/watermark.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

/// What the estimator emits for each sample it accepts.
struct EstimateUpdate {
  SampleHeader header;
  const Vector* x_hat = nullptr;           ///< x̂_{k|k}, absolute units; valid until the next call
  const Innovation* innovation = nullptr;  ///< valid until the next call
  bool alarm = false;                      ///< any detector in alarm at this sample
  std::uint64_t missed_before = 0;         ///< samples lost between the previous one and this
  /// The filter's steps this call made: one per bridged sample (missed_before of them,
  /// oldest first; of a gap longer than Estimator::kMaxRecordedSteps − 1 only its last
  /// ones), then this sample's; t_ns is left 0. Valid until the next call.
  const FilterStep* steps = nullptr;
  std::size_t step_count = 0;
};

struct EstimatorCounters {
  std::uint64_t accepted = 0;
  std::uint64_t missing = 0;    ///< gaps in k: time update only
  std::uint64_t stale = 0;      ///< older than the newest accepted: discarded
  std::uint64_t duplicate = 0;  ///< same k again: discarded
  std::uint64_t malformed = 0;  ///< wrong sizes or non-finite values: discarded
  /// Bridged samples of a long gap whose filter step was not reported (all but the last
  /// Estimator::kMaxRecordedSteps − 1): counted in `missing` too.
  std::uint64_t unrecorded_steps = 0;
};

class Estimator {
 public:
  /// At most this many filter steps per measurement. A DoS of any length is one gap, and
  /// each step kept would be storage and, in ncs run, a message to the launcher: both grew
  /// with the attack. In ncs run a longer burst would overflow the launcher's LCM queue
  /// (4096), uncounted; the recorder keeps rows for this many late steps
  /// (RunRecorder::window_for).
  static constexpr std::uint64_t kMaxRecordedSteps = 4096;

  Estimator(const Scenario& scenario, const SystemDesign& design);

  /// A measurement y_k (absolute) with the input the plant reports in effect at t_k (the
  /// last command it applied; the previous sample's report is the one before), received
  /// at arrival_ns (when it reached the estimator [ns]; any monotonic clock, the same one
  /// on_tick() uses: in ncs sim the delivery time).
  /// Returns nothing when the sample is discarded.
  std::optional<EstimateUpdate> on_measurement(const SampleHeader& h, const Vector& y,
                                               const Vector& u_applied, std::int64_t arrival_ns);
  /// The controller's command for sample k (absolute): used for the prediction when the
  /// scenario says "commanded", and to bridge lost samples.
  void on_command(std::uint64_t k, const Vector& u);
  /// Time passes (now_ns in the arrival clock): lets the network detectors see silence,
  /// e.g. a DoS. Call it once per sample period; true when a detector is in alarm, and
  /// monitor().alarms() then holds this tick's flags.
  bool on_tick(std::int64_t now_ns);
  /// The transport rejected a sensor frame that failed authentication (counted by the
  /// "auth" detector, which alarms at the next sample or tick).
  void on_auth_failure();
  /// The sensor link's transport missed its deadline (DDS deadline QoS): fed to the
  /// network-level arrival detector.
  void on_deadline_missed();

  const LinearObserver& observer() const { return observer_; }
  const ResidualMonitor& monitor() const { return monitor_; }
  const EstimatorCounters& counters() const { return counters_; }

 private:
  /// The newest command the estimator heard for sample k or earlier (the plant holds its
  /// last command), the operating input when none.
  const Vector& command_for(std::uint64_t k) const;
  /// The input in effect at t_j as far as the estimator knows: the plant's report of j
  /// (`report`, or the one kept from the previous sample) when the scenario says
  /// "applied", else the newest command that can have landed by then, with the known delay
  /// of whole periods: the command for j − 1 − d.
  const Vector& input_at(std::uint64_t j, const Vector* report) const;
  /// Time update into sample k (k ≥ 1): the inputs in effect at t_k and at t_{k−1} acted
  /// over the period, through Γ₀ and Γ₁.
  void predict_into(std::uint64_t k, const Vector* report);
  /// Records the observer's step at k into the next slot of steps_ (slots are reused).
  void record_step(std::uint64_t k, bool measured);

  OperatingPoint op_;
  bool use_applied_;
  bool hold_across_losses_;  ///< the plant holds its last command (else applies u⁰)
  LinearObserver observer_;
  ResidualMonitor monitor_;
  WatermarkGenerator watermark_;
  std::uint64_t delay_periods_;  ///< whole periods of the known loop delay, d
  Matrix CG0_, CG1_;  ///< one-step response of y to the period's two inputs, C Γ₀ and C Γ₁ (p×m)
  Vector report_u_;  ///< sample last_k_'s u_applied report
  Vector excitation_, excitation_before_, watermark_response_, u_end_dev_;
  EstimatorCounters counters_;
  std::optional<std::uint64_t> last_k_;
  static constexpr std::size_t kCommandHistory = 256;
  static_assert(static_cast<std::int64_t>(kCommandHistory) > kMaxKnownDelayPeriods + 2,
                "the delayed commands must fit in the history");
  std::array<Vector, kCommandHistory> commands_;
  std::array<std::uint64_t, kCommandHistory> command_k_{};
  Vector y_dev_, u_dev_, x_hat_;
  // Grows to the longest gap seen (at most kMaxRecordedSteps), then only reused.
  std::vector<FilterStep> steps_;
  std::size_t steps_used_ = 0;
};

}  // namespace ncs
