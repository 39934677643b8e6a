// The residual monitor: the scenario's detectors, built by name from detector_registry(),
// fed every accepted sample, tick and network event.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/estimator/detector.hpp"

namespace ncs {

/// Runs the configured detectors, by name from [monitor] detectors: chi2, cusum,
/// window_chi2, mewma, watermark, sequence, arrival, auth. alarms() has one flag per
/// detector, in that order, for the latest update or tick.
class ResidualMonitor {
 public:
  /// Ts: the sample period [s] (the arrival limit defaults to 5·Ts).
  ResidualMonitor(const MonitorConfig& config, int dof, double Ts);
  /// Residual detectors only, other settings at their defaults.
  ResidualMonitor(int dof, double alpha, const std::vector<std::string>& kinds,
                  std::optional<double> cusum_bias);
  /// One accepted sample (a lost sample feeds nothing). True when any detector alarms.
  bool update(const MonitorSample& sample);
  bool update(const Innovation& innovation);  ///< no watermark, no network information
  /// Time passes (now in the arrival clock): the network detectors check for silence.
  bool on_tick(std::int64_t now_ns);
  void on_discarded();
  void on_auth_failure();
  /// A transport deadline (DDS) passed without a sample: for the arrival detector.
  void on_deadline_missed();

  /// Copies carry every detector's state (an attacker's own copy of the monitor).
  ResidualMonitor(const ResidualMonitor& other);
  ResidualMonitor& operator=(const ResidualMonitor& other);
  ResidualMonitor(ResidualMonitor&&) = default;
  ResidualMonitor& operator=(ResidualMonitor&&) = default;

  const std::vector<std::unique_ptr<Detector>>& detectors() const { return detectors_; }
  const std::vector<bool>& alarms() const { return alarms_; }

 private:
  std::vector<std::unique_ptr<Detector>> detectors_;
  std::vector<bool> alarms_;
};

}  // namespace ncs
