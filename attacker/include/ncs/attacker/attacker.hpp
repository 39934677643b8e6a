// The attack library: what the attacker does to each sample it intercepts on the sensor
// and actuation links, the same code in `ncs sim` (virtual time) and in ncs-attacker.
// Signals are absolute, in the model's units; times in ns of plant time (t_k = k·Ts).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ncs/core/system_design.hpp"
#include "ncs/estimator/observer.hpp"

namespace ncs {

/// What happens to one intercepted sample.
struct AttackVerdict {
  enum class Action {
    kForward,  ///< pass it on (possibly altered)
    kDrop,     ///< swallow it (denial of service)
    kHold,     ///< pass it on hold_ns later (delay)
    kSpoof,    ///< inject: the genuine sample still goes on; a spoof follows it (see below)
  };
  Action action = Action::kForward;
  std::int64_t hold_ns = 0;
  bool tampered = false;  ///< the values forwarded (or spoofed) differ from the genuine ones
};

/// The loop links the attacker sits on, as its scenario position and kind decide.
struct TappedLinks {
  bool sensor = false;     ///< intercepts (or spoofs) sensor samples
  bool actuation = false;  ///< intercepts (or spoofs) actuation samples
  bool spoofs = false;     ///< inject: cannot stop genuine samples, only add its own
};

class Attack;  // one kind's behaviour (attack.hpp)

class Attacker {
 public:
  /// Throws DesignError when the attack cannot be built (e.g. a system without invariant
  /// zeros for zero_dynamics).
  Attacker(const Scenario& scenario, const SystemDesign& design);
  ~Attacker();
  Attacker(Attacker&&) noexcept;
  Attacker& operator=(Attacker&&) noexcept;

  const TappedLinks& tapped_links() const { return tapped_; }
  /// Inside [start_s, start_s + duration_s).
  bool active(std::uint64_t k) const { return k >= first_ && k < last_; }
  /// Whether a tampered sample on `link` passes the receiver's authentication: false on a
  /// SecOC-protected CAN link when the attacker lacks the keys.
  bool authenticates_on(const LinkConfig& link) const;

  /// A sensor sample (y_k, u_applied over [t_{k−1}, t_k)) on its way to the estimator.
  /// `y` and `u_applied` are rewritten in place when the verdict says tampered; for kSpoof
  /// they hold the spoof and the caller keeps the genuine copy.
  AttackVerdict on_sensor(const SampleHeader& h, Vector& y, Vector& u_applied);
  /// An actuation sample u_k on its way to the plant; rewritten like on_sensor. For kSpoof
  /// the spoof carries sample index k + 1, so the plant applies it and then rejects the
  /// genuine k + 1 as stale (a receiver that keeps only the newest command).
  AttackVerdict on_actuation(const SampleHeader& h, Vector& u);

  /// Ground truth of sample k's attack, for scoring only: y' − y and u' − u as injected.
  const Vector& injected_dy() const { return dy_; }
  const Vector& injected_du() const { return du_; }
  /// zero_dynamics: the zero used and its input direction (empty otherwise).
  std::optional<Complex> zero() const;
  const Vector& zero_input_direction() const;

 private:
  AttackConfig config_;  // the scenario's [attack] table
  TappedLinks tapped_;
  std::uint64_t first_ = 0, last_ = 0;
  double Ts_ = 0.0;
  std::unique_ptr<Attack> attack_;  // the kind's behaviour, from attack_registry()
  Vector dy_, du_;
  Vector y_in_;  // scratch: the measurement before the attack, sized once
};

}  // namespace ncs
