#include "ncs/estimator/estimator_node.hpp"

#include <cmath>

#include "ncs/core/link_security.hpp"
#include "ncs/core/sample_clock.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

EstimatorNode::EstimatorNode(const transport::NodeContext& c)
    : scenario_(c.scenario),
      loop_(c.loop),
      bus_(c.bus),
      core_(c.scenario, c.design, *this),
      node_(transport::kEstimator, c.loop, c.bus, c.clock, c.design_from_launcher),
      sensor_channel_(transport::open_sample_channel(c.scenario.links.sensor,
                                                     transport::SampleKind::kSensor, c.channels())),
      estimate_channel_(transport::open_sample_channel(
          c.scenario.links.estimate, transport::SampleKind::kEstimate, c.channels())),
      // The commands as the controller sent them (before any attacker on the link).
      actuation_channel_(transport::open_sample_channel(
          c.scenario.links.actuation, transport::SampleKind::kActuation, c.channels(),
          transport::sender_channel(c.scenario, c.scenario.links.actuation))),
      estimate_(*estimate_channel_, c.loop, c.scenario.links.estimate, c.seed, c.clock),
      clock_(c.clock) {
  sensor_channel_->on<SensorSample>(
      [this](const SensorSample& sample, std::int64_t) { on_sensor(sample); });
  // A DDS deadline on the sensor link: the transport hears the silence first.
  sensor_channel_->notify_deadline_missed([this] { core_.on_deadline_missed(); });
  // The commands the controller sends: bridge lost samples, or the "commanded" input model.
  actuation_channel_->on<ActuationSample>([this](const ActuationSample& command, std::int64_t) {
    core_.on_command(
        command,
        plant_time(
            transport::monotonic_ns()));  // malformed ones never get here: the plant counts them
  });
  // The network-level detectors look at the clock once a period: silence is news too.
  node_.on_start([this](std::int64_t) {
    loop_.add_periodic(clock_.monotonic_at(core_.tick_ns(1)), clock_.wall_period_ns(),
                       [this](std::uint64_t) {
                         if (node_.running()) core_.on_tick(plant_time(transport::monotonic_ns()));
                       });
  });

  node_.counters([this] {
    transport::Counters out = core_.counters();
    for (auto& [name, value] : out)
      if (name == "malformed") value += static_cast<std::int64_t>(sensor_channel_->rejected());
    add_counter(out, "outside_run", outside_run_);
    out.emplace_back("decode_failures", transport::decode_failures(bus_));
    estimate_.append_counters(out);
    sensor_channel_->append_counters("rx.sensor.", out);  // the receiving end's own counts
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void EstimatorNode::on_sensor(const SensorSample& sample) {
  if (!node_.running()) {
    ++outside_run_;  // before START or after STOP: not part of this run
    return;
  }
  // Frames that failed authentication on this link feed the monitor's "auth" detector.
  const bool secoc = authenticates_every_sample(scenario_.links.sensor);
  for (; secoc && rejected_seen_ < sensor_channel_->rejected(); ++rejected_seen_)
    core_.on_auth_failure();
  core_.on_sensor(sample, plant_time(transport::monotonic_ns()));
}

void EstimatorNode::send_estimate(const EstimateSample& estimate, std::int64_t /*now_ns*/) {
  const std::int64_t now = transport::monotonic_ns();
  estimate_.send(estimate, now);
}

void EstimatorNode::publish_residual(const ResidualReport& report, std::int64_t /*now_ns*/) {
  bus_.publish_authenticated(transport::kResidualChannel,
                             transport::to_residual(report, transport::monotonic_ns()));
}

void EstimatorNode::publish_filter_step(const FilterStep& step, std::int64_t /*now_ns*/) {
  bus_.publish_authenticated(transport::kFilterStepChannel,
                             transport::to_wire(step, transport::monotonic_ns()));
}

}  // namespace ncs
