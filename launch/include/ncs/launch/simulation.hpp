// `ncs sim`: plant, estimator with monitor, and controller in one process, virtual time.
#pragma once

#include <functional>
#include <ostream>
#include <string>

#include "ncs/launch/evaluation.hpp"

namespace ncs {

struct SimulationOptions {
  std::uint64_t seed = 1;
  std::ostream* timeseries_csv = nullptr;  ///< null: no time series (benchmarks)
};

struct SimulationResult {
  RunEvaluator::Result score;
  double wall_time_s = 0.0;
};

/// Runs the scenario for its duration, deterministically for a seed.
SimulationResult simulate(const Scenario& scenario, const SystemDesign& design,
                          const SimulationOptions& options);

/// The CSV header simulate() writes: time, k, x, x̂, y, u, per detector statistic and alarm.
std::string timeseries_header(const Scenario& scenario, const std::vector<std::string>& detectors);

}  // namespace ncs
