#include "ncs/controller/controller_node.hpp"

#include "ncs/transport/protocol.hpp"

namespace ncs {

ControllerNode::ControllerNode(const transport::NodeContext& c)
    : s_(c.scenario),
      bus_(c.bus),
      controller_(c.scenario, c.design),
      node_(transport::kController, c.loop, c.bus),
      actuation_(c.bus, c.loop, c.scenario.links.actuation, c.seed) {
  bus_.subscribe<ncs::estimate_t>(
      s_.links.estimate.channel,
      [this](const ncs::estimate_t& m, const lcm::ReceiveBuffer&) { on_estimate(m); });
  node_.counters([this] {
    transport::Counters out{{"estimates", static_cast<std::int64_t>(estimates_)},
                            {"malformed", static_cast<std::int64_t>(malformed_)},
                            {"outside_run", static_cast<std::int64_t>(outside_run_)},
                            {"decode_failures", transport::decode_failures(bus_)}};
    actuation_.append_counters(out);
    return out;
  });
  node_.ready();
}

void ControllerNode::on_estimate(const ncs::estimate_t& msg) {
  if (!node_.running()) {
    ++outside_run_;  // before START or after STOP: not part of this run
    return;
  }
  if (!transport::from_wire(msg, s_.model->n(), in_)) {
    ++malformed_;
    return;
  }
  ++estimates_;
  const Command& cmd = controller_.on_estimate(in_.header, in_.a);
  const std::int64_t now = transport::monotonic_ns();
  actuation_.send(transport::to_actuation(cmd.header, cmd.u, now), now);
}

}  // namespace ncs
