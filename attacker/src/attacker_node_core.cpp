#include "ncs/attacker/attacker_node_core.hpp"

namespace ncs {

AttackerNodeCore::AttackerNodeCore(const Scenario& s, const SystemDesign& d, Outputs& outputs)
    : attacker_(s, d), outputs_(outputs), spoofs_(s.attack && s.attack->spoofs()) {
  sensor_.used = attacker_.tapped_links().sensor;
  actuation_.used = attacker_.tapped_links().actuation;
}

bool AttackerNodeCore::news(Tap& tap, std::uint64_t k) {
  // Spoofing on the link it listens to, the attacker hears its own samples (and the
  // genuine copy of what it already answered): only a newer sample is news.
  if (spoofs_ && tap.last_k && k <= *tap.last_k) {
    ++tap.echoes;
    return false;
  }
  tap.last_k = k;
  return true;
}

void AttackerNodeCore::count(Tap& tap, const AttackVerdict& v) {
  switch (v.action) {
    case AttackVerdict::Action::kDrop:
      ++tap.dropped;
      break;
    case AttackVerdict::Action::kHold:
      ++tap.held;
      break;
    case AttackVerdict::Action::kForward:
      ++tap.forwarded;
      break;
    case AttackVerdict::Action::kSpoof:
      ++tap.spoofed;
      break;
  }
}

void AttackerNodeCore::on_sensor(const SensorSample& in, std::int64_t now_ns) {
  if (!news(sensor_, in.header.k)) return;
  SensorSample& out = sensor_out_;
  out = in;
  const AttackVerdict v = attacker_.on_sensor(out.header, out.y, out.u_applied);
  count(sensor_, v);
  report(true, in.header.k, v, now_ns);
  switch (v.action) {
    case AttackVerdict::Action::kDrop:
      return;
    case AttackVerdict::Action::kHold:
      outputs_.forward_sensor(in, now_ns + v.hold_ns, false);
      return;
    case AttackVerdict::Action::kForward:
    case AttackVerdict::Action::kSpoof:  // the genuine sample goes on by itself
      outputs_.forward_sensor(out, now_ns, v.tampered);
      return;
  }
}

void AttackerNodeCore::on_actuation(const ActuationSample& in, std::int64_t now_ns) {
  if (!news(actuation_, in.header.k)) return;
  ActuationSample& out = actuation_out_;
  out = in;
  const AttackVerdict v = attacker_.on_actuation(out.header, out.u);
  count(actuation_, v);
  report(false, in.header.k, v, now_ns);
  switch (v.action) {
    case AttackVerdict::Action::kDrop:
      return;
    case AttackVerdict::Action::kHold:
      outputs_.forward_actuation(in, now_ns + v.hold_ns, false);
      return;
    case AttackVerdict::Action::kForward:
      outputs_.forward_actuation(out, now_ns, v.tampered);
      return;
    case AttackVerdict::Action::kSpoof:
      // A command spoof carries k + 1 so the plant takes it as the newest (attacker.hpp).
      out.header.k += 1;
      actuation_.last_k = out.header.k;
      outputs_.forward_actuation(out, now_ns, v.tampered);
      return;
  }
}

void AttackerNodeCore::report(bool sensor, std::uint64_t k, const AttackVerdict& v,
                              std::int64_t now_ns) {
  event_.k = k;
  event_.on_sensor = sensor;
  event_.active = attacker_.active(k);
  event_.tampered = v.tampered;
  event_.action = static_cast<int>(v.action);
  event_.delta = sensor ? attacker_.injected_dy() : attacker_.injected_du();
  outputs_.report_attack(event_, now_ns);
}

CounterList AttackerNodeCore::counters() const {
  CounterList out;
  for (const auto& [tap, prefix] :
       {std::pair{&sensor_, "sensor."}, std::pair{&actuation_, "actuation."}}) {
    if (!tap->used) continue;
    const std::string p = prefix;
    add_counter(out, p + "forwarded", tap->forwarded);
    add_counter(out, p + "dropped", tap->dropped);
    add_counter(out, p + "held", tap->held);
    add_counter(out, p + "spoofed", tap->spoofed);
    add_counter(out, p + "echoes", tap->echoes);
  }
  return out;
}

}  // namespace ncs
