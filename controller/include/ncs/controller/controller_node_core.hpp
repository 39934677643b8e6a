// What the controller node does with each event, whatever carries it: state feedback on
// each estimate, and the alarm reaction when the monitor reports a sample that never came.
// `ncs sim` and ncs-controller both run this. Times are plant time [ns since t0].
#pragma once

#include "ncs/controller/state_feedback.hpp"
#include "ncs/core/counters.hpp"
#include "ncs/core/samples.hpp"

namespace ncs {

class ControllerNodeCore {
 public:
  class Outputs {
   public:
    virtual ~Outputs() = default;
    virtual void send_command(const ActuationSample& command, std::int64_t now_ns) = 0;
  };

  ControllerNodeCore(const Scenario& scenario, const SystemDesign& design, Outputs& outputs);

  void on_estimate(const EstimateSample& estimate, std::int64_t now_ns);
  /// The monitor's report on its own channel: the reaction must not wait for an estimate
  /// that a cut sensor link will never bring.
  void on_residual(const ResidualReport& report, std::int64_t now_ns);

  const StateFeedbackController& controller() const { return controller_; }
  /// estimates, commands, reactions, estimates_future (indices ahead of this clock, refused).
  CounterList counters() const;

 private:
  StateFeedbackController controller_;
  Outputs& outputs_;
  std::int64_t period_ns_;
  std::uint64_t estimates_ = 0, commands_ = 0, reactions_ = 0, estimates_future_ = 0;
  ActuationSample command_msg_;  // assigned in place: its vector keeps its buffer
};

}  // namespace ncs
