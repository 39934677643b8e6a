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
  /// The joint loop's stationary covariance under the plant's W and V, with every sample
  /// delivered, and at the sensor link's long-run arrival rate (Bernoulli approximation of
  /// burst loss): the basis of the run's stability verdict.
  StationaryCovariance stationary_nominal, stationary_lossy;
  /// The one the verdict uses: stationary_lossy where that loop is mean-square stable,
  /// else stationary_nominal; null when neither exists.
  const StationaryCovariance* stability_basis() const;
};

/// Long-run fraction of samples a link delivers (1 − Bernoulli loss, or Gilbert–Elliott's
/// stationary loss rate).
double long_run_arrival(const ImpairmentConfig& impair);

/// The closed loop's eigenvalues on or outside the unit circle (|z| ≥ 1 − 1e-9): what makes
/// `ncs design` warn with kExitUnstableDesign.
ComplexVector unstable_closed_loop_eigenvalues(const SystemDesign& design);

/// Builds the design; throws DesignError naming the offending mode or parameter.
SystemDesign design_system(const Scenario& scenario);

}  // namespace ncs
