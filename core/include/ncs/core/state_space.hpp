// State-space models ẋ = Ax + Bu, y = Cx + Du (continuous) or x⁺ = Ax + Bu (discrete).
#pragma once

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
