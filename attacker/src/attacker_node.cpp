#include "ncs/attacker/attacker_node.hpp"

#include <memory>
#include <ncs/attack_t.hpp>

#include "ncs/transport/protocol.hpp"

namespace ncs {

namespace {

std::int8_t wire_action(AttackVerdict::Action a) {
  switch (a) {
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
    : s_(c.scenario),
      loop_(c.loop),
      bus_(c.bus),
      attacker_(c.scenario, c.design),
      node_(transport::kAttacker, c.loop, c.bus) {
  auto open = [&](Tap& tap, const LinkConfig& link, transport::SampleKind kind) {
    tap.sensor = kind == transport::SampleKind::kSensor;
    if (s_.attack->spoofs()) {
      tap.in = transport::open_sample_channel(link, kind, c.channels());
    } else {
      tap.in = transport::open_sample_channel(link, kind, c.channels(),
                                              transport::upstream_channel(link));
      tap.out = transport::open_sample_channel(link, kind, c.channels());
    }
    tap.in->subscribe([this, &tap](const transport::WireSample& m) { on_sample(tap, m); });
  };
  if (attacker_.position().sensor) open(sensor_, s_.links.sensor, transport::SampleKind::kSensor);
  if (attacker_.position().actuation)
    open(actuation_, s_.links.actuation, transport::SampleKind::kActuation);
  node_.counters([this] {
    transport::Counters out{{"outside_run", static_cast<std::int64_t>(outside_run_)},
                            {"decode_failures", transport::decode_failures(bus_)}};
    for (const Tap* t : {&sensor_, &actuation_}) {
      if (!t->in) continue;
      const std::string p = t->sensor ? "sensor." : "actuation.";
      out.emplace_back(p + "forwarded", static_cast<std::int64_t>(t->forwarded));
      out.emplace_back(p + "dropped", static_cast<std::int64_t>(t->dropped));
      out.emplace_back(p + "held", static_cast<std::int64_t>(t->held));
      out.emplace_back(p + "spoofed", static_cast<std::int64_t>(t->spoofed));
      out.emplace_back(p + "echoes", static_cast<std::int64_t>(t->echoes));
      out.emplace_back(p + "malformed", static_cast<std::int64_t>(t->in->rejected()));
    }
    return out;
  });
  transport::wait_for_links(transport::kDiscoveryTimeoutNs);  // matched peers, not a sleep
  node_.ready();
}

void AttackerNode::on_sample(Tap& tap, const transport::WireSample& in) {
  if (!node_.running()) {
    ++outside_run_;
    return;
  }
  // Spoofing on the link it listens to, the attacker hears its own frames (and the genuine
  // copy of what it already answered): only a newer sample is news.
  if (s_.attack->spoofs() && tap.last_k && in.header.k <= *tap.last_k) {
    ++tap.echoes;
    return;
  }
  tap.last_k = in.header.k;
  transport::WireSample out = in;
  const AttackVerdict v = tap.sensor ? attacker_.on_sensor(out.header, out.a, out.b)
                                     : attacker_.on_actuation(out.header, out.a);
  publish_truth(tap, in.header.k, v);
  transport::SampleChannel& wire = tap.out ? *tap.out : *tap.in;
  switch (v.action) {
    case AttackVerdict::Action::kDrop:
      ++tap.dropped;
      return;
    case AttackVerdict::Action::kHold: {
      ++tap.held;
      auto copy = std::make_shared<transport::WireSample>(in);
      loop_.add_timer_at(transport::monotonic_ns() + v.hold_ns,
                         [&wire, copy] { wire.send(*copy); });
      return;
    }
    case AttackVerdict::Action::kForward:
      ++tap.forwarded;
      wire.send(out);
      return;
    case AttackVerdict::Action::kSpoof:
      ++tap.spoofed;
      // A command spoof carries k + 1 so the plant takes it as the newest (attacker.hpp).
      if (!tap.sensor) out.header.k += 1;
      tap.last_k = out.header.k;
      wire.send(out);
      return;
  }
}

void AttackerNode::publish_truth(const Tap& tap, std::uint64_t k, const AttackVerdict& v) {
  ncs::attack_t m;
  m.k = static_cast<std::int64_t>(k);
  m.sent_ns = transport::monotonic_ns();
  m.link = tap.sensor ? "sensor" : "actuation";
  m.active = attacker_.active(k);
  m.tampered = v.tampered;
  m.action = wire_action(v.action);
  const Vector& d = tap.sensor ? attacker_.injected_dy() : attacker_.injected_du();
  m.ndelta = static_cast<std::int16_t>(d.size());
  m.delta.assign(d.data(), d.data() + d.size());
  bus_.publish(transport::kAttackChannel, m);
}

}  // namespace ncs
