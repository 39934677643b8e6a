// Linear observer in filter form with covariance: Kalman (time-varying or steady gain)
// or Luenberger (fixed gain), with intermittent observations.
#pragma once

#include "ncs/core/design.hpp"

namespace ncs {

/// The residual of one measurement update: r_k = y_k − C x̂_{k|k−1}, S_k = C P_{k|k−1} Cᵀ + V.
struct Innovation {
  Vector r;
  Matrix S;
  double z = 0.0;  ///< r_kᵀ S_k⁻¹ r_k, χ²(p) under the nominal model
  int dof = 0;     ///< p
};

class LinearObserver {
 public:
  enum class Gain {
    kTimeVarying,  ///< M_k = P_{k|k−1} Cᵀ S_k⁻¹ (Kalman)
    kFixed,        ///< M fixed (steady Kalman or Luenberger); P still propagated for the monitor
  };

  /// All quantities in deviations from the operating point. W, V: the filter's noise model.
  LinearObserver(const StateSpace& discrete_model, const Matrix& W, const Matrix& V, Gain gain,
                 const ObserverDesign& design, const Vector& x0, const Matrix& P0);

  /// Time update k−1|k−1 → k|k−1 with the input held over [t_{k−1}, t_k).
  void predict(const Vector& u);
  /// The same when a command lands inside the period: u_end acted from the switch to t_k,
  /// u_start before it; x̂ = A x̂ + Γ₀ u_end + Γ₁ u_start (set_input_timing, default B, 0).
  void predict(const Vector& u_end, const Vector& u_start);
  /// Γ₀, Γ₁ of the delayed ZOH (DelayedZoh), both n×m; Γ₀ + Γ₁ is the period's B.
  void set_input_timing(const Matrix& Gamma0, const Matrix& Gamma1);
  /// Measurement update k|k−1 → k|k.
  const Innovation& correct(const Vector& y);
  /// No measurement at k (lost or discarded): x̂_{k|k} = x̂_{k|k−1}, P_{k|k} = P_{k|k−1}.
  void skip();

  const Vector& x_prior() const { return x_prior_; }
  const Vector& x_post() const { return x_post_; }
  const Matrix& P_prior() const { return P_prior_; }
  const Matrix& P_post() const { return P_post_; }
  /// True while the covariance sits at the steady fixed point (the cheap path).
  bool at_steady_state() const { return steady_; }

 private:
  void check_steady();
  void propagate_covariance();  // P_{k|k−1} from P_{k−1|k−1}; the input does not enter it

  StateSpace model_;  // the discrete model (A, B, C, D) the filter runs on
  Matrix W_, V_;
  Matrix Gamma0_,
      Gamma1_;  // input timing: Γ₀ on the command in effect at t_k, Γ₁ on the one before
  Gain gain_;
  Matrix M_ss_, P_prior_ss_, P_post_ss_, S_ss_;
  Eigen::LDLT<Matrix> S_ss_ldlt_;
  Vector x_prior_, x_post_;
  Matrix P_prior_, P_post_, M_;
  bool steady_ = false;
  Innovation innov_;
  // Scratch for the time-varying path, sized on first use, so a step allocates nothing.
  // A product X·Yᵀ is held row-major because Eigen's own temporary for it is: every sum is
  // then done in the order it was before the scratch, bit for bit.
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Matrix IMC_;
  Vector Sinv_r_;
  Matrix left_, CP_, MC_, MV_, Sinv_CP_;  // X·Y before ·Zᵀ: A P or (I − M C) P; C P; M V
  RowMajorMatrix outer_, outer_S_, outer_noise_;  // X·Y·Zᵀ: n×n, p×p, n×n
  Eigen::LDLT<Matrix> S_ldlt_;
};

}  // namespace ncs
