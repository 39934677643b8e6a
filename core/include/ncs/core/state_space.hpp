// State-space models ẋ = Ax + Bu, y = Cx + Du (continuous) or x⁺ = Ax + Bu (discrete).
#pragma once

#include <cstdint>
#include <string>

#include "ncs/core/types.hpp"

namespace ncs {

/// A linear time-invariant model. Ts == 0 means continuous time; Ts > 0 is the sample
/// period [s] of a discrete-time model. Units of x, u, y are the plant model's.
struct StateSpace {
  Matrix A, B, C, D;
  double Ts = 0.0;

  int n() const { return static_cast<int>(A.rows()); }
  int m() const { return static_cast<int>(B.cols()); }
  int p() const { return static_cast<int>(C.rows()); }
  bool discrete() const { return Ts > 0.0; }

  /// Throws std::invalid_argument naming the matrix whose size does not fit.
  void validate(const std::string& where = "model") const;
};

/// Zero-order-hold discretisation: A_d = e^{A Ts}, B_d = ∫₀^Ts e^{A s} ds B,
/// computed from the exponential of the block matrix [[A, B], [0, 0]] · Ts.
StateSpace discretize_zoh(const StateSpace& continuous, double Ts);

/// Exact ZOH of ẋ = Ax + Bu when each command lands `delay_s` after its sample instant
/// (Åström & Wittenmark, Computer-Controlled Systems, ch. 2). With delay = d·Ts + τ,
/// 0 ≤ τ < Ts, the input over [t_k, t_k + τ) is u_{k−d−1} and over [t_k + τ, t_{k+1})
/// it is u_{k−d}:
///   x_{k+1} = Φ x_k + Γ₀ u_{k−d} + Γ₁ u_{k−d−1},
///   Γ₀ = ∫₀^{Ts−τ} e^{As} ds B,   Γ₁ = e^{A(Ts−τ)} ∫₀^τ e^{As} ds B,   Γ₀ + Γ₁ = B_d.
/// A discrete model (x⁺ = Ax + Bu with the input in effect at the step) sees only the
/// whole periods: Γ₀ = B, Γ₁ = 0 and τ is ignored.
struct DelayedZoh {
  Matrix Phi, Gamma0, Gamma1;
  Matrix C, D;
  double Ts = 0.0;                 ///< sample period [s]
  double delay_s = 0.0;            ///< the whole delay d·Ts + τ [s]
  std::int64_t whole_periods = 0;  ///< d
  double fraction_s = 0.0;         ///< τ [s], 0 for a discrete model
  /// The input history the recursion needs: u_{k−1} … u_{k−q}, q = d (+1 when Γ₁ ≠ 0).
  std::int64_t past_inputs() const;
  /// The delay-free discrete system in z_k = (x_k, u_{k−1}, …, u_{k−q}): z⁺ = F z + G u_k,
  /// y_k = [C, 0…] z_k + D u(t_k) with D on the slot of the input in effect at t_k.
  /// Throws std::invalid_argument past kMaxAugmentedPastInputs slots.
  StateSpace augmented() const;
  static constexpr std::int64_t kMaxAugmentedPastInputs = 1024;
};

/// Throws std::invalid_argument when Ts ≤ 0 or the delay is negative or not finite.
DelayedZoh discretize_zoh_delayed(const StateSpace& model, double Ts, double delay_s);

/// e^{A t} (Eigen's MatrixFunctions, Padé with scaling and squaring).
Matrix expm(const Matrix& A, double t);

/// Eigenvalues of a real square matrix, sorted by (real, imag).
ComplexVector eigenvalues(const Matrix& A);

/// Is every eigenvalue strictly inside the stability region (Re < 0, or |λ| < 1)?
bool is_stable(const ComplexVector& eig, bool discrete);
bool is_stable_eigenvalue(Complex lambda, bool discrete);

/// Largest distance from each element of `a` to its nearest partner in `b`, after an
/// optimal one-to-one matching (sizes must agree). Used for eigenvalue-set comparisons.
double eigenvalue_set_distance(const ComplexVector& a, const ComplexVector& b);

/// "0.95", "-0.3±0.2i": a compact human form for reports and error messages.
std::string format_complex(Complex z, int precision = 6);

}  // namespace ncs
