#include "ncs/attacker/attacker_node.hpp"

#include <memory>
#include <ncs/attack_t.hpp>

#include "ncs/transport/protocol.hpp"

namespace ncs {

namespace {

std::int8_t wire_action(int action) {
  switch (static_cast<AttackVerdict::Action>(action)) {
    case AttackVerdict::Action::kForward:
      return ncs::attack_t::FORWARD;
    case AttackVerdict::Action::kDrop:
      return ncs::attack_t::DROP;
    case AttackVerdict::Action::kHold:
      return ncs::attack_t::HOLD;
    case AttackVerdict::Action::kSpoof:
      return ncs::attack_t::SPOOF;
  }
  return ncs::attack_t::FORWARD;
}

}  // namespace

AttackerNode::AttackerNode(const transport::NodeContext& c)
    : scenario_(c.scenario),
      loop_(c.loop),
      bus_(c.bus),
      core_(c.scenario, c.design, *this),
      node_(transport::kAttacker, c.loop, c.bus, c.clock, c.design_from_launcher),
      clock_(c.clock) {
  auto open = [&](Tap& tap, const LinkConfig& link, transport::SampleKind kind) {
    if (scenario_.attack->spoofs()) {
      tap.in = transport::open_sample_channel(link, kind, c.channels());
    } else {
      tap.in = transport::open_sample_channel(link, kind, c.channels(),
                                              transport::upstream_channel(link));
      tap.out = transport::open_sample_channel(link, kind, c.channels());
    }
  };
  const auto& tapped = core_.attacker().tapped_links();
  if (tapped.sensor) {
    open(sensor_, scenario_.links.sensor, transport::SampleKind::kSensor);
    sensor_.in->on<SensorSample>([this](const SensorSample& sample, std::int64_t sent_ns) {
      if (!node_.running()) return void(++outside_run_);
      heard_sent_ns_ = sent_ns;
      core_.on_sensor(sample, plant_time());
    });
  }
  if (tapped.actuation) {
    open(actuation_, scenario_.links.actuation, transport::SampleKind::kActuation);
    actuation_.in->on<ActuationSample>(
        [this](const ActuationSample& command, std::int64_t sent_ns) {
          if (!node_.running()) return void(++outside_run_);
          heard_sent_ns_ = sent_ns;
          core_.on_actuation(command, plant_time());
        });
  }
  node_.counters([this] {
    transport::Counters out = core_.counters();
    add_counter(out, "outside_run", outside_run_);
    out.emplace_back("decode_failures", transport::decode_failures(bus_));
    if (sensor_.in) add_counter(out, "sensor.malformed", sensor_.in->rejected());
    if (actuation_.in) add_counter(out, "actuation.malformed", actuation_.in->rejected());
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void AttackerNode::forward(const Tap& tap, transport::LinkMessage message, std::int64_t at_ns) {
  transport::SampleChannel& wire = tap.wire();
  const std::int64_t at = clock_.monotonic_at(at_ns);  // at_ns is plant time
  if (at <= transport::monotonic_ns()) {
    wire.send(message);
    return;
  }
  auto copy = std::make_shared<transport::LinkMessage>(std::move(message));
  loop_.add_timer_at(at, [&wire, copy] { wire.send(*copy); });
}

// The receiver's own authentication decides about tampered samples on this side.
void AttackerNode::forward_sensor(const SensorSample& s, std::int64_t at_ns, bool /*tampered*/) {
  forward(sensor_, {s, heard_sent_ns_}, at_ns);
}

void AttackerNode::forward_actuation(const ActuationSample& s, std::int64_t at_ns,
                                     bool /*tampered*/) {
  forward(actuation_, {s, heard_sent_ns_}, at_ns);
}

void AttackerNode::report_attack(const AttackEvent& e, std::int64_t /*now_ns*/) {
  ncs::attack_t m;
  m.k = static_cast<std::int64_t>(e.k);
  m.sent_ns = transport::monotonic_ns();
  m.link = e.on_sensor ? "sensor" : "actuation";
  m.active = e.active;
  m.tampered = e.tampered;
  m.action = wire_action(e.action);
  m.ndelta = static_cast<std::int16_t>(e.delta.size());
  m.delta.assign(e.delta.data(), e.delta.data() + e.delta.size());
  bus_.publish_authenticated(transport::kAttackChannel, m);
}

}  // namespace ncs
