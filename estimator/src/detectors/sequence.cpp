#include <stdexcept>

#include "ncs/core/table_reader.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

SequenceDetector::SequenceDetector(int max_missing) : max_missing_(max_missing) {
  if (max_missing < 0) throw std::invalid_argument("sequence: max_missing must be >= 0");
}

bool SequenceDetector::update(const MonitorSample& s) {
  run_ += s.missed_before;
  stat_ = run_;
  const bool alarm = pending_ || run_ > static_cast<std::uint64_t>(max_missing_);
  run_ = 0;  // an in-order sample ends the run
  pending_ = false;
  return alarm;
}

bool SequenceDetector::on_tick(std::int64_t) {
  const bool alarm = pending_;
  pending_ = false;
  stat_ = run_;
  return alarm;
}

void SequenceDetector::on_discarded() {
  ++run_;
  if (run_ > static_cast<std::uint64_t>(max_missing_)) pending_ = true;
}

namespace {

// max_missing: the longest tolerated run of lost or stale samples.
void read_options(TableReader& r, Scenario& s) {
  s.monitor.max_missing = r.opt_int_in("max_missing", 0, 1000000).value_or(s.monitor.max_missing);
}

[[maybe_unused]] const bool kRegistered = detector_registry().add(
    "sequence", {read_options, [](const DetectorContext& c) -> std::unique_ptr<Detector> {
                   return std::make_unique<SequenceDetector>(c.config.max_missing);
                 }});

}  // namespace
}  // namespace ncs
