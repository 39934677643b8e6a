#include "ncs/controller/state_feedback.hpp"

#include <cmath>
#include <stdexcept>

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
  const auto n = A.rows();
  if (Q.rows() != n || Q.cols() != n || R.rows() != B.cols() || R.cols() != B.cols())
    throw std::invalid_argument("watermark_cost_increase: Q or R has the wrong size");
  const Matrix F = A - B * d.K;
  // Discrete Lyapunov equation by its Kronecker form: the loop models are small.
  const Matrix I = Matrix::Identity(n * n, n * n);
  Matrix FkF(n * n, n * n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) FkF.block(i * n, j * n, n, n) = F(i, j) * F;
  const Matrix BBt = sigma * sigma * B * B.transpose();
  const Vector x = (I - FkF).partialPivLu().solve(Eigen::Map<const Vector>(BBt.data(), n * n));
  const Matrix X = Eigen::Map<const Matrix>(x.data(), n, n);
  return (Q * X).trace() + (R * d.K * X * d.K.transpose()).trace() + sigma * sigma * R.trace();
}

}  // namespace ncs
