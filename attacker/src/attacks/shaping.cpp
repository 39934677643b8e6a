#include "shaping.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

void check_shaping(TableReader& r, const AttackConfig& a, const Scenario& s) {
  const int n = s.model->n();
  r.require(a.direction.size() == n && a.direction.norm() > 0.0, "direction",
            fmt::format("{} needs a non-zero state direction of {} entries", a.kind, n));
  r.require(a.knows.model && a.knows.kalman_gain, "knows",
            a.kind + " needs knows.model and knows.kalman_gain: it runs its own estimator copy");
  r.require(!a.knows.detector.empty() && a.knows.threshold, "knows",
            a.kind + " needs knows.detector and knows.threshold: it shapes that statistic");
}

ShapingAttack::ShapingAttack(const AttackContext& c, double surge_s)
    : op_(c.design.op),
      plant_(c.design.discrete),
      bias_(c.config.bias),
      surge_s_(surge_s),
      margin_(c.config.margin),
      knows_chi2_(c.config.knows.detector == "chi2") {
  const Scenario& s = c.scenario;
  const SystemDesign& d = c.design;
  time_varying_ = s.estimator.gain == KalmanGain::kTimeVarying;
  shadow_.emplace(plant_, s.estimator.W, s.estimator.V,
                  time_varying_ ? LinearObserver::Gain::kTimeVarying : LinearObserver::Gain::kFixed,
                  d.observer, s.estimator.x0 - op_.x, d.P0);
  M_fixed_ = d.observer.M;
  V_ = s.estimator.V;
  push_ = c.config.direction.normalized();
  const int p = plant_.p();
  if (knows_chi2_) {
    chi2_tau_ = chi_square_threshold(p, s.monitor.alpha);
  } else {
    const CusumDetector cusum(p, s.monitor.alpha, s.monitor.cusum_bias);
    cusum_b_ = cusum.bias();
    cusum_h_ = cusum.threshold();
  }
}

void ShapingAttack::shadow_predict(std::uint64_t k, const Vector& u_applied) {
  // Lost samples before k: the estimator bridges them with time updates, so does the copy
  // (with the input it is about to see; exact when nothing is lost upstream of the attacker).
  du_ = u_applied - op_.u;
  for (std::uint64_t j = shadow_k_ ? *shadow_k_ + 1 : 0; j < k; ++j) {
    if (j > 0) shadow_->predict(du_);
    shadow_->skip();
  }
  if (k > 0) shadow_->predict(du_);
  shadow_k_ = k;
}

double ShapingAttack::allowed_statistic() const {
  if (knows_chi2_) return margin_ * chi2_tau_;
  // CUSUM g' = max(0, g + z − b) stays at or under margin·h.
  return std::max(0.0, margin_ * cusum_h_ - cusum_g_ + cusum_b_);
}

void ShapingAttack::shaped_residual(double kappa) {
  // Each product into scratch in the order the expressions had: the same numbers, no heap.
  const Matrix& P = shadow_->P_prior();
  CP_.noalias() = plant_.C * P;
  S_.noalias() = CP_ * plant_.C.transpose();
  S_ += V_;
  S_ldlt_.compute(S_);
  if (time_varying_) {
    MT_ = S_ldlt_.solve(CP_);
    M_ = MT_.transpose();
  }
  const Matrix& M = time_varying_ ? M_ : M_fixed_;
  // max dᵀ M r subject to rᵀ S⁻¹ r ≤ κ: r = √κ · S Mᵀ d / √(dᵀ M S Mᵀ d).
  Mtd_.noalias() = M.transpose() * push_;
  r_.noalias() = S_ * Mtd_;
  Sinv_r_ = S_ldlt_.solve(r_);
  const double norm2 = r_.dot(Sinv_r_);
  if (!(norm2 > 1e-300)) {
    // The gain cannot move x̂ along d: spend the budget on the first output instead.
    r_.setZero();
    r_(0) = std::sqrt(S_(0, 0));
    r_ *= std::sqrt(kappa);
    return;
  }
  r_ *= std::sqrt(kappa / norm2);
}

void ShapingAttack::shadow_correct(const Vector& y) {
  dy_ = y - op_.y;
  const Innovation& innov = shadow_->correct(dy_);
  if (!cusum_h_) return;
  cusum_g_ = std::max(0.0, cusum_g_ + innov.z - cusum_b_);
  if (cusum_g_ > cusum_h_) cusum_g_ = 0.0;  // an alarm restarts the real detector too
}

AttackVerdict ShapingAttack::on_sensor(const AttackStep& step, Vector& y, Vector& u_applied) {
  shadow_predict(step.k, u_applied);
  if (step.on && step.t_s < surge_s_) {
    y += bias_;  // the surge: as much as it likes, for a short while
  } else if (step.on) {
    // y' = C x̂_{k|k−1} + r with the statistic held just under the known threshold.
    shaped_residual(allowed_statistic());
    Cx_.noalias() = plant_.C * shadow_->x_prior();
    y = op_.y + Cx_ + r_;
  }
  shadow_correct(y);
  return {};
}

}  // namespace ncs
