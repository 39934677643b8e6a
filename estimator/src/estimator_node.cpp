#include "ncs/estimator/estimator_node.hpp"

#include <cmath>

#include "ncs/transport/protocol.hpp"

namespace ncs {

EstimatorNode::EstimatorNode(const transport::NodeContext& c)
    : s_(c.scenario),
      loop_(c.loop),
      bus_(c.bus),
      estimator_(c.scenario, c.design),
      node_(transport::kEstimator, c.loop, c.bus),
      sensor_channel_(transport::open_sample_channel(c.scenario.links.sensor,
                                                     transport::SampleKind::kSensor, c.channels())),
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
  // A DDS deadline on the sensor link: the transport hears the silence first.
  sensor_channel_->notify_deadline_missed([this] { estimator_.on_deadline_missed(); });
  // The commands the controller sends: bridge lost samples, or the "commanded" input model.
  actuation_channel_->subscribe([this](const transport::WireSample& m) { on_actuation(m); });
  // The network-level detectors look at the clock once a period: silence is news too.
  node_.on_start([this](std::int64_t t0) {
    t0_ns_ = t0;
    const auto Ts = static_cast<std::int64_t>(std::llround(s_.plant.Ts * 1e9));
    loop_.add_periodic(t0 + Ts, Ts, [this](std::uint64_t) { on_tick(); });
  });
  node_.counters([this] {
    const auto& e = estimator_.counters();
    transport::Counters out{
        {"accepted", static_cast<std::int64_t>(e.accepted)},
        {"missing", static_cast<std::int64_t>(e.missing)},
        {"stale", static_cast<std::int64_t>(e.stale)},
        {"duplicate", static_cast<std::int64_t>(e.duplicate)},
        {"malformed", static_cast<std::int64_t>(e.malformed + sensor_channel_->rejected())},
        {"outside_run", static_cast<std::int64_t>(outside_run_)},
        {"decode_failures", transport::decode_failures(bus_)}};
    estimate_.append_counters(out);
    sensor_channel_->append_counters("rx.sensor.", out);  // the receiving end's own counts
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void EstimatorNode::on_sensor(const transport::WireSample& msg) {
  if (!node_.running()) {
    ++outside_run_;  // before START or after STOP: not part of this run
    return;
  }
  // Frames that failed authentication on this link, and the plant's report of commands
  // that did (kFlagAuthFailure), feed the monitor's "auth" detector.
  const bool secoc =
      s_.links.sensor.transport == "can" && s_.links.sensor.can.protection == CanProtection::kSecoc;
  for (; secoc && rejected_seen_ < sensor_channel_->rejected(); ++rejected_seen_)
    estimator_.on_auth_failure();
  if (msg.header.flags & kFlagAuthFailure) estimator_.on_auth_failure();
  const auto est = estimator_.on_measurement(msg.header, msg.a, msg.b, transport::monotonic_ns());
  if (!est) return;
  last_accepted_ = est->header.k;
  const std::int64_t now = transport::monotonic_ns();
  estimate_.send({est->header, *est->x_hat, Vector(), now}, now);
  publish_residual(est->header, est->innovation->z);
}

void EstimatorNode::publish_residual(const SampleHeader& h, double z) {
  const auto& dets = estimator_.monitor().detectors();
  for (std::size_t i = 0; i < dets.size(); ++i) {
    detectors_[i].statistic = dets[i]->statistic();
    detectors_[i].alarm = estimator_.monitor().alarms()[i];
  }
  bus_.publish(transport::kResidualChannel,
               transport::to_residual(h, z, detectors_, transport::monotonic_ns()));
}

void EstimatorNode::on_tick() {
  if (!node_.running()) return;
  const std::int64_t now = transport::monotonic_ns();
  if (!estimator_.on_tick(now)) return;
  // Tick at t_k: sample k − 1 had its whole period. When it never arrived (a DoS, a
  // cut link), the alarm goes out for it without a residual, as ncs sim scores it.
  const auto Ts = static_cast<std::int64_t>(std::llround(s_.plant.Ts * 1e9));
  const auto k = static_cast<std::uint64_t>((now - t0_ns_) / Ts);
  if (k == 0 || (last_accepted_ && *last_accepted_ >= k - 1)) return;
  SampleHeader h;
  h.k = k - 1;
  h.t_ns = static_cast<std::int64_t>(k - 1) * Ts;
  h.flags = kFlagAlarm;
  publish_residual(h, std::nan(""));
}

void EstimatorNode::on_actuation(const transport::WireSample& msg) {
  estimator_.on_command(msg.header.k,
                        msg.a);  // malformed ones never get here: the plant counts them
}

}  // namespace ncs
