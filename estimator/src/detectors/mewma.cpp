#include <fmt/format.h>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

MewmaDetector::MewmaDetector(int dof, double alpha, double lambda)
    : cal_(mewma_calibration(dof, lambda, alpha)), lambda_(lambda), ewma_(Vector::Zero(dof)) {}

bool MewmaDetector::update(const MonitorSample& s) {
  const Innovation& in = *s.innovation;
  // Any square root of S_k whitens; the Cholesky factor is the cheapest.
  llt_.compute(in.S);
  if (llt_.info() != Eigen::Success) {
    ++unusable_;
    return false;
  }
  whitened_ = llt_.matrixL().solve(in.r);
  if (!whitened_.allFinite()) {
    ++unusable_;
    return false;
  }
  return update_whitened(whitened_);
}

bool MewmaDetector::update_whitened(const Vector& w) {
  const double a = 1.0 - lambda_;
  ewma_ = lambda_ * w + a * ewma_;
  decay2_ *= a * a;
  statistic_ = ewma_.squaredNorm() / (lambda_ / (2.0 - lambda_) * (1.0 - decay2_));
  if (statistic_ > cal_.threshold) {
    ewma_.setZero();  // restart, so alarms form a renewal process at rate ≈ α
    decay2_ = 1.0;
    return true;
  }
  return false;
}

void MewmaDetector::reset() {
  ewma_.setZero();
  decay2_ = 1.0;
  statistic_ = 0.0;
}

namespace {

// mewma_lambda: the EWMA weight of the newest sample, in (0, 1].
void read_options(TableReader& r, Scenario& s) {
  if (auto l = r.opt_double("mewma_lambda")) {
    if (!(*l > 0.0 && *l <= 1.0))
      r.fail(r.find("mewma_lambda"), "mewma_lambda", fmt::format("must be in (0, 1], got {}", *l));
    s.monitor.mewma_lambda = *l;
  }
}

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "mewma", {read_options, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
                return std::make_unique<MewmaDetector>(c.dof, c.config.alpha,
                                                       c.config.mewma_lambda);
              }});

}  // namespace
}  // namespace ncs
