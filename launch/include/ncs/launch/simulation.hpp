// `ncs sim`: the four nodes of `ncs run` in one process, in virtual time. A discrete-event
// loop carries their samples through the same ImpairedLink as the processes use and
// calls the same node cores; the same RunRecorder writes and scores the run.
#pragma once

#include <nlohmann/json.hpp>
#include <ostream>

#include "ncs/launch/evaluation.hpp"

namespace ncs {

struct SimulationOptions {
  std::uint64_t seed = 1;
  std::ostream* timeseries_csv = nullptr;  ///< null: no time series (benchmarks)
  /// The links, latency and counters of the result (a campaign row keeps none of them).
  bool summaries = true;
};

struct SimulationResult {
  RunEvaluator::Result score;
  nlohmann::json links;                  ///< name → counters and latency (link_json)
  nlohmann::json end_to_end_latency_us;  ///< sensor sample → plant applies its command
  nlohmann::json counters;  ///< node → counter → value, the names the processes report
  double wall_time_s = 0.0;
};

/// Runs the scenario for its duration, deterministically for a seed.
SimulationResult simulate(const Scenario& scenario, const SystemDesign& design,
                          const SimulationOptions& options);

}  // namespace ncs
