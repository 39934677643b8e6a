#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

WindowChiSquareDetector::WindowChiSquareDetector(int dof, double alpha, int window)
    : dispersion_(window_chi2_dispersion(dof, alpha, window)) {
  if (window < 1) throw std::invalid_argument("window_chi2: window must be >= 1");
  thresholds_.reserve(static_cast<std::size_t>(window));
  for (int n = 1; n <= window; ++n) thresholds_.push_back(chi_square_threshold(dof * n, alpha));
  recent_z_.assign(static_cast<std::size_t>(window), 0.0);
}

double WindowChiSquareDetector::threshold() const {
  return thresholds_[fill_ == 0 ? thresholds_.size() - 1 : fill_ - 1];
}

bool WindowChiSquareDetector::update(double z) {
  if (!std::isfinite(z)) {
    ++unusable_;
    return false;
  }
  if (fill_ == recent_z_.size())
    sum_ -= recent_z_[next_];
  else
    ++fill_;
  recent_z_[next_] = z;
  sum_ += z;
  next_ = (next_ + 1) % recent_z_.size();
  // Running sums drift by rounding; re-add the window once per lap to stay exact.
  if (next_ == 0) {
    sum_ = 0.0;
    for (double v : recent_z_) sum_ += v;
  }
  return sum_ > threshold();
}

void WindowChiSquareDetector::reset() {
  std::fill(recent_z_.begin(), recent_z_.end(), 0.0);
  next_ = fill_ = 0;
  sum_ = 0.0;
}

namespace {

// window: samples summed (the watermark test's default window too).
void read_options(TableReader& r, Scenario& s) {
  s.monitor.window = r.opt_int_in("window", 1, 1000000).value_or(s.monitor.window);
}

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "window_chi2", {read_options, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
                      return std::make_unique<WindowChiSquareDetector>(c.dof, c.config.alpha,
                                                                       c.config.window);
                    }});

}  // namespace
}  // namespace ncs
