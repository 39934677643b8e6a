// Seeded random streams: one independent stream per named consumer, reproducible per seed.
#pragma once

#include <boost/random/normal_distribution.hpp>
#include <cstdint>
#include <random>
#include <string_view>

#include "ncs/core/types.hpp"

namespace ncs {

/// A stream seeded from (run seed, stream name): adding a consumer never shifts the
/// numbers another consumer draws.
class RandomStream {
 public:
  RandomStream(std::uint64_t seed, std::string_view stream_name);

  double uniform();  ///< U[0, 1)
  double normal();   ///< N(0, 1)
  double exponential(double mean);
  bool bernoulli(double p);
  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
  // Boost's ziggurat: about 3x faster than libstdc++'s polar method, and the plant draws
  // n + p normals per sample.
  boost::random::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

/// Draws N(0, Σ) vectors; Σ may be singular (symmetric PSD), factored once.
class GaussianNoise {
 public:
  GaussianNoise() = default;
  explicit GaussianNoise(const Matrix& covariance);
  int dim() const { return static_cast<int>(factor_.rows()); }
  bool is_zero() const { return zero_; }
  /// out = F ξ with F Fᵀ = Σ, ξ ~ N(0, I); out must have dim() rows.
  void sample(RandomStream& rng, Vector& out);

 private:
  Matrix factor_;
  Vector diagonal_;  ///< set when Σ is diagonal: F = diag(√Σ_ii)
  Vector xi_;
  bool zero_ = true;
};

std::uint64_t derive_seed(std::uint64_t seed, std::string_view stream_name);

}  // namespace ncs
