#include "ncs/core/random.hpp"

#include <stdexcept>

#include "ncs/core/splitmix.hpp"

namespace ncs {

std::uint64_t derive_seed(std::uint64_t seed, std::string_view name) {
  // FNV-1a of the name, mixed with the seed by SplitMix64's finaliser.
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  return mix64(seed + kGoldenGamma * (h | 1));
}

RandomStream::RandomStream(std::uint64_t seed, std::string_view name)
    : engine_(derive_seed(seed, name)) {}

double RandomStream::uniform() { return uniform_(engine_); }
double RandomStream::normal() { return normal_(engine_); }
double RandomStream::exponential(double mean) {
  return std::exponential_distribution<double>(1.0 / mean)(engine_);
}
bool RandomStream::bernoulli(double p) { return p > 0.0 && uniform() < p; }

GaussianNoise::GaussianNoise(const Matrix& cov) {
  if (cov.rows() != cov.cols()) throw std::invalid_argument("covariance must be square");
  const auto n = cov.rows();
  zero_ = cov.isZero(0.0);
  xi_.resize(n);
  const Matrix off_diagonal = cov - Matrix(cov.diagonal().asDiagonal());
  if (off_diagonal.isZero(0.0) && (cov.diagonal().array() >= 0.0).all()) {
    diagonal_ = cov.diagonal().cwiseSqrt();  // the common case: independent components
    factor_ = diagonal_.asDiagonal();
    return;
  }
  // Eigen-decomposition tolerates PSD (singular) covariances where Cholesky would not.
  Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (cov + cov.transpose()));
  if (es.eigenvalues().minCoeff() <
      -1e-12 * std::max(1.0, es.eigenvalues().cwiseAbs().maxCoeff())) {
    throw std::invalid_argument("covariance is not positive semi-definite");
  }
  factor_ = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

void GaussianNoise::sample(RandomStream& rng, Vector& out) {
  if (zero_) {
    out.setZero(dim());
    return;
  }
  for (Eigen::Index i = 0; i < xi_.size(); ++i) xi_(i) = rng.normal();
  if (diagonal_.size() > 0) {
    out = diagonal_.cwiseProduct(xi_);
  } else {
    out.noalias() = factor_ * xi_;
  }
}

}  // namespace ncs
