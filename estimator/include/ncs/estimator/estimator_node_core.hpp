// What the estimator node does with each event, whatever carries it: the Estimator and its
// monitor behind the sensor link, the estimate it sends and the residual report it
// publishes. `ncs sim` and ncs-estimator both run this; only their outputs differ.
// Times are plant time [ns since t0].
#pragma once

#include <optional>

#include "ncs/core/counters.hpp"
#include "ncs/core/samples.hpp"
#include "ncs/estimator/estimator.hpp"

namespace ncs {

class EstimatorNodeCore {
 public:
  /// Where the node's messages go: a transport in ncs-estimator, a virtual link in ncs sim.
  class Outputs {
   public:
    virtual ~Outputs() = default;
    virtual void send_estimate(const EstimateSample& estimate, std::int64_t now_ns) = 0;
    virtual void publish_residual(const ResidualReport& report, std::int64_t now_ns) = 0;
    /// Every filter step, measured or bridged, for scoring only. Optional: a node whose
    /// transport has no channel for it drops it (the run then reports no such metrics).
    virtual void publish_filter_step(const FilterStep& /*step*/, std::int64_t /*now_ns*/) {}
  };

  EstimatorNodeCore(const Scenario& scenario, const SystemDesign& design, Outputs& outputs);

  /// A sensor sample arrived: estimate, then report the residual and the filter's steps.
  void on_sensor(const SensorSample& sample, std::int64_t now_ns);
  /// A command as the controller sent it (before any attacker on the actuation link).
  void on_command(const ActuationSample& command, std::int64_t now_ns);
  /// The period's clock at t_k + Ts/2 (k ≥ 1): the network-level detectors see silence, and a
  /// sample k − 1 that never came gets its alarm report without a residual.
  void on_tick(std::int64_t now_ns);
  /// When tick k (k ≥ 1) is due, plant time [ns]: t_k + Ts/2, off the plant's sample grid
  /// so this process never wakes with the plant's sample. ncs sim and ncs-estimator both
  /// schedule by it.
  std::int64_t tick_ns(std::uint64_t k) const {
    return static_cast<std::int64_t>(k) * period_ns_ + period_ns_ / 2;
  }
  /// A sensor sample failed authentication on its way here.
  void on_auth_failure() { estimator_.on_auth_failure(); }
  /// The sensor link's transport missed its deadline (DDS deadline QoS).
  void on_deadline_missed() { estimator_.on_deadline_missed(); }

  const Estimator& estimator() const { return estimator_; }
  /// accepted, missing, stale, duplicate, malformed, and samples_future / commands_future:
  /// indices ahead of this node's clock, refused before they reach the filter.
  CounterList counters() const;

 private:
  void report(const SampleHeader& h, const Innovation* innovation, std::int64_t now_ns);

  Estimator estimator_;
  Outputs& outputs_;
  std::int64_t period_ns_;
  std::optional<std::uint64_t> last_accepted_;
  std::uint64_t samples_future_ = 0, commands_future_ = 0;
  // Reused per sample, so the loop allocates nothing once they are sized.
  EstimateSample estimate_;
  ResidualReport report_;
  Vector spare_r_;  // report_.r's buffer while a report has no innovation
  FilterStep step_;
};

}  // namespace ncs
