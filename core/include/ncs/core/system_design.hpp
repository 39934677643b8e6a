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
};

/// Builds the design; throws DesignError naming the offending mode or parameter.
SystemDesign design_system(const Scenario& scenario);

}  // namespace ncs
