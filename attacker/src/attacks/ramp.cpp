// ramp: an offset growing at a constant rate, slope [units/s], from the attack start.
#include "ncs/attacker/attack.hpp"

namespace ncs {
namespace {

class Ramp final : public Attack {
 public:
  explicit Ramp(const AttackConfig& a) : slope_(a.slope) {}
  AttackVerdict on_sensor(const AttackStep& step, Vector& y, Vector&) override {
    if (step.on) y += step.t_s * slope_;
    return {};
  }

 private:
  Vector slope_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("ramp", [] {
  AttackKind k;
  k.scale = [](AttackConfig& a, double f) { a.slope *= f; };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<Ramp>(c.config);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
