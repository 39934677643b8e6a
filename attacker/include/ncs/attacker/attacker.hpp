// The attack library: what the attacker does to each sample it intercepts on the sensor
// and actuation links, the same code in `ncs sim` (virtual time) and in ncs-attacker.
// Signals are absolute, in the model's units; times in ns of plant time (t_k = k·Ts).
#pragma once

#include <cstdint>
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

/// Where the attacker sits in the loop.
struct AttackPosition {
  bool sensor = false;     ///< intercepts (or spoofs) sensor samples
  bool actuation = false;  ///< intercepts (or spoofs) actuation samples
  bool spoofs = false;     ///< inject: cannot stop genuine samples, only add its own
};

class Attacker {
 public:
  /// Throws DesignError when the attack cannot be built (e.g. a system without invariant
  /// zeros for zero_dynamics).
  Attacker(const Scenario& scenario, const SystemDesign& design);

  const AttackPosition& position() const { return position_; }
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
  std::optional<Complex> zero() const { return zero_; }
  const Vector& zero_input_direction() const { return zero_u_; }

 private:
  void shadow_predict(std::uint64_t k, const Vector& u_applied);
  Vector shaped_residual(double kappa) const;
  double allowed_statistic() const;
  void shadow_correct(const Vector& y);

  AttackConfig a_;
  OperatingPoint op_;
  StateSpace d_;
  AttackPosition position_;
  std::uint64_t first_ = 0, last_ = 0;
  double Ts_ = 0.0;

  // stealthy / surge: the attacker's copy of the estimator and of the detector it knows.
  std::optional<LinearObserver> shadow_;
  std::optional<std::uint64_t> shadow_k_;
  Matrix M_fixed_, V_;
  bool time_varying_ = true;
  double chi2_tau_ = 0.0, cusum_b_ = 0.0, cusum_h_ = 0.0, cusum_g_ = 0.0;
  Vector push_;  // the direction in deviation coordinates, unit length

  // replay
  std::vector<Vector> recorded_;
  std::uint64_t record_first_ = 0;

  // zero_dynamics
  std::optional<Complex> zero_;
  Vector zero_u_;  // real part of the input direction, |·|∞ = 1
  Vector zero_u_im_;

  // covert: the attacker's model of what its actuator injection did to the state
  Matrix A_att_, B_att_;
  Vector x_att_;
  std::vector<Vector> a_history_;  // a_k by k mod size
  std::vector<std::uint64_t> a_k_;

  Vector dy_, du_;
};

}  // namespace ncs
