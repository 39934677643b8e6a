// Symmetrising a covariance in place without Eigen's transpose aliasing.
#pragma once

#include "ncs/core/types.hpp"

namespace ncs {

/// X ← (X + Xᵀ)/2 in place for a square X, exactly symmetric. Not
/// `X = 0.5 * (X + X.transpose())`: Eigen does not guard transpose aliasing in a release
/// build, so that reads entries it has already overwritten and leaves X asymmetric, by a
/// quarter of the asymmetry it had.
inline void symmetrize(Matrix& X) {
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    for (Eigen::Index i = j + 1; i < X.rows(); ++i) X(i, j) = X(j, i) = 0.5 * (X(i, j) + X(j, i));
}

}  // namespace ncs
