#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <utility>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

ArrivalDetector::ArrivalDetector(double max_interarrival_s) : max_gap_s_(max_interarrival_s) {
  if (!(max_interarrival_s > 0.0))
    throw std::invalid_argument("arrival: max_interarrival_s must be > 0");
}

bool ArrivalDetector::update(const MonitorSample& s) {
  const bool had = last_ns_.has_value();
  stat_s_ = had ? static_cast<double>(s.arrival_ns - *last_ns_) * 1e-9 : 0.0;
  last_ns_ = s.arrival_ns;
  return (had && stat_s_ > max_gap_s_) || std::exchange(deadline_missed_, false);
}

bool ArrivalDetector::on_tick(std::int64_t now_ns) {
  if (!last_ns_) {
    last_ns_ = now_ns;  // nothing arrived yet: silence counts from the first tick
    stat_s_ = 0.0;
    return false;
  }
  stat_s_ = static_cast<double>(now_ns - *last_ns_) * 1e-9;
  return stat_s_ > max_gap_s_ || std::exchange(deadline_missed_, false);
}

void ArrivalDetector::reset() {
  last_ns_.reset();
  stat_s_ = 0.0;
  deadline_missed_ = false;
}

namespace {

// max_interarrival_s: the longest tolerated gap between samples [s], default 5·Ts.
void read_options(TableReader& r, Scenario& s) {
  auto& mo = s.monitor;
  mo.max_interarrival_s = 5.0 * s.plant.Ts;
  if (auto g = r.opt_seconds("max_interarrival_s")) {
    if (!(*g > 0.0)) {
      r.fail(r.find("max_interarrival_s"), "max_interarrival_s",
             fmt::format("must be > 0 [s], got {}", *g));
    }
    mo.max_interarrival_s = *g;
  }
}

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "arrival", {read_options, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
                  return std::make_unique<ArrivalDetector>(
                      c.config.max_interarrival_s > 0.0 ? c.config.max_interarrival_s : 5.0 * c.Ts);
                }});

}  // namespace
}  // namespace ncs
