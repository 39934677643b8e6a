#include "ncs/plant/plant_node.hpp"

#include "ncs/core/link_security.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

PlantNode::PlantNode(const transport::NodeContext& c)
    : scenario_(c.scenario),
      loop_(c.loop),
      bus_(c.bus),
      core_(c.scenario, c.seed, *this),
      node_(transport::kPlant, c.loop, c.bus, c.clock, c.design_from_launcher),
      sensor_channel_(transport::open_sample_channel(
          c.scenario.links.sensor, transport::SampleKind::kSensor, c.channels(),
          transport::sender_channel(c.scenario, c.scenario.links.sensor))),
      actuation_channel_(transport::open_sample_channel(
          c.scenario.links.actuation, transport::SampleKind::kActuation, c.channels())),
      sensor_(*sensor_channel_, c.loop, c.scenario.links.sensor, c.seed, c.clock),
      clock_(c.clock) {
  actuation_channel_->on<ActuationSample>(
      [this](const ActuationSample& command, std::int64_t) { on_actuation(command); });
  node_.on_start([this](std::int64_t) { start(); });
  node_.counters([this] {
    transport::Counters out = core_.counters();
    for (auto& [name, value] : out) {
      if (name == "commands_stale") value += static_cast<std::int64_t>(early_commands_);
      if (name == "commands_malformed")
        value += static_cast<std::int64_t>(actuation_channel_->rejected());
    }
    add_counter(out, "deadline_misses", deadline_misses_);
    out.emplace_back("decode_failures", transport::decode_failures(bus_));
    sensor_.append_counters(out);
    actuation_channel_->append_counters("rx.actuation.", out);  // the receiving end's own counts
    // Once running is over (DONE): the summary is O(samples), not for every heartbeat.
    if (!node_.running() && end_to_end_.count() > 0)
      LatencyRecorder::append_counters(end_to_end_.summary(), transport::kEndToEndCounter, out);
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void PlantNode::start() {
  // Sample k at t0 + k·Ts (wall: Ts/speed) on absolute deadlines; a late callback reports
  // the periods it missed, and those samples are taken at once (late) and counted.
  loop_.add_periodic(clock_.t0_ns(), clock_.wall_period_ns(),
                     [this](std::uint64_t missed) { tick(missed); });
}

void PlantNode::tick(std::uint64_t missed) {
  deadline_misses_ += missed;
  for (std::uint64_t i = 0; i <= missed && node_.running() && !core_.done(); ++i) {
    core_.take_sample();
    if (core_.done()) node_.report_done();
  }
}

void PlantNode::send_sensor(const SensorSample& sample, std::int64_t /*now_ns*/) {
  const std::int64_t now = transport::monotonic_ns();
  sensor_.send(sample, now);
}

void PlantNode::publish_truth(const TruthSample& truth, std::int64_t /*now_ns*/) {
  bus_.publish_authenticated(transport::kTruthChannel,
                             transport::to_wire(truth, transport::monotonic_ns()));
}

void PlantNode::on_actuation(const ActuationSample& command) {
  if (!node_.running()) {
    ++early_commands_;  // from a previous run, or before START
    return;
  }
  // Commands that failed authentication on a SecOC link are flagged on the next sample.
  const bool secoc = authenticates_every_sample(scenario_.links.actuation);
  for (; secoc && rejected_seen_ < actuation_channel_->rejected(); ++rejected_seen_)
    core_.on_auth_failure();
  const std::int64_t now = transport::monotonic_ns();
  // From the instant of the sample it answers, on this plant's own grid: the k is checked
  // by the core, a sender's t_ns is not trusted.
  if (core_.on_actuation(command, clock_.plant_ns(now)))
    end_to_end_.add(now - clock_.monotonic_at(static_cast<std::int64_t>(command.header.k) *
                                              clock_.period_ns()));
}

}  // namespace ncs
