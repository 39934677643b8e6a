#include "ncs/controller/state_feedback.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "ncs/core/slicot.hpp"

namespace ncs {

StateFeedbackController::StateFeedbackController(const Scenario& s, const SystemDesign& d)
    : K_(d.K),
      x_target_(d.op.x),
      u_ff_(d.op.u),
      safe_u_(s.plant.safe_u.size() == d.op.u.size() ? s.plant.safe_u : d.op.u),
      reaction_(s.controller.on_alarm),
      hold_ns_(static_cast<std::int64_t>(std::llround(s.controller.alarm_hold_s * 1e9))),
      watermark_(s.controller.watermark_seed, s.controller.watermark_sigma,
                 static_cast<int>(d.op.u.size())) {
  if (s.controller.reference.size() > 0) {
    x_target_ += d.Nx * s.controller.reference;
    u_ff_ += d.Nu * s.controller.reference;
  }
  dx_.resize(K_.cols());
  cmd_.u = u_ff_;
  u_normal_ = u_ff_;
}

bool StateFeedbackController::reacting(std::int64_t t_ns) const {
  if (reaction_ == AlarmReaction::kIgnore) return false;
  if (channel_alarm_) return true;
  return last_alarm_ns_ && t_ns - *last_alarm_ns_ <= hold_ns_;
}

void StateFeedbackController::on_alarm(bool active, std::int64_t t_ns) {
  channel_alarm_ = active;
  if (active && (!last_alarm_ns_ || t_ns > *last_alarm_ns_)) last_alarm_ns_ = t_ns;
}

const Command& StateFeedbackController::on_estimate(const SampleHeader& h, const Vector& x_hat) {
  if (x_hat.size() != K_.cols())
    throw std::invalid_argument("controller: estimate has the wrong size");
  if ((h.flags & kFlagAlarm) && (!last_alarm_ns_ || h.t_ns > *last_alarm_ns_))
    last_alarm_ns_ = h.t_ns;
  if (reacting(h.t_ns)) return react(h);
  dx_ = x_hat - x_target_;
  cmd_.u.noalias() = u_ff_ - K_ * dx_;
  u_normal_ = cmd_.u;
  finish(h);
  return cmd_;
}

const Command& StateFeedbackController::react(const SampleHeader& h) {
  if (reacting(h.t_ns)) {
    cmd_.u = reaction_ == AlarmReaction::kSafe ? safe_u_ : u_normal_;
  } else {
    cmd_.u = u_normal_;
  }
  finish(h);
  return cmd_;
}

void StateFeedbackController::finish(const SampleHeader& h) {
  cmd_.header = h;
  // The excitation continues during a reaction: the watermark test then still sees
  // whether the measurements respond, and the alarm clears when the attack stops.
  if (watermark_.enabled()) {
    watermark_.excitation(h.k, e_);
    cmd_.u += e_;
  }
}

double watermark_cost_increase(const SystemDesign& d, const Matrix& Q, const Matrix& R,
                               double sigma) {
  const Matrix& A = d.discrete.A;
  const Matrix& B = d.discrete.B;
  const auto n = A.rows(), m = B.cols();
  if (Q.rows() != n || Q.cols() != n || R.rows() != m || R.cols() != m)
    throw std::invalid_argument("watermark_cost_increase: Q or R has the wrong size");
  // With a loop delay the e-driven part lives in z_k = (x_k, u_{k−1}, …, u_{k−q}).
  const DelayedZoh& dz = d.delayed;
  const bool delayed = dz.whole_periods > 0 || dz.fraction_s > 0.0;
  Matrix F = A, G = B;
  if (delayed) {
    const StateSpace aug = dz.augmented();
    F = aug.A;
    G = aug.B;
  }
  const auto N = F.rows();
  Matrix Kz = Matrix::Zero(m, N);
  Kz.leftCols(n) = d.K;
  const Matrix Fcl = F - G * Kz;
  // An unstable loop has no stationary price: the Stein solution would be no covariance.
  if (!is_stable(eigenvalues(Fcl), true)) return std::numeric_limits<double>::infinity();
  const Matrix Z = slicot::solve_stein(Fcl, sigma * sigma * G * G.transpose());
  // The cost charges the input applied over [t_k, t_{k+1}): u_{k−d} over its last Ts − τ,
  // u_{k−d−1} over its first τ; ū_k = H z_k + h₀ e_k, with u_k = −K x_k + e_k.
  const double share = delayed ? dz.fraction_s / dz.Ts : 0.0;
  const auto slot = [&](std::int64_t i) { return n + (i - 1) * m; };  // of u_{k−i}, i ≥ 1
  Matrix H = Matrix::Zero(m, N);
  double h0 = 0.0;
  const std::int64_t whole = delayed ? dz.whole_periods : 0;
  if (whole == 0) {
    h0 = 1.0 - share;
    H -= h0 * Kz;
  } else {
    H.middleCols(slot(whole), m) += (1.0 - share) * Matrix::Identity(m, m);
  }
  if (share > 0.0) H.middleCols(slot(whole + 1), m) += share * Matrix::Identity(m, m);
  return (Q * Z.topLeftCorner(n, n)).trace() + (R * H * Z * H.transpose()).trace() +
         h0 * h0 * sigma * sigma * R.trace();
}

}  // namespace ncs
