// Structural tests: staircase (Kalman) ranks, PBH per eigenvalue, stabilisability, detectability.
#pragma once

#include <string>
#include <vector>

#include "ncs/core/types.hpp"

namespace ncs {

/// PBH test of one eigenvalue λ of A: rank [A − λI, B] and rank [A − λI; C].
struct ModeTest {
  Complex eigenvalue;
  bool stable = false;        ///< Re λ < 0 (continuous) or |λ| < 1 (discrete)
  int rank_controllable = 0;  ///< rank [A − λI, B]
  int rank_observable = 0;    ///< rank [A − λI; C]
  bool controllable = false;  ///< rank_controllable == n
  bool observable = false;    ///< rank_observable == n
};

struct StructuralReport {
  int n = 0;
  /// rank [B, AB, …, Aⁿ⁻¹B], computed as the controllable subspace's dimension from the
  /// orthogonal staircase form (the Krylov matrix itself is too ill-conditioned to rank).
  int rank_controllability = 0;
  int rank_observability = 0;  ///< rank [C; CA; …; CAⁿ⁻¹], by the staircase of (Aᵀ, Cᵀ)
  bool controllable = false;
  bool observable = false;
  bool stabilizable = false;    ///< every unstable mode controllable (PBH)
  bool detectable = false;      ///< every unstable mode observable (PBH)
  std::vector<ModeTest> modes;  ///< one row per eigenvalue of A (sorted)

  /// "mode λ = 2 (unstable) is unobservable: rank [A − λI; C] = 2 < 3", one per line.
  std::string describe_undetectable() const;
  std::string describe_unstabilizable() const;
};

Matrix controllability_matrix(const Matrix& A, const Matrix& B);
Matrix observability_matrix(const Matrix& A, const Matrix& C);

/// Numerical rank by SVD: singular values above rel_tol · σ_max count. The default
/// rel_tol < 0 means max(rows, cols) · ε (the LAPACK/MATLAB convention).
int numerical_rank(const Eigen::MatrixXcd& M, double rel_tol = -1.0);
int numerical_rank(const Matrix& M, double rel_tol = -1.0);

/// PBH ranks use a looser tolerance: λ is itself computed, so A − λ̂I is only
/// ε·cond(λ)-close to singular even for a mode that is exactly uncontrollable.
inline constexpr double kPbhRelativeTolerance = 1e-9;

/// O(n³) plus O(n·k³) for k uncontrollable (unobservable) modes: one staircase reduction
/// (SLICOT AB01ND) of (A, B) and of (Aᵀ, Cᵀ), then each eigenvalue's PBH ranks from the
/// uncontrollable (unobservable) block alone.
StructuralReport analyze_structure(const Matrix& A, const Matrix& B, const Matrix& C,
                                   bool discrete);

}  // namespace ncs
