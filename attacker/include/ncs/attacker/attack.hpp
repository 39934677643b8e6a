// One attack kind's behaviour, registered by name with its options in attack_registry()
// (attacker/src/attacks/, one file each); ncs::Attacker routes every intercepted sample
// to it.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

#include "ncs/attacker/attacker.hpp"
#include "ncs/core/attack_kinds.hpp"

namespace ncs {

/// Where one sample sits in the attack.
struct AttackStep {
  std::uint64_t k = 0;      ///< sample index
  bool on = false;          ///< inside the attack window
  double t_s = 0.0;         ///< time since the attack started [s] (0 before it)
  std::uint64_t first = 0;  ///< first sample of the window
};

class Attack {
 public:
  virtual ~Attack() = default;
  /// A sensor sample, every one (replay records before the window, the shadow estimator
  /// tracks every sample): alter y and u_applied in place. Return kDrop or kHold to stop
  /// it; `tampered` may be set when the values alone do not show it (covert).
  virtual AttackVerdict on_sensor(const AttackStep&, Vector& /*y*/, Vector& /*u_applied*/) {
    return {};
  }
  /// An actuation sample inside the window: the injection into `du` (zero on entry).
  virtual AttackVerdict on_actuation(const AttackStep&, Vector& /*du*/) { return {}; }
  /// zero_dynamics: the zero used and its input direction.
  virtual std::optional<Complex> zero() const { return std::nullopt; }
  virtual const Vector& zero_input_direction() const {
    static const Vector none;
    return none;
  }
};

/// What an attack is built from.
struct AttackContext {
  const Scenario& scenario;
  const SystemDesign& design;
  const AttackConfig& config;  ///< scenario.attack
  std::uint64_t first = 0;     ///< the attack window in samples, [first, last)
};

}  // namespace ncs
