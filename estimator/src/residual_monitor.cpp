#include "ncs/estimator/residual_monitor.hpp"

#include <memory>
#include <stdexcept>

namespace ncs {

ResidualMonitor::ResidualMonitor(const MonitorConfig& c, int dof, double Ts) {
  const DetectorContext context{c, dof, Ts};
  for (const auto& name : c.detectors) {
    const DetectorKind* kind = detector_registry().find(name);
    if (!kind)
      throw std::invalid_argument("monitor: unknown detector: " +
                                  unknown_name_message(name, detector_registry().names()));
    detectors_.push_back(kind->make(context));
  }
  alarms_.assign(detectors_.size(), false);
}

namespace {
MonitorConfig residual_only(double alpha, const std::vector<std::string>& kinds,
                            std::optional<double> cusum_bias) {
  MonitorConfig c;
  c.alpha = alpha;
  c.detectors = kinds;
  c.cusum_bias = cusum_bias;
  return c;
}
}  // namespace

ResidualMonitor::ResidualMonitor(int dof, double alpha, const std::vector<std::string>& kinds,
                                 std::optional<double> cusum_bias)
    : ResidualMonitor(residual_only(alpha, kinds, cusum_bias), dof, 0.0) {}

ResidualMonitor::ResidualMonitor(const ResidualMonitor& o) : alarms_(o.alarms_) {
  for (const auto& d : o.detectors_) detectors_.push_back(d->clone());
}

ResidualMonitor& ResidualMonitor::operator=(const ResidualMonitor& o) {
  if (this != &o) *this = ResidualMonitor(o);
  return *this;
}

bool ResidualMonitor::update(const MonitorSample& sample) {
  if (!sample.innovation) throw std::invalid_argument("monitor: a sample needs its innovation");
  bool any = false;
  for (std::size_t i = 0; i < detectors_.size(); ++i) {
    alarms_[i] = detectors_[i]->update(sample);
    any |= alarms_[i];
  }
  return any;
}

bool ResidualMonitor::update(const Innovation& innovation) {
  MonitorSample s;
  s.innovation = &innovation;
  return update(s);
}

bool ResidualMonitor::on_tick(std::int64_t now_ns) {
  bool any = false;
  for (std::size_t i = 0; i < detectors_.size(); ++i) {
    alarms_[i] = detectors_[i]->on_tick(now_ns);
    any |= alarms_[i];
  }
  return any;
}

void ResidualMonitor::on_discarded() {
  for (auto& d : detectors_) d->on_discarded();
}

void ResidualMonitor::on_auth_failure() {
  for (auto& d : detectors_) d->on_auth_failure();
}

void ResidualMonitor::on_deadline_missed() {
  for (auto& d : detectors_) d->on_deadline_missed();
}

}  // namespace ncs
