// What the plant node does, whatever carries its messages: samples k = 0..N at
// t_k = k·Ts, and applies each command as it arrives. `ncs sim` and ncs-plant both run
// this. Times are plant time [ns since t0].
#pragma once

#include "ncs/core/counters.hpp"
#include "ncs/core/samples.hpp"
#include "ncs/plant/plant_simulator.hpp"

namespace ncs {

class PlantNodeCore {
 public:
  class Outputs {
   public:
    virtual ~Outputs() = default;
    virtual void send_sensor(const SensorSample& sample, std::int64_t now_ns) = 0;
    /// Ground truth for scoring only (the estimator never reads it).
    virtual void publish_truth(const TruthSample& truth, std::int64_t now_ns) = 0;
  };

  PlantNodeCore(const Scenario& scenario, std::uint64_t seed, Outputs& outputs);

  /// Takes the next sample: integrates to its instant, measures, sends.
  void take_sample();
  /// Samples 0..N are taken (sample N closes the interval of sample N − 1).
  bool done() const { return samples_ > last_sample_; }
  std::int64_t next_sample_ns() const {
    return static_cast<std::int64_t>(samples_) * sim_.period_ns();
  }
  /// A command arrives at now_ns: integrate up to then (never past the next sample
  /// instant, whose deadline may simply not have been served yet) and apply it. True when
  /// it was applied (not stale, early, from the future or malformed).
  bool on_actuation(const ActuationSample& command, std::int64_t now_ns);
  /// A command failed authentication: flagged on the next sample (kFlagAuthFailure), the
  /// way the estimator's network-level detector hears of an attack it cannot see.
  void on_auth_failure() { auth_failure_pending_ = true; }

  const PlantSimulator& simulator() const { return sim_; }
  /// samples, commands_applied, commands_stale, commands_malformed, safe_input.
  CounterList counters() const;

 private:
  PlantSimulator sim_;
  Outputs& outputs_;
  std::uint64_t last_sample_;
  std::uint64_t samples_ = 0, early_commands_ = 0, future_commands_ = 0;
  bool auth_failure_pending_ = false;
  bool report_input_at_sample_;  ///< u_applied = the input at t_k (a known delay inside a period),
                                 ///< else the average
  // The messages of each sample, assigned in place: their vectors keep their buffers.
  SensorSample sensor_msg_;
  TruthSample truth_msg_;
};

}  // namespace ncs
