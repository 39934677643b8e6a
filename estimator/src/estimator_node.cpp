#include "ncs/estimator/estimator_node.hpp"

#include "ncs/transport/protocol.hpp"

namespace ncs {

EstimatorNode::EstimatorNode(const transport::NodeContext& c)
    : s_(c.scenario),
      bus_(c.bus),
      estimator_(c.scenario, c.design),
      node_(transport::kEstimator, c.loop, c.bus),
      estimate_(c.bus, c.loop, c.scenario.links.estimate, c.seed) {
  for (const auto& d : estimator_.monitor().detectors()) {
    detectors_.push_back({d->name(), 0.0, d->threshold(), false});
  }
  bus_.subscribe<ncs::sensor_t>(
      s_.links.sensor.channel,
      [this](const ncs::sensor_t& m, const lcm::ReceiveBuffer&) { on_sensor(m); });
  // The commands the controller sends: bridge lost samples, or the "commanded" input model.
  bus_.subscribe<ncs::actuation_t>(
      s_.links.actuation.channel,
      [this](const ncs::actuation_t& m, const lcm::ReceiveBuffer&) { on_actuation(m); });
  node_.counters([this] {
    const auto& e = estimator_.counters();
    transport::Counters out{{"accepted", static_cast<std::int64_t>(e.accepted)},
                            {"missing", static_cast<std::int64_t>(e.missing)},
                            {"stale", static_cast<std::int64_t>(e.stale)},
                            {"duplicate", static_cast<std::int64_t>(e.duplicate)},
                            {"malformed", static_cast<std::int64_t>(e.malformed + malformed_)},
                            {"outside_run", static_cast<std::int64_t>(outside_run_)},
                            {"decode_failures", transport::decode_failures(bus_)}};
    estimate_.append_counters(out);
    return out;
  });
  node_.ready();
}

void EstimatorNode::on_sensor(const ncs::sensor_t& msg) {
  if (!node_.running()) {
    ++outside_run_;  // before START or after STOP: not part of this run
    return;
  }
  if (!transport::from_wire(msg, s_.model->p(), s_.model->m(), in_)) {
    ++malformed_;
    return;
  }
  const auto est = estimator_.on_measurement(in_.header, in_.a, in_.b, transport::monotonic_ns());
  if (!est) return;
  const std::int64_t now = transport::monotonic_ns();
  estimate_.send(transport::to_estimate(est->header, *est->x_hat, now), now);
  const auto& dets = estimator_.monitor().detectors();
  for (std::size_t i = 0; i < dets.size(); ++i) {
    detectors_[i].statistic = dets[i]->statistic();
    detectors_[i].alarm = estimator_.monitor().alarms()[i];
  }
  bus_.publish(transport::kResidualChannel,
               transport::to_residual(est->header, est->innovation->z, detectors_, now));
}

void EstimatorNode::on_actuation(const ncs::actuation_t& msg) {
  if (!transport::from_wire(msg, s_.model->m(), in_)) return;  // the plant counts these
  estimator_.on_command(in_.header.k, in_.a);
}

}  // namespace ncs
