#include "ncs/controller/controller_node.hpp"

#include "ncs/transport/protocol.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

ControllerNode::ControllerNode(const transport::NodeContext& c)
    : scenario_(c.scenario),
      bus_(c.bus),
      core_(c.scenario, c.design, *this),
      node_(transport::kController, c.loop, c.bus, c.clock, c.design_from_launcher),
      estimate_channel_(transport::open_sample_channel(
          c.scenario.links.estimate, transport::SampleKind::kEstimate, c.channels())),
      actuation_channel_(transport::open_sample_channel(
          c.scenario.links.actuation, transport::SampleKind::kActuation, c.channels(),
          transport::sender_channel(c.scenario, c.scenario.links.actuation))),
      actuation_(*actuation_channel_, c.loop, c.scenario.links.actuation, c.seed, c.clock),
      clock_(c.clock) {
  estimate_channel_->on<EstimateSample>([this](const EstimateSample& estimate, std::int64_t) {
    if (!node_.running()) {
      ++outside_run_;  // before START or after STOP: not part of this run
      return;
    }
    core_.on_estimate(estimate, plant_time());
  });
  // The estimator's signed residuals only: the safe mode must not follow a forged alarm.
  bus_.subscribe_authenticated<ncs::residual_t>(
      transport::kResidualChannel, {transport::kEstimator},
      [this](const ncs::residual_t& m, const std::string&) { return on_residual(m); });
  node_.counters([this] {
    transport::Counters out = core_.counters();
    add_counter(out, "malformed", estimate_channel_->rejected());
    add_counter(out, "malformed_residuals", malformed_residuals_);
    add_counter(out, "outside_run", outside_run_);
    out.emplace_back("decode_failures", transport::decode_failures(bus_));
    actuation_.append_counters(out);
    estimate_channel_->append_counters("rx.estimate.", out);  // the receiving end's own counts
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

bool ControllerNode::on_residual(const ncs::residual_t& msg) {
  if (!node_.running()) return true;
  ResidualReport report;
  if (!transport::from_wire(msg, scenario_.model->p(), report)) {
    ++malformed_residuals_;
    return false;
  }
  core_.on_residual(report, plant_time());
  return true;
}

void ControllerNode::send_command(const ActuationSample& command, std::int64_t /*now_ns*/) {
  const std::int64_t now = transport::monotonic_ns();
  actuation_.send(command, now);
}

}  // namespace ncs
