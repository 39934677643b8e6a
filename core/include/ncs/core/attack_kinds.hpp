// Attacks register here by kind name (attacker/src/attacks/, one file each): where they
// act, what they need, what a sweep factor scales, and how to build them. Core reads
// the [attack] table; the attacker builds the attack.
#pragma once

#include <functional>
#include <memory>

#include "ncs/core/registry.hpp"
#include "ncs/core/scenario.hpp"

namespace ncs {

class Attack;          // ncs/attacker/attack.hpp
struct AttackContext;  // ncs/attacker/attack.hpp
class TableReader;

/// The links an attack intercepts or spoofs on.
enum class AttackLinks {
  kSensor,              ///< alters measurements
  kActuation,           ///< alters commands (zero_dynamics)
  kSensorAndActuation,  ///< both (covert)
  kChosen,              ///< the one its `link` key names (dos, delay)
};

struct AttackKind {
  AttackLinks links = AttackLinks::kSensor;
  bool input_bias = false;        ///< `bias` is an input offset (m entries), not an output one (p)
  bool actuator_default = false;  ///< position defaults to "actuator" instead of "mitm"
  bool may_sit_on_actuator = false;  ///< position = "actuator" is allowed
  /// The kind's own checks on the [attack] table just read into `a`: what it must know,
  /// where it must sit, which of its keys it needs (TableReader::require names the key).
  /// Null when it has none.
  std::function<void(TableReader& attack, const AttackConfig& a, const Scenario& s)> check;
  /// What a sweep factor scales (AttackConfig::scaled); null: the bias.
  std::function<void(AttackConfig& a, double factor)> scale;
  /// Throws DesignError when the system cannot support the attack.
  std::function<std::unique_ptr<Attack>(const AttackContext&)> make;
};

/// Every attack by kind name; attacker/ fills it (each attack file registers itself).
Registry<AttackKind>& attack_registry();

}  // namespace ncs
