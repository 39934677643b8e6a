// `ncs sweep`: Monte Carlo campaigns. A grid over scenario keys (`--set KEY=V1,V2,...`)
// crossed with seeds, run in virtual time on every core, one JSON line per run in
// runs.jsonl (resumable: a rerun skips what is there), and per-cell aggregates with
// confidence intervals and ROC curves in cells.json and cells.csv. Shards of a campaign
// (`--shard K/N`) merge into the same files the whole campaign writes.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"

namespace ncs {

/// One key of the grid and its values, in the order given.
struct SweepAxis {
  std::string key;
  std::vector<ScenarioOverride> values;
};

/// What a campaign is: the scenario's text, the grid and the seeds. Two campaigns with
/// equal plans write equal runs.jsonl files (rows in run order), whatever the threads or
/// shards; run i is cell i / seeds with seed first_seed + i mod seeds.
struct SweepPlan {
  std::string scenario_source;  ///< the path given, or the built-in default's name
  std::string scenario_text;
  std::vector<SweepAxis> axes;
  std::uint64_t first_seed = 1, seeds = 0;
  std::uint64_t cells() const;
  std::uint64_t runs() const { return cells() * seeds; }
  /// The overrides of cell c (row-major: the last axis varies fastest).
  std::vector<ScenarioOverride> cell_overrides(std::uint64_t cell) const;
  nlohmann::json to_json() const;
  /// Refuses (std::invalid_argument naming the field) anything but what to_json writes.
  static SweepPlan from_json(const nlohmann::json& j);
  bool operator==(const SweepPlan&) const;
};

/// A slice of a campaign: runs i with i mod count = index − 1 (1-based index, "K/N").
struct SweepShard {
  std::uint64_t index = 1, count = 1;
  bool contains(std::uint64_t run) const { return run % count == index - 1; }
  /// Parses "K/N" with 1 <= K <= N; throws std::invalid_argument naming what is wrong.
  static SweepShard parse(const std::string& text);
};

struct SweepCommand {
  std::string scenario;          ///< empty: the built-in default
  std::vector<std::string> set;  ///< "KEY=V1,V2,..." each
  std::uint64_t first_seed = 1, seeds = 0;
  std::string out_dir;  ///< empty: sweeps/<scenario name>
  unsigned jobs = 1;
  std::optional<std::string> shard;  ///< "K/N"
  bool quiet = false;                ///< no progress line
  /// Submit as a Slurm array job of slurm_tasks shards (sbatch --wait with sbatch_args),
  /// each task running its shard into out_dir/shards/K, then merge them into out_dir.
  /// Every node must see out_dir and this executable under the same paths.
  bool slurm = false;
  std::uint64_t slurm_tasks = 0;  ///< 0: min(runs, kDefaultSlurmTasks)
  std::vector<std::string> sbatch_args = {};
};
inline constexpr std::uint64_t kDefaultSlurmTasks = 32;
/// Runs what runs.jsonl of out_dir lacks, then writes cells.json and cells.csv (for a
/// shard: runs.jsonl only; `ncs sweep merge` aggregates). Refuses an out_dir that holds a
/// different campaign.
int run_sweep(const SweepCommand& cmd, std::ostream& out, std::ostream& err);

struct SweepMergeCommand {
  std::vector<std::string> shard_dirs;
  std::string out_dir;
  std::string source_name = {};  ///< the merged plan's scenario_source (empty: the shards')
};
/// Joins the shards of one campaign (equal plans, every run exactly once) into out_dir.
int run_sweep_merge(const SweepMergeCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
