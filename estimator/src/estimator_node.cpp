#include "ncs/estimator/estimator_node.hpp"

#include "ncs/transport/protocol.hpp"

namespace ncs {

EstimatorNode::EstimatorNode(const transport::NodeContext& c)
    : s_(c.scenario),
      bus_(c.bus),
      estimator_(c.scenario, c.design),
      node_(transport::kEstimator, c.loop, c.bus),
      sensor_channel_(transport::open_sample_channel(
          c.scenario.links.sensor, transport::SampleKind::kSensor, c.channels())),
      estimate_channel_(transport::open_sample_channel(
          c.scenario.links.estimate, transport::SampleKind::kEstimate, c.channels())),
      // The commands as the controller sent them (before any attacker on the link).
      actuation_channel_(transport::open_sample_channel(
          c.scenario.links.actuation, transport::SampleKind::kActuation, c.channels(),
          transport::sender_channel(c.scenario, c.scenario.links.actuation))),
      estimate_(*estimate_channel_, c.loop, c.scenario.links.estimate, c.seed) {
  for (const auto& d : estimator_.monitor().detectors()) {
    detectors_.push_back({d->name(), 0.0, d->threshold(), false});
  }
  sensor_channel_->subscribe([this](const transport::WireSample& m) { on_sensor(m); });
  // The commands the controller sends: bridge lost samples, or the "commanded" input model.
  actuation_channel_->subscribe([this](const transport::WireSample& m) { on_actuation(m); });
  node_.counters([this] {
    const auto& e = estimator_.counters();
    transport::Counters out{{"accepted", static_cast<std::int64_t>(e.accepted)},
                            {"missing", static_cast<std::int64_t>(e.missing)},
                            {"stale", static_cast<std::int64_t>(e.stale)},
                            {"duplicate", static_cast<std::int64_t>(e.duplicate)},
                            {"malformed", static_cast<std::int64_t>(e.malformed + sensor_channel_->rejected())},
                            {"outside_run", static_cast<std::int64_t>(outside_run_)},
                            {"decode_failures", transport::decode_failures(bus_)}};
    estimate_.append_counters(out);
    return out;
  });
  node_.ready();
}

void EstimatorNode::on_sensor(const transport::WireSample& msg) {
  if (!node_.running()) {
    ++outside_run_;  // before START or after STOP: not part of this run
    return;
  }
  const auto est =
      estimator_.on_measurement(msg.header, msg.a, msg.b, transport::monotonic_ns());
  if (!est) return;
  const std::int64_t now = transport::monotonic_ns();
  estimate_.send({est->header, *est->x_hat, Vector(), now}, now);
  const auto& dets = estimator_.monitor().detectors();
  for (std::size_t i = 0; i < dets.size(); ++i) {
    detectors_[i].statistic = dets[i]->statistic();
    detectors_[i].alarm = estimator_.monitor().alarms()[i];
  }
  bus_.publish(transport::kResidualChannel,
               transport::to_residual(est->header, est->innovation->z, detectors_, now));
}

void EstimatorNode::on_actuation(const transport::WireSample& msg) {
  estimator_.on_command(msg.header.k, msg.a);  // malformed ones never get here: the plant counts them
}

}  // namespace ncs
