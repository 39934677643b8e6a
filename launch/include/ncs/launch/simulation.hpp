// `ncs sim`: plant, estimator with monitor, and controller in one process, virtual time.
#pragma once

#include <functional>
#include <ostream>
#include <string>

#include "ncs/estimator/estimator.hpp"
#include "ncs/launch/evaluation.hpp"
#include "ncs/plant/plant_simulator.hpp"

namespace ncs {

struct SimulationOptions {
  std::uint64_t seed = 1;
  std::ostream* timeseries_csv = nullptr;  ///< null: no time series (benchmarks)
};

/// What the attacker did to the samples it intercepted.
struct AttackCounters {
  std::uint64_t dropped = 0, held = 0, spoofed = 0;
  std::uint64_t rejected_sensor = 0;     ///< tampered sensor samples failing authentication
  std::uint64_t rejected_actuation = 0;  ///< the same on the actuation link
};

struct SimulationResult {
  RunEvaluator::Result score;
  nlohmann::json links;                  ///< name → counters and latency (link_json)
  nlohmann::json end_to_end_latency_us;  ///< sensor sample → plant applies its command
  EstimatorCounters estimator;
  PlantCounters plant;
  AttackCounters attack;
  double wall_time_s = 0.0;
};

/// summary.json's keys for the counters of the estimator and the plant.
nlohmann::json counters_json(const SimulationResult& r);

/// Runs the scenario for its duration, deterministically for a seed.
SimulationResult simulate(const Scenario& scenario, const SystemDesign& design,
                          const SimulationOptions& options);

/// The CSV header simulate() writes: time, k, x, x̂, y, u, per detector statistic and alarm.
std::string timeseries_header(const Scenario& scenario, const std::vector<std::string>& detectors);

}  // namespace ncs
