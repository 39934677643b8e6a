#include <cmath>

#include "ncs/estimator/detectors.hpp"

namespace ncs {

ChiSquareDetector::ChiSquareDetector(int dof, double alpha)
    : threshold_(chi_square_threshold(dof, alpha)) {}

bool ChiSquareDetector::update(double z) {
  if (!std::isfinite(z)) {
    ++unusable_;
    return false;
  }
  statistic_ = z;
  return statistic_ > threshold_;
}

namespace {

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "chi2", {nullptr, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
               return std::make_unique<ChiSquareDetector>(c.dof, c.config.alpha);
             }});

}  // namespace
}  // namespace ncs
