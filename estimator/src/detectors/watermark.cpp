#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <stdexcept>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

WatermarkDetector::WatermarkDetector(double alpha, int window)
    : z_alpha_(boost::math::quantile(boost::math::complement(boost::math::normal(), alpha))),
      dispersion_(watermark_dispersion(alpha, window)) {
  if (window < 1) throw std::invalid_argument("watermark: window must be >= 1");
  correlations_.assign(static_cast<std::size_t>(window), 0.0);
  variances_.assign(static_cast<std::size_t>(window), 0.0);
}

bool WatermarkDetector::update(const MonitorSample& s) {
  if (!s.watermark_response) return false;  // no excitation known for this sample
  const Innovation& in = *s.innovation;
  ldlt_.compute(in.S);
  Sinv_h_ = ldlt_.solve(*s.watermark_response);
  const double q = Sinv_h_.dot(in.r), v = Sinv_h_.dot(*s.watermark_response);
  if (ldlt_.info() != Eigen::Success || !ldlt_.isPositive() || !std::isfinite(q) ||
      !std::isfinite(v) || v < 0.0) {
    ++unusable_;
    return false;
  }
  return update(q, v);
}

bool WatermarkDetector::update(double q, double v) {
  correlation_sum_ += q - correlations_[next_];
  variance_sum_ += v - variances_[next_];
  correlations_[next_] = q;
  variances_[next_] = v;
  next_ = (next_ + 1) % correlations_.size();
  if (next_ == 0) {  // re-add once per lap: running sums drift by rounding
    correlation_sum_ = variance_sum_ = 0.0;
    for (std::size_t i = 0; i < correlations_.size(); ++i)
      correlation_sum_ += correlations_[i], variance_sum_ += variances_[i];
  }
  statistic_ = variance_sum_ > 0.0 ? correlation_sum_ / std::sqrt(variance_sum_) : 0.0;
  return statistic_ < -z_alpha_;
}

void WatermarkDetector::reset() {
  std::fill(correlations_.begin(), correlations_.end(), 0.0);
  std::fill(variances_.begin(), variances_.end(), 0.0);
  next_ = 0;
  correlation_sum_ = variance_sum_ = statistic_ = 0.0;
}

namespace {

// watermark_window: samples correlated (default: window); the test needs the controller's
// excitation, so listing it without watermark_sigma > 0 is refused.
void read_options(TableReader& r, Scenario& s) {
  auto& mo = s.monitor;
  const int window = r.opt_int_in("window", 1, 1000000).value_or(mo.window);
  mo.watermark_window = r.opt_int_in("watermark_window", 1, 1000000).value_or(window);
  const bool listed =
      std::find(mo.detectors.begin(), mo.detectors.end(), "watermark") != mo.detectors.end();
  if (listed && !(s.controller.watermark_sigma > 0.0)) {
    r.fail(r.find("detectors"), "detectors",
           "the watermark test needs an excitation: set [controller] watermark_sigma > 0");
  }
}

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "watermark", {read_options, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
                    const int w =
                        c.config.watermark_window > 0 ? c.config.watermark_window : c.config.window;
                    return std::make_unique<WatermarkDetector>(c.config.alpha, w);
                  }});

}  // namespace
}  // namespace ncs
