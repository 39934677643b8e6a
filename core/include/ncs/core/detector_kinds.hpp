// Detectors register here by name (estimator/src/detectors/, one file each): how to read
// their own [monitor] keys and how to build them. Core reads scenarios; the estimator
// builds the detectors.
#pragma once

#include <functional>
#include <memory>

#include "ncs/core/registry.hpp"
#include "ncs/core/scenario.hpp"

namespace ncs {

class Detector;  // ncs/estimator/detector.hpp
class TableReader;

/// What a detector is built from: the monitor's settings, the residual's dimension p and
/// the sample period Ts [s].
struct DetectorContext {
  const MonitorConfig& config;
  int dof = 0;
  double Ts = 0.0;
};

struct DetectorKind {
  /// Reads the detector's own [monitor] keys into s.monitor. Runs for every registered
  /// detector, listed in `detectors` or not (its keys are valid either way); null when the
  /// detector has none. [plant], [controller] and `detectors` are read by then.
  std::function<void(TableReader& monitor, Scenario& s)> read;
  std::function<std::unique_ptr<Detector>(const DetectorContext&)> make;
};

/// Every detector by name; estimator/ fills it (each detector file registers itself).
Registry<DetectorKind>& detector_registry();

}  // namespace ncs
