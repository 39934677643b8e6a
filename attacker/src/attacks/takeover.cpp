// takeover: replaces every measurement by C x̂⁻ + r from the attacker's own estimator copy,
// r shaped against the known detector (shaping.hpp). The real estimator then runs open loop
// on the attacker's numbers: on an unstable plant it needs no residual budget at all.
#include <algorithm>

#include "shaping.hpp"

namespace ncs {
namespace {

[[maybe_unused]] const bool kRegistered = attack_registry().add("takeover", [] {
  AttackKind k;
  k.check = check_shaping;
  k.scale = [](AttackConfig& a, double f) { a.margin = std::min(f * a.margin, 0.999); };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<ShapingAttack>(c, 0.0);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
