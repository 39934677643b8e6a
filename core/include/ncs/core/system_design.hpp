// Everything `ncs design` derives from a scenario: models, structure, zeros, gains.
#pragma once

#include "ncs/core/design.hpp"
#include "ncs/core/scenario.hpp"

namespace ncs {

struct SystemDesign {
  OperatingPoint op;                       ///< components work in deviations from this point
  StateSpace model;                        ///< linearisation as given (continuous unless discrete)
  StateSpace discrete;                     ///< ZOH at Ts (or the given discrete model)
  StructuralReport structure;              ///< of the discrete pair (what the loop sees)
  StructuralReport structure_continuous;   ///< of the model as given
  ComplexVector invariant_zeros;           ///< of `model`
  ComplexVector invariant_zeros_discrete;  ///< of `discrete`
  Matrix K;                                ///< u = −K (x̂ − Nx r) + Nu r
  Matrix Nx, Nu;                           ///< set-point feedforward (empty without a reference)
  ComplexVector eig_controller;            ///< eig(A − BK)
  ObserverDesign observer;                 ///< predictor gain L and filter gain M
  SeparationCheck separation;
  Matrix P0;  ///< initial a-priori error covariance of the estimator
  /// The filter's input model: the linearisation discretised with the loop's known fixed
  /// delay (known_loop_delay_s), so a command landing inside a period acts through Γ₀ and
  /// the one it replaced through Γ₁. Without a known delay Γ₀ = B_d and Γ₁ = 0.
  DelayedZoh delayed;
  /// With a known delay, the loop u_k = −K x̂_{k|k} on the delayed plant: eig(F − G [K 0])
  /// of delayed.augmented(). A filter that knows the delay keeps its error apart (e⁺ =
  /// A(I − MC) e), so the joint loop's spectrum is this ∪ eig(A − LC). Empty without delay.
  ComplexVector eig_controller_delayed;
  /// The joint loop's stationary covariance under the plant's W and V, with every sample
  /// delivered, and at the sensor link's long-run arrival rate (Bernoulli approximation of
  /// burst loss): the basis of the run's stability verdict.
  StationaryCovariance stationary_nominal, stationary_lossy;
  /// The one the verdict uses: stationary_lossy where that loop is mean-square stable,
  /// else stationary_nominal; null when neither exists.
  const StationaryCovariance* stability_basis() const;
};

/// The most whole periods of known delay the estimator follows (it keeps its commands in
/// a ring of 256): a longer one is refused by design_system.
inline constexpr std::int64_t kMaxKnownDelayPeriods = 128;

/// The delay from a sample instant to its command landing at the plant that the estimator
/// may assume: the sensor, estimate and actuation links' constant delay_s summed, 0 when
/// estimator.delay_known is false. Jitter, queueing and an attacker's delay are not in it.
double known_loop_delay_s(const Scenario& scenario);

/// True when the known delay ends inside a period on a continuous plant (counted in
/// integer nanoseconds, as discretize_zoh_delayed splits it): the one case where the
/// filter needs both inputs of a period, so the plant reports the input in effect at t_k
/// rather than the period's average.
bool known_delay_splits_the_period(const Scenario& scenario);

/// Long-run fraction of samples a link delivers (1 − Bernoulli loss, or Gilbert–Elliott's
/// stationary loss rate).
double long_run_arrival(const ImpairmentConfig& impair);

/// The closed loop's eigenvalues on or outside the unit circle (|z| ≥ 1 − 1e-9), with the
/// known delay's loop when there is one: what makes `ncs design` warn with
/// kExitUnstableDesign.
ComplexVector unstable_closed_loop_eigenvalues(const SystemDesign& design);

/// Builds the design; throws DesignError naming the offending mode or parameter.
SystemDesign design_system(const Scenario& scenario);

}  // namespace ncs
