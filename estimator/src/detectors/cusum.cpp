#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

CusumDetector::CusumDetector(int dof, double alpha, std::optional<double> bias)
    : bias_(bias.value_or(dof + std::sqrt(2.0 * dof))) {
  if (!(bias_ > dof)) {
    throw std::invalid_argument(
        fmt::format("cusum: bias {} must exceed the residual's mean {} or the statistic drifts up",
                    bias_, dof));
  }
  threshold_ = cusum_threshold_for_arl(dof, bias_, 1.0 / alpha);
}

bool CusumDetector::update(double z) {
  if (!std::isfinite(z)) {
    ++unusable_;
    return false;
  }
  sum_ = std::max(0.0, sum_ + z - bias_);
  statistic_ = sum_;
  if (sum_ > threshold_) {
    sum_ = 0.0;  // restart, so alarms form a renewal process at rate ≈ α
    return true;
  }
  return false;
}

namespace {

// cusum_bias: the reference b, above the residual's mean p or the statistic drifts up.
void read_options(TableReader& r, Scenario& s) {
  auto& mo = s.monitor;
  mo.cusum_bias = r.opt_double("cusum_bias");
  if (mo.cusum_bias && !(*mo.cusum_bias > s.model->p())) {
    r.fail(r.find("cusum_bias"), "cusum_bias",
           fmt::format("must exceed the residual's mean p = {} or the statistic drifts up, got {}",
                       s.model->p(), *mo.cusum_bias));
  }
}

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "cusum", {read_options, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
                return std::make_unique<CusumDetector>(c.dof, c.config.alpha, c.config.cusum_bias);
              }});

}  // namespace
}  // namespace ncs
