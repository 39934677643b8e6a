// takeover and surge: the attacker runs its own copy of the estimator and of the detector
// it knows, and replaces the measurements by ones whose residual keeps that detector's
// statistic just under its threshold while pushing x̂ along `direction` (surge first spends
// surge_s seconds on a plain offset). Not additive: the estimator runs open loop on them.
#pragma once

#include <Eigen/Cholesky>
#include <optional>

#include "ncs/attacker/attack.hpp"
#include "ncs/estimator/observer.hpp"

namespace ncs {

/// What both need: a state direction, the model and the gain (for the estimator copy), and
/// the detector and its threshold (to shape that statistic).
void check_shaping(TableReader& r, const AttackConfig& a, const Scenario& s);

class ShapingAttack final : public Attack {
 public:
  /// surge_s: how long the plain offset lasts before the shaping (0: takeover).
  ShapingAttack(const AttackContext& c, double surge_s);
  AttackVerdict on_sensor(const AttackStep& step, Vector& y, Vector& u_applied) override;

 private:
  void shadow_predict(std::uint64_t k, const Vector& u_applied);
  /// The residual for statistic κ into r_ (scratch members: nothing allocates per sample).
  void shaped_residual(double kappa);
  double allowed_statistic() const;
  void shadow_correct(const Vector& y);

  OperatingPoint op_;
  StateSpace plant_;  // the discrete linearisation
  Vector bias_;
  double surge_s_, margin_;
  bool knows_chi2_;
  std::optional<LinearObserver> shadow_;
  std::optional<std::uint64_t> shadow_k_;
  Vector du_, dy_;  // scratch: input and measurement off the operating point, sized once
  // shaped_residual's scratch: S = C P Cᵀ + V, its factor, the gain M (n×p), and vectors.
  Matrix CP_, S_, MT_, M_;
  Eigen::LDLT<Matrix> S_ldlt_;
  Vector Mtd_, r_, Sinv_r_, Cx_;
  Matrix M_fixed_, V_;
  bool time_varying_ = true;
  double chi2_tau_ = 0.0, cusum_b_ = 0.0, cusum_h_ = 0.0, cusum_g_ = 0.0;
  Vector push_;  // the direction in deviation coordinates, unit length
};

}  // namespace ncs
