// surge: a plain offset for surge_s seconds, then shaped under the known threshold
// (shaping.hpp).
#include "ncs/core/table_reader.hpp"
#include "shaping.hpp"

namespace ncs {
namespace {

[[maybe_unused]] const bool kRegistered = attack_registry().add("surge", [] {
  AttackKind k;
  k.check = [](TableReader& r, const AttackConfig& a, const Scenario& s) {
    check_shaping(r, a, s);
    r.require(a.surge_s > 0.0, "surge_s", "surge needs surge_s > 0");
  };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<ShapingAttack>(c, c.config.surge_s);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
