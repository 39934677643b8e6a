#include "ncs/estimator/detectors.hpp"

#include <fmt/format.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <tuple>

namespace ncs {

double chi_square_threshold(int dof, double alpha) {
  if (dof < 1) throw std::invalid_argument("chi-square detector: dof must be >= 1");
  if (!(alpha > 0.0 && alpha < 1.0)) throw std::invalid_argument("alpha must be in (0, 1)");
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared(dof), alpha));
}

ChiSquareDetector::ChiSquareDetector(int dof, double alpha)
    : tau_(chi_square_threshold(dof, alpha)) {}

bool ChiSquareDetector::update(double z) {
  z_ = z;
  return z_ > tau_;
}

double cusum_average_run_length(const std::function<double(double)>& cdf, double b, double h,
                                int states) {
  // State 0 is the atom g = 0; states 1..N are cells ((j−1)w, jw] of [0, h] represented
  // by their midpoints. ARL from g = 0 is the first entry of (I − R)⁻¹ 1.
  const int N = states;
  const double w = h / N;
  // From a midpoint (i − ½)w the edges of cell j sit at b + (j − i + ½)w: the chain only
  // needs the CDF at 2N + 1 points, F_edge[d] = F(b + (d − N + ½) w).
  std::vector<double> edge(static_cast<std::size_t>(2 * N + 1));
  for (int d = 0; d <= 2 * N; ++d) edge[static_cast<std::size_t>(d)] = cdf(b + (d - N + 0.5) * w);
  auto F = [&](int i, int j) {  // F(b − g_i + j w) for i ≥ 1
    return edge[static_cast<std::size_t>(j - i + N)];
  };
  Matrix IR = Matrix::Identity(N + 1, N + 1);
  for (int i = 0; i <= N; ++i) {
    double prev = i == 0 ? cdf(b) : F(i, 0);
    IR(i, 0) -= prev;
    for (int j = 1; j <= N; ++j) {
      const double cur = i == 0 ? cdf(b + j * w) : F(i, j);
      IR(i, j) -= cur - prev;
      prev = cur;
    }
  }
  const Vector arl = IR.partialPivLu().solve(Vector::Ones(N + 1));
  return arl(0);
}

double cusum_threshold_for_arl(int dof, double b, double target_arl) {
  // Thresholds are a pure function of (dof, b, ARL) and cost a few hundred LU solves:
  // compute each once per process.
  static std::mutex mu;
  static std::map<std::tuple<int, double, double>, double> cache;
  const std::lock_guard lock(mu);
  const auto key = std::make_tuple(dof, b, target_arl);
  if (auto it = cache.find(key); it != cache.end()) return it->second;

  const boost::math::chi_squared chi(dof);
  auto cdf = [&](double x) { return x <= 0.0 ? 0.0 : boost::math::cdf(chi, x); };
  double lo = 0.0, hi = 1.0;
  while (cusum_average_run_length(cdf, b, hi) < target_arl) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e6) throw std::runtime_error("cusum: no threshold reaches the target run length");
  }
  for (int it = 0; it < 60 && hi - lo > 1e-5 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (cusum_average_run_length(cdf, b, mid) < target_arl ? lo : hi) = mid;
  }
  cache.emplace(key, hi);
  return hi;
}

CusumDetector::CusumDetector(int dof, double alpha, std::optional<double> bias)
    : b_(bias.value_or(dof + std::sqrt(2.0 * dof))) {
  if (!(b_ > dof)) {
    throw std::invalid_argument(fmt::format(
        "cusum: bias {} must exceed the residual's mean {} or the statistic drifts up", b_, dof));
  }
  h_ = cusum_threshold_for_arl(dof, b_, 1.0 / alpha);
}

bool CusumDetector::update(double z) {
  g_ = std::max(0.0, g_ + z - b_);
  stat_ = g_;
  if (g_ > h_) {
    g_ = 0.0;  // restart, so alarms form a renewal process at rate ≈ α
    return true;
  }
  return false;
}

ResidualMonitor::ResidualMonitor(int dof, double alpha, const std::vector<std::string>& kinds,
                                 std::optional<double> cusum_bias) {
  for (const auto& k : kinds) {
    if (k == "chi2") {
      detectors_.push_back(std::make_unique<ChiSquareDetector>(dof, alpha));
    } else if (k == "cusum") {
      detectors_.push_back(std::make_unique<CusumDetector>(dof, alpha, cusum_bias));
    } else {
      throw std::invalid_argument("monitor: unknown detector '" + k + "'");
    }
  }
  alarms_.assign(detectors_.size(), false);
}

bool ResidualMonitor::update(const Innovation& innovation) {
  bool any = false;
  for (std::size_t i = 0; i < detectors_.size(); ++i) {
    alarms_[i] = detectors_[i]->update(innovation.z);
    any |= alarms_[i];
  }
  return any;
}

}  // namespace ncs
