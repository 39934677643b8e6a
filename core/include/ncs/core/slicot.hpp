// C++ wrappers over the SLICOT routines the design toolkit relies on.
//
// Each wrapper validates sizes, sizes the workspace by the routine's documented
// formula, and turns INFO != 0 into ncs::NumericalError naming the routine and the
// meaning of INFO. Matrices are dimensionless here (units are the model's).
#pragma once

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

}  // namespace ncs::slicot
