#include "ncs/estimator/detector.hpp"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>

namespace ncs {

std::pair<double, double> false_alarm_rate_interval(const Detector& d, std::uint64_t n,
                                                    double alpha, double confidence) {
  if (n == 0) return {0.0, 1.0};
  const double z =
      boost::math::quantile(boost::math::complement(boost::math::normal(), (1 - confidence) / 2));
  const double half =
      z * std::sqrt(alpha * (1.0 - alpha) * d.alarm_dispersion() / static_cast<double>(n));
  return {std::max(0.0, alpha - half), std::min(1.0, alpha + half)};
}

}  // namespace ncs
