#include "ncs/plant/plant_node.hpp"

#include "ncs/transport/protocol.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

PlantNode::PlantNode(const transport::NodeContext& c)
    : s_(c.scenario),
      loop_(c.loop),
      bus_(c.bus),
      sim_(c.scenario.model, c.scenario.plant, c.seed),
      node_(transport::kPlant, c.loop, c.bus),
      sensor_channel_(transport::open_sample_channel(
          c.scenario.links.sensor, transport::SampleKind::kSensor, c.channels(),
          transport::sender_channel(c.scenario, c.scenario.links.sensor))),
      actuation_channel_(transport::open_sample_channel(
          c.scenario.links.actuation, transport::SampleKind::kActuation, c.channels())),
      sensor_(*sensor_channel_, c.loop, c.scenario.links.sensor, c.seed) {
  actuation_channel_->subscribe([this](const transport::WireSample& m) { on_actuation(m); });
  node_.on_start([this](std::int64_t t0) { start(t0); });
  node_.counters([this] {
    const auto& pc = sim_.counters();
    transport::Counters out{
        {"samples", static_cast<std::int64_t>(samples_)},
        {"deadline_misses", static_cast<std::int64_t>(deadline_misses_)},
        {"commands_applied", static_cast<std::int64_t>(pc.applied)},
        {"commands_stale", static_cast<std::int64_t>(pc.stale + early_commands_)},
        {"commands_malformed",
         static_cast<std::int64_t>(pc.malformed + actuation_channel_->rejected())},
        {"safe_input", static_cast<std::int64_t>(pc.safe_input)},
        {"decode_failures", transport::decode_failures(bus_)}};
    sensor_.append_counters(out);
    actuation_channel_->append_counters("rx.actuation.", out);  // the receiving end's own counts
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void PlantNode::start(std::int64_t t0_ns) {
  t0_ns_ = t0_ns;
  // Sample k at t0 + k·Ts on absolute deadlines; a late callback reports the periods it
  // missed, and those samples are taken at once (late) and counted.
  loop_.add_periodic(t0_ns, sim_.period_ns(), [this](std::uint64_t missed) { tick(missed); });
}

void PlantNode::tick(std::uint64_t missed) {
  deadline_misses_ += missed;
  for (std::uint64_t i = 0; i <= missed && node_.running(); ++i) take_sample();
}

void PlantNode::take_sample() {
  const std::int64_t t_k = static_cast<std::int64_t>(samples_) * sim_.period_ns();
  sim_.advance_to(t_k);
  const Measurement& meas = sim_.sample();
  const std::int64_t now = transport::monotonic_ns();
  sensor_.send({meas.header, meas.y, meas.u_applied, now}, now);
  bus_.publish(transport::kTruthChannel,
               transport::to_truth(meas.header, sim_.state(), meas.u_applied, now));
  ++samples_;
  // Sample N closes the interval of sample N − 1 (as in ncs sim), then the plant is done.
  if (samples_ > s_.samples()) node_.report_done();
}

void PlantNode::on_actuation(const transport::WireSample& msg) {
  if (!node_.running() || samples_ == 0) {
    ++early_commands_;  // from a previous run, or before sample 0: no sample to answer
    return;
  }
  // Integrate up to the arrival, but never past the next sample instant: that sample's
  // deadline callback may simply not have run yet.
  const std::int64_t next_sample = static_cast<std::int64_t>(samples_) * sim_.period_ns();
  const std::int64_t now = std::min(transport::monotonic_ns() - t0_ns_, next_sample);
  if (now > sim_.time_ns()) sim_.advance_to(now);
  sim_.apply_command(msg.header.k, msg.a);
}

}  // namespace ncs
