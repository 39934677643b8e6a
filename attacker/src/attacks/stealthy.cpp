// stealthy: shapes every measurement against the known detector (shaping.hpp).
#include <algorithm>

#include "shaping.hpp"

namespace ncs {
namespace {

[[maybe_unused]] const bool kRegistered = attack_registry().add("stealthy", [] {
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
