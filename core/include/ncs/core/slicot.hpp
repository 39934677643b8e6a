// C++ wrappers over the SLICOT routines the design toolkit relies on.
//
// Each wrapper validates sizes, sizes the workspace by the routine's documented
// formula, and turns INFO != 0 into ncs::NumericalError naming the routine and the
// meaning of INFO. Matrices are dimensionless here (units are the model's).
#pragma once

#include <string>

#include "ncs/core/types.hpp"

namespace ncs::slicot {

enum class TimeDomain { kContinuous, kDiscrete };

/// Stabilising solution X of the algebraic Riccati equation (SB02OD, generalized Schur).
///   continuous: AᵀX + XA − XB R⁻¹ BᵀX + Q = 0
///   discrete:   AᵀXA − X − AᵀXB (R + BᵀXB)⁻¹ BᵀXA + Q = 0
/// Q (n×n) symmetric PSD, R (m×m) symmetric; R must be positive definite in the continuous
/// case and R + BᵀXB nonsingular in the discrete case. Throws NumericalError on failure.
struct RiccatiSolution {
  Matrix X;                               ///< stabilising solution, symmetric n×n
  ComplexVector closed_loop_eigenvalues;  ///< the n stable generalized eigenvalues
  double rcond = 0.0;  ///< reciprocal condition number of the U11 block (SB02OD RCOND)
};
RiccatiSolution solve_riccati(TimeDomain domain, const Matrix& A, const Matrix& B, const Matrix& Q,
                              const Matrix& R);

/// State feedback F such that eig(A + B F) equals `poles` (SB01BD, Varga's Schur method).
/// Note the sign: SB01BD returns F for A + BF; ncs::place returns K = −F for A − BK.
/// `poles` must be closed under conjugation; throws DesignError when the requested poles
/// cannot be assigned (uncontrollable modes that would have to move) and NumericalError
/// for other routine failures.
Matrix place_poles_sb01bd(TimeDomain domain, const Matrix& A, const Matrix& B,
                          const ComplexVector& poles);

/// Finite invariant zeros of the system pencil [A − λI, B; C, D] (AB08ND).
ComplexVector invariant_zeros(const Matrix& A, const Matrix& B, const Matrix& C, const Matrix& D);

/// e^{A t} via SLICOT MB05OD (Padé with scaling and squaring, with accuracy estimate).
Matrix matrix_exponential(const Matrix& A, double t);

/// The controllable part of (A, B) by the orthogonal staircase form (AB01ND, backward
/// stable, O(n³)): Zᵀ A Z = [A_c  *; 0  A_u], Zᵀ B = [B_c; 0] with (A_c, B_c) controllable.
/// `tol` bounds the reciprocal condition number below which a block counts as rank
/// deficient, relative to ‖[B, A]‖_F; 0 means AB01ND's default n²·ε.
struct ControllableSplit {
  int controllable_order = 0;  ///< NCONT, the dimension of the controllable subspace
  Matrix uncontrollable_block;  ///< A_u, (n − NCONT)²: its eigenvalues are the uncontrollable modes
};
ControllableSplit controllable_split(const Matrix& A, const Matrix& B, double tol = 0.0);

/// Solves the Stein (discrete Lyapunov) equation X = F X Fᵀ + Q for many Q with one real
/// Schur factorisation of F (DGEES; then SB03MD, Bartels–Stewart/Barraud, O(n³) per
/// solve). F must be Schur stable for X to be the stationary solution; Q symmetric. Throws
/// NumericalError when F has (almost) reciprocal eigenvalues.
class SteinSolver {
 public:
  explicit SteinSolver(const Matrix& F);
  Matrix solve(const Matrix& Q) const;  ///< symmetric X
  /// X = F X Gᵀ + R (discrete Sylvester, SB04PD) with G the matrix of `right`, on the
  /// Schur factors both solvers keep; R is rows(F)×rows(G).
  Matrix solve_sylvester(const SteinSolver& right, const Matrix& R) const;
  /// F's eigenvalues and spectral radius, from the Schur form the solver keeps.
  const ComplexVector& eigenvalues() const { return eigenvalues_; }
  double spectral_radius() const { return spectral_radius_; }

 private:
  Matrix schur_;  ///< S = Uᵀ F U, quasi-triangular
  Matrix basis_;  ///< U, orthogonal
  ComplexVector eigenvalues_;
  double spectral_radius_ = 0.0;
};

/// X = F X Fᵀ + Q by SteinSolver, for one right-hand side.
Matrix solve_stein(const Matrix& F, const Matrix& Q);

namespace detail {
/// What XERBLA last reported on this thread: the routine (blank-trimmed) and the position
/// of its illegal argument; empty when nothing was reported.
struct IllegalArgument {
  std::string routine;
  int argument = 0;
};
/// Returns the last report and clears it.
IllegalArgument take_illegal_argument();
}  // namespace detail

}  // namespace ncs::slicot
