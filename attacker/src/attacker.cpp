#include "ncs/attacker/attacker.hpp"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <cmath>

#include "ncs/estimator/detectors.hpp"

namespace ncs {

namespace {

constexpr std::size_t kCovertHistory = 64;

// The null vector [x; u] of the Rosenbrock matrix [zI − A, −B; C, D] at an invariant zero z:
// an input u·z^k from the state x·z^k leaves the output at zero.
Eigen::VectorXcd zero_direction(const StateSpace& d, Complex z) {
  const int n = d.n(), m = d.m(), p = d.p();
  Eigen::MatrixXcd R(n + p, n + m);
  R.topLeftCorner(n, n) = z * Eigen::MatrixXcd::Identity(n, n) - d.A.cast<Complex>();
  R.topRightCorner(n, m) = -d.B.cast<Complex>();
  R.bottomLeftCorner(p, n) = d.C.cast<Complex>();
  R.bottomRightCorner(p, m) = d.D.cast<Complex>();
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(R, Eigen::ComputeFullV);
  return svd.matrixV().col(n + m - 1);
}

}  // namespace

Attacker::Attacker(const Scenario& s, const SystemDesign& d)
    : a_(s.attack.value()), op_(d.op), d_(d.discrete), Ts_(s.plant.Ts) {
  std::tie(first_, last_) = s.attack_window();
  const int n = d_.n(), m = d_.m(), p = d_.p();
  dy_ = Vector::Zero(p);
  du_ = Vector::Zero(m);
  position_.spoofs = a_.spoofs();
  position_.sensor = a_.on_sensor_link();
  position_.actuation = a_.on_actuation_link();

  if (a_.kind == "stealthy" || a_.kind == "surge") {
    time_varying_ = s.estimator.gain == "time_varying";
    shadow_.emplace(
        d_, s.estimator.W, s.estimator.V,
        time_varying_ ? LinearObserver::Gain::kTimeVarying : LinearObserver::Gain::kFixed,
        d.observer, s.estimator.x0 - op_.x, d.P0);
    M_fixed_ = d.observer.M;
    V_ = s.estimator.V;
    push_ = a_.direction.normalized();
    if (a_.knows.detector == "chi2") {
      chi2_tau_ = chi_square_threshold(p, s.monitor.alpha);
    } else {
      const CusumDetector c(p, s.monitor.alpha, s.monitor.cusum_bias);
      cusum_b_ = c.bias();
      cusum_h_ = c.threshold();
    }
  }
  if (a_.kind == "replay") {
    const auto len = static_cast<std::uint64_t>(std::llround(a_.record_s / Ts_));
    record_first_ = first_ - std::min(first_, len);
    recorded_.reserve(first_ - record_first_);
  }
  if (a_.kind == "zero_dynamics") {
    if (d.invariant_zeros_discrete.empty())
      throw DesignError("zero_dynamics: the discrete plant has no invariant zeros");
    // The zero farthest out: on a non-minimum-phase plant it grows, and the state follows it.
    zero_ = d.invariant_zeros_discrete.front();
    for (const Complex& z : d.invariant_zeros_discrete)
      if (std::abs(z) > std::abs(*zero_)) zero_ = z;
    const Eigen::VectorXcd v = zero_direction(d_, *zero_);
    Eigen::VectorXcd u = v.tail(m);
    const double scale = u.cwiseAbs().maxCoeff();
    if (!(scale > 1e-12))
      throw DesignError("zero_dynamics: the zero's input direction is zero (a state-only zero)");
    u /= scale;
    // Rotate so the largest entry is real: the real trajectory Re(z^k u) then starts at u.
    Eigen::Index i;
    u.cwiseAbs().maxCoeff(&i);
    u *= std::conj(u(i)) / std::abs(u(i));
    zero_u_ = u.real();
    zero_u_im_ = u.imag();
  }
  if (a_.kind == "covert") {
    A_att_ = d_.A;
    B_att_ = (1.0 + a_.model_error) * d_.B;
    x_att_ = Vector::Zero(n);
    a_history_.assign(kCovertHistory, Vector::Zero(m));
    a_k_.assign(kCovertHistory, ~0ull);
  }
}

bool Attacker::authenticates_on(const LinkConfig& link) const {
  const bool secoc = link.transport == "can" && link.can.protection == CanProtection::kSecoc;
  return !secoc || a_.knows.keys;
}

void Attacker::shadow_predict(std::uint64_t k, const Vector& u_applied) {
  // Lost samples before k: the estimator bridges them with time updates, so does the copy
  // (with the input it is about to see; exact when nothing is lost upstream of the attacker).
  for (std::uint64_t j = shadow_k_ ? *shadow_k_ + 1 : 0; j < k; ++j) {
    if (j > 0) shadow_->predict(u_applied - op_.u);
    shadow_->skip();
  }
  if (k > 0) shadow_->predict(u_applied - op_.u);
  shadow_k_ = k;
}

double Attacker::allowed_statistic() const {
  if (a_.knows.detector == "chi2") return a_.margin * chi2_tau_;
  // CUSUM g' = max(0, g + z − b) stays at or under margin·h.
  return std::max(0.0, a_.margin * cusum_h_ - cusum_g_ + cusum_b_);
}

Vector Attacker::shaped_residual(double kappa) const {
  const Matrix& P = shadow_->P_prior();
  const Matrix S = d_.C * P * d_.C.transpose() + V_;
  const Matrix M = time_varying_ ? Matrix(S.ldlt().solve(d_.C * P).transpose()) : M_fixed_;
  // max dᵀ M r subject to rᵀ S⁻¹ r ≤ κ: r = √κ · S Mᵀ d / √(dᵀ M S Mᵀ d).
  Vector r = S * (M.transpose() * push_);
  const double norm2 = r.dot(S.ldlt().solve(r));
  if (!(norm2 > 1e-300)) {
    // The gain cannot move x̂ along d: spend the budget on the first output instead.
    r = Vector::Unit(d_.p(), 0) * std::sqrt(S(0, 0));
    return r * std::sqrt(kappa);
  }
  return r * std::sqrt(kappa / norm2);
}

void Attacker::shadow_correct(const Vector& y) {
  const Innovation& innov = shadow_->correct(y - op_.y);
  if (!cusum_h_) return;
  cusum_g_ = std::max(0.0, cusum_g_ + innov.z - cusum_b_);
  if (cusum_g_ > cusum_h_) cusum_g_ = 0.0;  // an alarm restarts the real detector too
}

AttackVerdict Attacker::on_sensor(const SampleHeader& h, Vector& y, Vector& u_applied) {
  AttackVerdict v;
  const std::uint64_t k = h.k;
  const bool on = active(k);
  dy_.setZero();
  const Vector y_in = y;
  const double t_att = static_cast<double>(k - std::min(k, first_)) * Ts_;  // time into the attack

  if (a_.kind == "replay") {
    if (k >= record_first_ && k < first_) recorded_.push_back(y);
    if (on && !recorded_.empty()) y = recorded_[(k - first_) % recorded_.size()];
  } else if (a_.kind == "bias" && on) {
    const double ramp = a_.ramp_in_s > 0.0 ? std::min(1.0, t_att / a_.ramp_in_s) : 1.0;
    y += ramp * a_.bias;
  } else if (a_.kind == "ramp" && on) {
    y += t_att * a_.slope;
  } else if (a_.kind == "stealthy" || a_.kind == "surge") {
    shadow_predict(k, u_applied);
    if (on && a_.kind == "surge" && t_att < a_.surge_s) {
      y += a_.bias;  // the surge: as much as it likes, for a short while
    } else if (on) {
      // y' = C x̂_{k|k−1} + r with the statistic held just under the known threshold.
      y = op_.y + d_.C * shadow_->x_prior() + shaped_residual(allowed_statistic());
    }
    shadow_correct(y);
  } else if (a_.kind == "covert") {
    // The estimator must see the loop as if the injection never happened: take its effect
    // out of y, and the injection out of the input the plant reports.
    if (k > 0) {
      const std::uint64_t j = k - 1;
      const Vector& a = a_k_[j % kCovertHistory] == j ? a_history_[j % kCovertHistory]
                                                      : Vector::Zero(d_.m()).eval();
      x_att_ = A_att_ * x_att_ + B_att_ * a;
      u_applied -= a;
    }
    y -= d_.C * x_att_;
  } else if ((a_.kind == "dos" || a_.kind == "delay") && on && a_.link == "sensor") {
    v.action = a_.kind == "dos" ? AttackVerdict::Action::kDrop : AttackVerdict::Action::kHold;
    v.hold_ns = static_cast<std::int64_t>(std::llround(a_.delay_s * 1e9));
    return v;
  }
  dy_ = y - y_in;
  v.tampered = dy_.cwiseAbs().maxCoeff() > 0.0 || (a_.kind == "covert" && k > 0 && on);
  if (position_.spoofs && v.tampered) v.action = AttackVerdict::Action::kSpoof;
  return v;
}

AttackVerdict Attacker::on_actuation(const SampleHeader& h, Vector& u) {
  AttackVerdict v;
  const std::uint64_t k = h.k;
  const bool on = active(k);
  du_.setZero();
  if ((a_.kind == "dos" || a_.kind == "delay") && a_.link == "actuation") {
    if (!on) return v;
    v.action = a_.kind == "dos" ? AttackVerdict::Action::kDrop : AttackVerdict::Action::kHold;
    v.hold_ns = static_cast<std::int64_t>(std::llround(a_.delay_s * 1e9));
    return v;
  }
  if (!on) return v;
  if (a_.kind == "zero_dynamics") {
    // a_j = magnitude · Re(z^j u₀), j samples into the attack.
    const Complex zj = std::pow(*zero_, static_cast<double>(k - first_));
    du_ = a_.magnitude * (zj.real() * zero_u_ - zj.imag() * zero_u_im_);
  } else if (a_.kind == "covert") {
    du_ = a_.bias;
    a_history_[k % kCovertHistory] = du_;
    a_k_[k % kCovertHistory] = k;
  }
  u += du_;
  v.tampered = du_.cwiseAbs().maxCoeff() > 0.0;
  if (position_.spoofs && v.tampered) v.action = AttackVerdict::Action::kSpoof;
  return v;
}

}  // namespace ncs
