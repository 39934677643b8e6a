#include "ncs/attacker/attacker.hpp"

#include <algorithm>

#include "ncs/attacker/attack.hpp"
#include "ncs/core/link_security.hpp"

namespace ncs {

Attacker::Attacker(const Scenario& s, const SystemDesign& d)
    : config_(s.attack.value()), Ts_(s.plant.Ts) {
  std::tie(first_, last_) = s.attack_window();
  dy_ = Vector::Zero(d.discrete.p());
  du_ = Vector::Zero(d.discrete.m());
  tapped_.spoofs = config_.spoofs();
  tapped_.sensor = config_.on_sensor_link();
  tapped_.actuation = config_.on_actuation_link();
  attack_ = attack_registry().at(config_.kind).make(AttackContext{s, d, config_, first_});
}

Attacker::~Attacker() = default;
Attacker::Attacker(Attacker&&) noexcept = default;
Attacker& Attacker::operator=(Attacker&&) noexcept = default;

std::optional<Complex> Attacker::zero() const { return attack_->zero(); }
const Vector& Attacker::zero_input_direction() const { return attack_->zero_input_direction(); }

bool Attacker::authenticates_on(const LinkConfig& link) const {
  return !authenticates_every_sample(link) || config_.knows.keys;
}

AttackVerdict Attacker::on_sensor(const SampleHeader& h, Vector& y, Vector& u_applied) {
  const std::uint64_t k = h.k;
  dy_.setZero();
  y_in_ = y;
  const AttackStep step{k, active(k), static_cast<double>(k - std::min(k, first_)) * Ts_, first_};
  AttackVerdict v = attack_->on_sensor(step, y, u_applied);
  if (v.action != AttackVerdict::Action::kForward) return v;  // dropped or held as it was
  dy_ = y - y_in_;
  v.tampered = v.tampered || dy_.cwiseAbs().maxCoeff() > 0.0;
  if (tapped_.spoofs && v.tampered) v.action = AttackVerdict::Action::kSpoof;
  return v;
}

AttackVerdict Attacker::on_actuation(const SampleHeader& h, Vector& u) {
  const std::uint64_t k = h.k;
  du_.setZero();
  if (!active(k)) return {};
  const AttackStep step{k, true, static_cast<double>(k - first_) * Ts_, first_};
  AttackVerdict v = attack_->on_actuation(step, du_);
  if (v.action != AttackVerdict::Action::kForward) return v;
  u += du_;
  v.tampered = du_.cwiseAbs().maxCoeff() > 0.0;
  if (tapped_.spoofs && v.tampered) v.action = AttackVerdict::Action::kSpoof;
  return v;
}

}  // namespace ncs
