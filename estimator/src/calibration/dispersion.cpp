#include <boost/math/distributions/normal.hpp>
#include <boost/random/normal_distribution.hpp>
#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <random>
#include <tuple>
#include <vector>

#include "ncs/estimator/calibration.hpp"

namespace ncs {

double window_chi2_dispersion(int dof, double alpha, int window) {
  if (window <= 1) return 1.0;
  static std::mutex mu;
  static std::map<std::tuple<int, double, int>, double> cache;
  const std::lock_guard lock(mu);
  const auto key = std::make_tuple(dof, alpha, window);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  // D = 1 + 2 Σ_{j<W} ρ_j from one long run; ρ_j beyond W − 1 are exactly 0. With 10⁶
  // samples the standard error of D is about 2√W/1000, far below what a test resolves.
  constexpr std::size_t kSamples = 1000000;
  const double tau = chi_square_threshold(dof * window, alpha);
  std::mt19937_64 rng(0x77696e646f77);
  boost::random::normal_distribution<double> normal;
  std::vector<double> z(kSamples);
  for (auto& v : z) {
    v = 0.0;
    for (int j = 0; j < dof; ++j) {
      const double x = normal(rng);
      v += x * x;
    }
  }
  std::vector<char> alarm(kSamples, 0);
  double sum = 0.0;
  const auto W = static_cast<std::size_t>(window);
  for (std::size_t k = 0; k < kSamples; ++k) {
    sum += z[k];
    if (k >= W) sum -= z[k - W];
    if (k + 1 >= W) alarm[k] = sum > tau;
  }
  const std::size_t first = W - 1, n = kSamples - first;
  double mean = 0.0;
  for (std::size_t k = first; k < kSamples; ++k) mean += alarm[k];
  mean /= static_cast<double>(n);
  const double var = mean * (1.0 - mean);
  double D = 1.0;
  for (std::size_t lag = 1; lag < W; ++lag) {
    double c = 0.0;
    for (std::size_t k = first; k + lag < kSamples; ++k) c += alarm[k] * alarm[k + lag];
    c = c / static_cast<double>(n - lag) - mean * mean;
    D += 2.0 * c / var;
  }
  cache.emplace(key, D);
  return D;
}

double watermark_dispersion(double alpha, int window) {
  if (window <= 1) return 1.0;
  const double h = -boost::math::quantile(boost::math::complement(boost::math::normal(), alpha));
  // P(T_k < h, T_{k+j} < h) = Φ(h)² + (1/2π) ∫_0^{asin ρ} exp(−h²/(1 + sin θ)) dθ
  // (Sheppard), integrated by Simpson's rule on a smooth integrand.
  auto orthant = [&](double rho) {
    const int N = 400;
    const double top = std::asin(rho), step = top / N;
    double acc = 0.0;
    for (int i = 0; i <= N; ++i) {
      const double f = std::exp(-h * h / (1.0 + std::sin(i * step)));
      acc += f * (i == 0 || i == N ? 1.0 : (i % 2 ? 4.0 : 2.0));
    }
    return alpha * alpha + acc * step / 3.0 / (2.0 * std::numbers::pi);
  };
  double D = 1.0;
  for (int j = 1; j < window; ++j) {
    const double rho = static_cast<double>(window - j) / window;
    D += 2.0 * (orthant(rho) - alpha * alpha) / (alpha * (1.0 - alpha));
  }
  return D;
}

}  // namespace ncs
