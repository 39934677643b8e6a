// dos: drops every sample on the attacked link (sensor or actuation) inside the window.
#include "ncs/attacker/attack.hpp"

namespace ncs {
namespace {

class DenialOfService final : public Attack {
 public:
  explicit DenialOfService(const AttackConfig& a) : on_sensor_link_(a.on_sensor_link()) {}
  AttackVerdict on_sensor(const AttackStep& step, Vector&, Vector&) override {
    return step.on && on_sensor_link_ ? drop() : AttackVerdict{};
  }
  AttackVerdict on_actuation(const AttackStep&, Vector&) override {
    return on_sensor_link_ ? AttackVerdict{} : drop();
  }

 private:
  static AttackVerdict drop() {
    AttackVerdict v;
    v.action = AttackVerdict::Action::kDrop;
    return v;
  }
  bool on_sensor_link_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("dos", [] {
  AttackKind k;
  k.links = AttackLinks::kChosen;
  k.may_sit_on_actuator = true;
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<DenialOfService>(c.config);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
