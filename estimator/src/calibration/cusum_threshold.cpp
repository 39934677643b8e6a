#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <tuple>

#include "ncs/core/state_space.hpp"
#include "ncs/estimator/calibration.hpp"

namespace ncs {

double chi_square_threshold(int dof, double alpha) {
  if (dof < 1) throw std::invalid_argument("chi-square detector: dof must be >= 1");
  if (!(alpha > 0.0 && alpha < 1.0)) throw std::invalid_argument("alpha must be in (0, 1)");
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared(dof), alpha));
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
  // log ARL is close to linear in h, so regula falsi on it (Illinois variant) takes 9 ARL
  // evaluations for the DC motor's (4 of them bracketing) where bisection took 21; each is
  // an LU of 201 × 201, and they were most of a small design's time. The bracket contract is bisection's: the result
  // hi has ARL(hi) ≥ target, and ARL < target within 1e-5 · hi below it.
  const double log_target = std::log(target_arl);
  auto f = [&](double h) { return std::log(cusum_average_run_length(cdf, b, h)) - log_target; };
  // At h = 0 the CUSUM alarms on the first X > b: ARL = 1 / P(X > b), no chain needed.
  double lo = 0.0, f_lo = -std::log1p(-cdf(b)) - log_target;
  double hi = 1.0, f_hi = f(hi);
  while (f_hi < 0.0) {
    lo = hi;
    f_lo = f_hi;
    hi *= 2.0;
    if (hi > 1e6) throw std::runtime_error("cusum: no threshold reaches the target run length");
    f_hi = f(hi);
  }
  if (f_lo >= 0.0) hi = lo;  // b alone reaches the target: h = 0 is the smallest
  int kept = 0;              // +1: hi was kept last time, −1: lo was
  for (int it = 0; it < 100 && hi - lo > 1e-5 * hi; ++it) {
    // Probes stay 0.4e-5 · hi inside the bracket: a root that close to an end is then
    // bracketed by the next probe, where regula falsi alone would creep up on it.
    const double inset = 0.4e-5 * hi;
    double h = hi - f_hi * (hi - lo) / (f_hi - f_lo);
    if (!std::isfinite(h)) h = 0.5 * (lo + hi);
    h = std::clamp(h, lo + inset, hi - inset);
    const double f_h = f(h);
    if (f_h < 0.0) {
      lo = h;
      f_lo = f_h;
      if (kept == 1) f_hi *= 0.5;  // Illinois: the end kept twice moves its weight
      kept = 1;
    } else {
      hi = h;
      f_hi = f_h;
      if (kept == -1) f_lo *= 0.5;
      kept = -1;
    }
  }
  cache.emplace(key, hi);
  return hi;
}

}  // namespace ncs
