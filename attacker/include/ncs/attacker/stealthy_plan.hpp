// The additive stealthy attack (Mo & Sinopoli 2010): y_a = y + a_k with a_k planned on the
// loop's deviation system so that the residual's deviation stays inside the known detector's
// budget, and the reachable bound per state that goes with it. States in model units.
//
// Deviation system (from the unattacked run with the same noise), z = (Δx, Δe), e = x − x̂⁻,
// driven by the residual's deviation Δr_k = C Δe_k + a_k while the attack is on:
//   Δx⁺ = (A − BK) Δx + BK Δe − BKM Δr,   Δe⁺ = A Δe − AM Δr,
// and by Δr = C Δe (a = 0) after it. Budget: ‖L⁻¹ Δr_k‖ ≤ δ with S = L Lᵀ the residual
// covariance, the same δ every sample. Then Δx_i(k) = Σ_j g_jᵀ Δr_j and, by Cauchy–Schwarz
// per sample, its largest value over all admissible sequences is δ Σ_j ‖Lᵀ g_j‖, reached by
// Δr_j = δ S g_j / ‖Lᵀ g_j‖: the bound is exact, and so is the attack that reaches it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ncs/core/system_design.hpp"

namespace ncs {

/// δ for the χ² detector: the non-centrality λ = δ² with P(χ²_p(λ) > τ) = alarm_rate, τ the
/// threshold at α (the whitened residual plus a deviation of norm δ is non-central χ²).
double chi2_deviation_budget(int dof, double alpha, double alarm_rate);
/// δ for the CUSUM detector with bias b: the constant deviation under which its in-control
/// average run length (Brook–Evans on non-central χ²_p(δ²) increments) is 1/alarm_rate.
double cusum_deviation_budget(int dof, double alpha, double bias, double alarm_rate);

struct StealthyPlan {
  std::string detector;     ///< the detector whose budget it keeps ("chi2" | "cusum")
  double alarm_rate = 0.0;  ///< that detector's per-sample alarm probability under the attack
  double delta = 0.0;       ///< ‖L⁻¹ Δr_k‖ at every attacked sample (dimensionless)
  Matrix S;                 ///< residual covariance C P⁻ Cᵀ + V (steady filter)
  std::uint64_t first = 0, window = 0;  ///< attack window [first, first + window) in samples
  /// Per state: the largest |Δx_i(k)| any admissible sequence reaches at any sample k from
  /// `first` to the end of the run (+inf when it overflows: an unbounded reachable set).
  Vector bound;
  std::vector<std::uint64_t> bound_sample;  ///< per state: the sample k where it is reached
  int target = 0;                           ///< the state the attack aims at
  std::vector<Vector> residual_deviation;   ///< Δr_j, j = 0..window−1, of the planned attack
  std::vector<Vector> injection;            ///< a_j = Δr_j − C Δe_j added to y at first + j
};

/// Plans the scenario's stealthy attack (kind "stealthy"); throws DesignError when the
/// residual covariance is not positive definite.
StealthyPlan plan_stealthy_attack(const Scenario& scenario, const SystemDesign& design);

}  // namespace ncs
