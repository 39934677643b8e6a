#include "ncs/estimator/observer.hpp"

#include <stdexcept>

#include "ncs/core/symmetrize.hpp"

namespace ncs {

namespace {
// P within this relative distance of the steady fixed point is taken as on it; the
// fixed point is reached geometrically, so this costs at most a few extra updates.
constexpr double kSteadyTolerance = 1e-12;
}  // namespace

LinearObserver::LinearObserver(const StateSpace& d, const Matrix& W, const Matrix& V, Gain gain,
                               const ObserverDesign& design, const Vector& x0, const Matrix& P0)
    : model_(d), W_(W), V_(V), gain_(gain), M_ss_(design.M), P_prior_ss_(design.P_prior) {
  const auto n = d.A.rows();
  if (x0.size() != n || P0.rows() != n || P0.cols() != n) {
    throw std::invalid_argument("observer: x0/P0 do not match the model size");
  }
  Gamma0_ = d.B;
  Gamma1_ = Matrix::Zero(d.B.rows(), d.B.cols());
  const Matrix IMC = Matrix::Identity(n, n) - M_ss_ * d.C;
  P_post_ss_ = IMC * P_prior_ss_ * IMC.transpose() + M_ss_ * V_ * M_ss_.transpose();
  S_ss_ = d.C * P_prior_ss_ * d.C.transpose() + V_;
  S_ss_ldlt_.compute(S_ss_);
  x_prior_ = x0;
  x_post_ = x0;
  P_prior_ = P0;
  P_post_ = P0;
  M_ = M_ss_;
  innov_.dof = static_cast<int>(d.C.rows());
  innov_.r.resize(d.C.rows());
  check_steady();
}

void LinearObserver::check_steady() {
  const double scale = std::max(1e-300, P_prior_ss_.cwiseAbs().maxCoeff());
  steady_ = (P_prior_ - P_prior_ss_).cwiseAbs().maxCoeff() <= kSteadyTolerance * scale;
  if (steady_) P_prior_ = P_prior_ss_;
}

void LinearObserver::set_input_timing(const Matrix& Gamma0, const Matrix& Gamma1) {
  if (Gamma0.rows() != model_.B.rows() || Gamma0.cols() != model_.B.cols() ||
      Gamma1.rows() != model_.B.rows() || Gamma1.cols() != model_.B.cols())
    throw std::invalid_argument("observer: Γ₀ and Γ₁ must have the size of B");
  Gamma0_ = Gamma0;
  Gamma1_ = Gamma1;
}

void LinearObserver::predict(const Vector& u) {
  x_prior_.noalias() = model_.A * x_post_;
  x_prior_.noalias() += model_.B * u;
  propagate_covariance();
}

void LinearObserver::predict(const Vector& u_end, const Vector& u_start) {
  x_prior_.noalias() = model_.A * x_post_;
  x_prior_.noalias() += Gamma0_ * u_end;
  x_prior_.noalias() += Gamma1_ * u_start;
  propagate_covariance();
}

void LinearObserver::propagate_covariance() {
  if (steady_) return;  // P_{k|k−1} stays at the fixed point
  left_.noalias() = model_.A * P_post_;
  outer_.noalias() = left_ * model_.A.transpose();
  P_prior_ = outer_ + W_;
  symmetrize(P_prior_);
  check_steady();
}

const Innovation& LinearObserver::correct(const Vector& y) {
  innov_.r.noalias() = y - model_.C * x_prior_;
  if (steady_) {
    innov_.S = S_ss_;
    Sinv_r_ = S_ss_ldlt_.solve(innov_.r);
    innov_.z = innov_.r.dot(Sinv_r_);
    x_post_.noalias() = x_prior_ + M_ss_ * innov_.r;
    P_post_ = P_post_ss_;
    return innov_;
  }
  CP_.noalias() = model_.C * P_prior_;  // also the gain's right-hand side
  outer_S_.noalias() = CP_ * model_.C.transpose();
  innov_.S = outer_S_ + V_;
  S_ldlt_.compute(innov_.S);
  Sinv_r_ = S_ldlt_.solve(innov_.r);
  innov_.z = innov_.r.dot(Sinv_r_);
  if (gain_ == Gain::kTimeVarying) {
    Sinv_CP_ = S_ldlt_.solve(CP_);
    M_ = Sinv_CP_.transpose();
  }
  x_post_.noalias() = x_prior_ + M_ * innov_.r;
  // Joseph form: right for any gain, and keeps P symmetric positive semi-definite.
  MC_.noalias() = M_ * model_.C;
  IMC_ = Matrix::Identity(model_.A.rows(), model_.A.rows()) - MC_;
  left_.noalias() = IMC_ * P_prior_;
  outer_.noalias() = left_ * IMC_.transpose();
  MV_.noalias() = M_ * V_;
  outer_noise_.noalias() = MV_ * M_.transpose();
  P_post_ = outer_ + outer_noise_;
  return innov_;
}

void LinearObserver::skip() {
  x_post_ = x_prior_;
  P_post_ = P_prior_;
  steady_ = false;  // the next prediction grows P away from the fixed point
}

}  // namespace ncs
