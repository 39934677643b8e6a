#include "ncs/controller/controller_node_core.hpp"

#include <cmath>

#include "ncs/core/sample_clock.hpp"

namespace ncs {

ControllerNodeCore::ControllerNodeCore(const Scenario& s, const SystemDesign& d, Outputs& outputs)
    : controller_(s, d), outputs_(outputs), period_ns_(period_ns_of(s.plant.Ts)) {}

void ControllerNodeCore::on_estimate(const EstimateSample& estimate, std::int64_t now_ns) {
  if (from_the_future(estimate.header.k, now_ns, period_ns_)) {
    ++estimates_future_;  // forged or corrupt: taken, it would make every genuine one stale
    return;
  }
  ++estimates_;
  const Command& cmd = controller_.on_estimate(estimate.header, estimate.x_hat);
  ++commands_;
  command_msg_.header = cmd.header;
  command_msg_.u = cmd.u;  // in place: the message keeps its buffer
  outputs_.send_command(command_msg_, now_ns);
}

void ControllerNodeCore::on_residual(const ResidualReport& report, std::int64_t now_ns) {
  const bool any = report.any_alarm();
  controller_.on_alarm(any, report.header.t_ns);
  // A report without an innovation is the monitor's tick for a sample that never came: no
  // estimate will answer it, so the reaction sends its own command.
  if (!any || !std::isnan(report.z) || controller_.reaction() == AlarmReaction::kIgnore) return;
  SampleHeader h;
  h.k = report.header.k;
  h.t_ns = report.header.t_ns;
  const Command& cmd = controller_.react(h);
  ++commands_;
  ++reactions_;
  command_msg_.header = cmd.header;
  command_msg_.u = cmd.u;  // in place, as on_estimate sends
  outputs_.send_command(command_msg_, now_ns);
}

CounterList ControllerNodeCore::counters() const {
  CounterList out;
  add_counter(out, "estimates", estimates_);
  add_counter(out, "commands", commands_);
  add_counter(out, "reactions", reactions_);
  add_counter(out, "estimates_future", estimates_future_);
  return out;
}

}  // namespace ncs
