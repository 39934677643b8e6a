// The hand-written limit for bench_sim (issue 14): the loop's work written as one plain
// function — plant step, sensor, steady Kalman update, χ² and CUSUM, saturated LQR,
// prediction, quadratic cost — with sizes fixed at compile time (Rows = 4 etc.) or
// dynamic (Eigen::Dynamic). Same design, same noise covariances and the same random
// number machinery (mt19937_64, Boost's ziggurat normal) as the project's loop, but no
// links, no recorder, no statistics beyond the cost and the alarm counts.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <boost/random/normal_distribution.hpp>
#include <cstdint>
#include <random>
#include <stdexcept>

#include "ncs/core/scenario.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/estimator/calibration.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs::bench {

struct ReferenceResult {
  std::uint64_t samples = 0;
  double cost = 0.0;  ///< mean of dxᵀ Q dx + duᵀ R du, as the project scores it
  std::uint64_t chi2_alarms = 0, cusum_alarms = 0;
};

/// N states, M inputs, P outputs (each a size or Eigen::Dynamic); the design must match.
template <int N, int M, int P>
class ReferenceLoop {
  using VecN = Eigen::Matrix<double, N, 1>;
  using VecM = Eigen::Matrix<double, M, 1>;
  using VecP = Eigen::Matrix<double, P, 1>;
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatNM = Eigen::Matrix<double, N, M>;
  using MatPN = Eigen::Matrix<double, P, N>;
  using MatNP = Eigen::Matrix<double, N, P>;
  using MatMN = Eigen::Matrix<double, M, N>;
  using MatMM = Eigen::Matrix<double, M, M>;
  using MatPP = Eigen::Matrix<double, P, P>;

 public:
  ReferenceLoop(const Scenario& s, const SystemDesign& d)
      : A_(d.discrete.A),
        B_(d.discrete.B),
        C_(d.discrete.C),
        K_(d.K),
        M_(d.observer.M),
        Q_(s.controller.Q),
        R_(s.controller.R) {
    const Eigen::Index n = A_.rows(), p = C_.rows();
    // Plain Cholesky: the reference is for positive definite W and V (the cart-pole's);
    // a singular one would give NaN noise and a meaningless time, so it is refused.
    const auto W = s.plant.W.llt(), V = s.plant.V.llt();
    if (W.info() != Eigen::Success || V.info() != Eigen::Success)
      throw std::invalid_argument("reference loop: W and V must be positive definite");
    Fw_ = MatNN(W.matrixL());
    Fv_ = MatPP(V.matrixL());
    const MatPP S = C_ * d.observer.P_prior * C_.transpose() + s.plant.V;
    Sinv_ = S.inverse();
    const int dof = static_cast<int>(p);
    chi2_threshold_ = chi_square_threshold(dof, s.monitor.alpha);
    const CusumDetector cusum(dof, s.monitor.alpha, s.monitor.cusum_bias);
    cusum_bias_ = cusum.bias();
    cusum_threshold_ = cusum.threshold();
    x0_ = s.plant.x0 - d.op.x;
    u_lo_ = s.plant.u_min - d.op.u;
    u_hi_ = s.plant.u_max - d.op.u;
    xi_n_.resize(n);
    xi_p_.resize(p);
  }

  ReferenceResult run(std::uint64_t samples, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    boost::random::normal_distribution<double> normal;
    VecN x = x0_, x_prior = VecN::Zero(x0_.rows()), x_post;
    VecM u = VecM::Zero(K_.rows());
    VecP y, r;
    double cost = 0.0, g = 0.0;
    ReferenceResult out;
    for (std::uint64_t k = 0; k < samples; ++k) {
      for (Eigen::Index i = 0; i < xi_p_.rows(); ++i) xi_p_(i) = normal(rng);
      y.noalias() = C_ * x;
      y.noalias() += Fv_ * xi_p_;
      r.noalias() = y - C_ * x_prior;
      const double z = r.dot(Sinv_ * r);
      x_post.noalias() = x_prior + M_ * r;
      out.chi2_alarms += z > chi2_threshold_;
      g = std::max(0.0, g + z - cusum_bias_);
      if (g > cusum_threshold_) {
        ++out.cusum_alarms;
        g = 0.0;
      }
      u.noalias() = -K_ * x_post;
      u = u.cwiseMax(u_lo_).cwiseMin(u_hi_);
      cost += x.dot(Q_ * x) + u.dot(R_ * u);
      x_prior.noalias() = A_ * x_post;
      x_prior.noalias() += B_ * u;
      for (Eigen::Index i = 0; i < xi_n_.rows(); ++i) xi_n_(i) = normal(rng);
      const VecN x_next = A_ * x + B_ * u + Fw_ * xi_n_;
      x = x_next;
    }
    out.samples = samples;
    out.cost = cost / static_cast<double>(samples);
    return out;
  }

 private:
  MatNN A_;
  MatNM B_;
  MatPN C_;
  MatMN K_;
  MatNP M_;
  MatNN Q_, Fw_;
  MatMM R_;
  MatPP Fv_, Sinv_;
  VecN x0_, xi_n_;
  VecM u_lo_, u_hi_;
  VecP xi_p_;
  double chi2_threshold_ = 0.0, cusum_bias_ = 0.0, cusum_threshold_ = 0.0;
};

}  // namespace ncs::bench
