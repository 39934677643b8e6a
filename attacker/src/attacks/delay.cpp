// delay: holds every sample on the attacked link (sensor or actuation) delay_ms longer
// inside the window.
#include <cmath>

#include "ncs/attacker/attack.hpp"
#include "ncs/core/table_reader.hpp"

namespace ncs {
namespace {

class Delay final : public Attack {
 public:
  explicit Delay(const AttackConfig& a)
      : on_sensor_link_(a.on_sensor_link()),
        hold_ns_(static_cast<std::int64_t>(std::llround(a.delay_s * 1e9))) {}
  AttackVerdict on_sensor(const AttackStep& step, Vector&, Vector&) override {
    return step.on && on_sensor_link_ ? hold() : AttackVerdict{};
  }
  AttackVerdict on_actuation(const AttackStep&, Vector&) override {
    return on_sensor_link_ ? AttackVerdict{} : hold();
  }

 private:
  AttackVerdict hold() const {
    AttackVerdict v;
    v.action = AttackVerdict::Action::kHold;
    v.hold_ns = hold_ns_;
    return v;
  }
  bool on_sensor_link_;
  std::int64_t hold_ns_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("delay", [] {
  AttackKind k;
  k.links = AttackLinks::kChosen;
  k.may_sit_on_actuator = true;
  k.check = [](TableReader& r, const AttackConfig& a, const Scenario&) {
    r.require(a.delay_s > 0.0, "delay_ms", "delay needs delay_ms > 0");
  };
  k.scale = [](AttackConfig& a, double f) { a.delay_s *= f; };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<Delay>(c.config);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
