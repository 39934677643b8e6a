#include "ncs/controller/controller_node.hpp"

#include <cmath>
#include <ncs/residual_t.hpp>

#include "ncs/transport/protocol.hpp"

namespace ncs {

ControllerNode::ControllerNode(const transport::NodeContext& c)
    : s_(c.scenario),
      bus_(c.bus),
      controller_(c.scenario, c.design),
      node_(transport::kController, c.loop, c.bus),
      estimate_channel_(transport::open_sample_channel(
          c.scenario.links.estimate, transport::SampleKind::kEstimate, c.channels())),
      actuation_channel_(transport::open_sample_channel(
          c.scenario.links.actuation, transport::SampleKind::kActuation, c.channels(),
          transport::sender_channel(c.scenario, c.scenario.links.actuation))),
      actuation_(*actuation_channel_, c.loop, c.scenario.links.actuation, c.seed) {
  estimate_channel_->subscribe([this](const transport::WireSample& m) { on_estimate(m); });
  // The monitor's alarms, on their own channel: the reaction must not wait for an
  // estimate that a cut sensor link will never bring.
  bus_.subscribe<ncs::residual_t>(
      transport::kResidualChannel,
      [this](const ncs::residual_t& m, const lcm::ReceiveBuffer&) { on_residual(m); });
  node_.counters([this] {
    transport::Counters out{{"estimates", static_cast<std::int64_t>(estimates_)},
                            {"malformed", static_cast<std::int64_t>(estimate_channel_->rejected())},
                            {"outside_run", static_cast<std::int64_t>(outside_run_)},
                            {"decode_failures", transport::decode_failures(bus_)}};
    actuation_.append_counters(out);
    estimate_channel_->append_counters("rx.estimate.", out);  // the receiving end's own counts
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void ControllerNode::on_estimate(const transport::WireSample& msg) {
  if (!node_.running()) {
    ++outside_run_;  // before START or after STOP: not part of this run
    return;
  }
  ++estimates_;
  const Command& cmd = controller_.on_estimate(msg.header, msg.a);
  const std::int64_t now = transport::monotonic_ns();
  actuation_.send({cmd.header, cmd.u, Vector(), now}, now);
}

void ControllerNode::on_residual(const ncs::residual_t& msg) {
  if (!node_.running()) return;
  bool any = false;
  for (const bool a : msg.alarm) any = any || a;
  controller_.on_alarm(any, msg.t_ns);
  // A residual without an innovation is the monitor's tick for a sample that never came:
  // no estimate will answer it, so the reaction sends its own command.
  if (!any || !std::isnan(msg.z) ||
      controller_.reaction() == StateFeedbackController::AlarmReaction::kIgnore)
    return;
  SampleHeader h;
  h.k = static_cast<std::uint64_t>(msg.k);
  h.t_ns = msg.t_ns;
  const Command& cmd = controller_.react(h);
  const std::int64_t now = transport::monotonic_ns();
  actuation_.send({cmd.header, cmd.u, Vector(), now}, now);
}

}  // namespace ncs
