// bias: a constant offset on the measurement, reached linearly over ramp_in_s.
#include <algorithm>

#include "ncs/attacker/attack.hpp"

namespace ncs {
namespace {

class Bias final : public Attack {
 public:
  explicit Bias(const AttackConfig& a) : bias_(a.bias), ramp_in_s_(a.ramp_in_s) {}
  AttackVerdict on_sensor(const AttackStep& step, Vector& y, Vector&) override {
    if (!step.on) return {};
    const double ramp = ramp_in_s_ > 0.0 ? std::min(1.0, step.t_s / ramp_in_s_) : 1.0;
    y += ramp * bias_;
    return {};
  }

 private:
  Vector bias_;
  double ramp_in_s_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("bias", [] {
  AttackKind k;
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<Bias>(c.config);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
