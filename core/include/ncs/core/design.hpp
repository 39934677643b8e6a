// Controller and observer design: discrete LQR, pole placement, Kalman and Luenberger
// observers, and the joint closed loop used for the separation check.
#pragma once

#include "ncs/core/analysis.hpp"
#include "ncs/core/scenario.hpp"  // MissingCommand
#include "ncs/core/state_space.hpp"

namespace ncs {

/// u = −K x with K from the discrete Riccati equation for J = Σ xᵀQx + uᵀRu.
struct LqrDesign {
  Matrix K;           ///< m×n state-feedback gain (u = −K x)
  Matrix X;           ///< Riccati solution (cost-to-go matrix)
  ComplexVector eig;  ///< eig(A − BK)
};

/// Refuses (DesignError) an unstabilisable (A, B) naming the mode, or R not positive definite.
/// `structure`, when given, is analyze_structure of the same model (computed once per design).
LqrDesign design_lqr(const StateSpace& discrete_model, const Matrix& Q, const Matrix& R,
                     const StructuralReport* structure = nullptr);

/// K with eig(A − BK) = poles (SB01BD; Ackermann's formula is the single-input cross-check).
Matrix place(const Matrix& A, const Matrix& B, const ComplexVector& poles, bool discrete);

/// Ackermann's formula K = e_nᵀ 𝒞⁻¹ φ(A) for a single input (B is n×1).
Matrix ackermann(const Matrix& A, const Matrix& B, const ComplexVector& poles);

/// Observer gains for a discrete model. The two gains are easy to confuse, so both are named:
///   predictor gain L:  x̂_{k+1|k} = A x̂_{k|k−1} + B u_k + L (y_k − C x̂_{k|k−1}),  eig(A − LC)
///   filter gain M:     x̂_{k|k}   = x̂_{k|k−1} + M (y_k − C x̂_{k|k−1}),            L = A M
struct ObserverDesign {
  Matrix L;           ///< predictor gain, n×p
  Matrix M;           ///< filter (measurement-update) gain, n×p
  Matrix P_prior;     ///< steady a-priori error covariance under the design's W and V
  ComplexVector eig;  ///< eig(A − LC): observer error dynamics
};

/// Steady-state Kalman filter from the dual Riccati equation. W: process noise covariance
/// (n×n, at Ts), V: measurement noise covariance (p×p, positive definite).
ObserverDesign design_kalman(const StateSpace& discrete_model, const Matrix& W, const Matrix& V,
                             const StructuralReport* structure = nullptr);

/// Luenberger observer with eig(A − LC) = poles, in filter form: M places the poles of
/// (A, CA) — eig(A − MCA) = eig(A − AMC) — so x̂_{k|k} exists even when A is singular.
/// P_prior is the observer's steady error covariance under W and V (for the monitor).
ObserverDesign design_luenberger(const StateSpace& discrete_model, const ComplexVector& poles,
                                 const Matrix& W, const Matrix& V,
                                 const StructuralReport* structure = nullptr);

/// Fixed point of P⁺ = A (I−MC) P (I−MC)ᵀ Aᵀ + A M V Mᵀ Aᵀ + W (any stabilising M).
Matrix steady_error_covariance(const Matrix& A, const Matrix& C, const Matrix& M, const Matrix& W,
                               const Matrix& V);

/// The noise-free closed loop of plant, filter-form observer and u = −K x̂_{k|k}, built from
/// the component equations in (x, x̂_{k|k−1}) and returned in (x, e = x − x̂_{k|k−1}).
Matrix joint_closed_loop(const StateSpace& discrete_model, const Matrix& K, const Matrix& M);

/// Solution X of the discrete Lyapunov equation X = F X Fᵀ + G (SLICOT SB03MD on the real
/// Schur form of F, O(n³)); F must be Schur stable. Symmetrised.
Matrix discrete_lyapunov(const Matrix& F, const Matrix& G);

/// The link arrivals the lossy loop's jump system assumes (long-run Bernoulli rates).
struct LoopArrivals {
  double sensor = 1.0;   ///< P(sensor sample k reaches the estimator)
  double command = 1.0;  ///< P(the command answering it reaches the plant)
  MissingCommand missing_command = MissingCommand::kHold;  ///< the plant's rule without one
};

/// The joint loop of plant, filter-form observer (fixed gain M) and u = −K x̂_{k|k}, with
/// process noise W and measurement noise V, each measurement arriving with probability
/// `sensor` and each command with probability `command` (independent Bernoulli). A lost
/// measurement brings no command. A period without its command gets the previous input
/// (hold) or u⁰ (zero); the estimator hears the actuation channel as the plant does, so it
/// predicts with the input the plant applied (Schenato's TCP-like case). In
/// z = (x, e = x − x̂_{k|k−1}, u_{k−1}): z⁺ = F z + G [w; v] with F, G drawn per sample from
/// {delivered: both arrived; undelivered: the command lost; lost: the measurement lost}.
struct StationaryCovariance {
  double arrival = 1.0;          ///< sensor arrival probability
  double command_arrival = 1.0;  ///< command arrival probability
  MissingCommand missing_command = MissingCommand::kHold;
  /// Spectral radius of E[F ⊗ F]: below 1 the loop is mean-square stable (for arrivals of
  /// 1, the square of the joint closed loop's spectral radius). Exact from the Kronecker
  /// form up to 2n+m = 20, by Arnoldi on X ↦ E[F X Fᵀ] above (residual 1e-10, and a
  /// Collatz–Wielandt bracket within 1e-6 where the Perron vector is positive definite).
  double mean_square_radius = 0.0;
  bool exists = false;  ///< mean-square stable: `joint` is the stationary second moment
  Matrix joint;         ///< (2n+m)² E[z zᵀ] in (x, e, u_{k−1}), model units²
  Matrix F_arrived, F_undelivered, F_lost;  ///< the jump system's matrices per mode
  Matrix G_arrived, G_undelivered, G_lost;
};
StationaryCovariance stationary_closed_loop_covariance(const StateSpace& discrete_model,
                                                       const Matrix& K, const Matrix& M,
                                                       const Matrix& W, const Matrix& V,
                                                       const LoopArrivals& arrivals);

struct SeparationCheck {
  ComplexVector eig_joint;  ///< eigenvalues of the 2n×2n joint matrix
  ComplexVector eig_union;  ///< eig(A − BK) ∪ eig(A − LC)
  double error = 0.0;       ///< largest matched distance between the two sets
};
/// `eig_controller`, when given, is eig(A − BK) already computed; observer.eig is used as
/// eig(A − LC).
SeparationCheck check_separation(const StateSpace& discrete_model, const Matrix& K,
                                 const ObserverDesign& observer,
                                 const ComplexVector* eig_controller = nullptr);

/// Map continuous poles s to z = e^{s Ts}.
ComplexVector poles_s_to_z(const ComplexVector& s, double Ts);

}  // namespace ncs
