// Common linear-algebra aliases and the small header every component sees.
#pragma once

#include <Eigen/Dense>
#include <complex>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace ncs {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;
using Complex = std::complex<double>;
using ComplexVector = std::vector<Complex>;

/// Metadata that travels with every sample: components see this, never a wire type.
struct SampleHeader {
  std::uint64_t k = 0;      ///< sample index; t_k = k * Ts
  std::int64_t t_ns = 0;    ///< plant time of the sample [ns]
  std::uint32_t flags = 0;  ///< SampleFlags bits
};

enum SampleFlags : std::uint32_t {
  kFlagNone = 0,
  kFlagSaturated = 1u << 0,  ///< the plant clipped the applied input
  kFlagSafeInput = 1u << 1,  ///< the plant applied its safe input (actuation timeout)
  kFlagAlarm = 1u << 2,      ///< a detector was in alarm when this was produced
  /// The plant rejected actuation samples that failed authentication since its previous
  /// sample: how the estimator's network-level detector hears of an attack it cannot see.
  kFlagAuthFailure = 1u << 3,
};

/// Thrown when a design cannot work (unstabilisable pair, unplaceable poles, singular R...).
class DesignError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown by numerical kernels (SLICOT, LAPACK) when a routine reports failure.
class NumericalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace ncs
