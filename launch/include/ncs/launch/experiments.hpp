// `ncs experiments`: a campaign (`ncs sweep`) of every attack scenario of a folder over
// seeds, and of each scenario's sweep factors, in virtual time; one markdown page of
// results in which every figure carries its number of seeds and its confidence interval.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

namespace ncs {

/// The heading of the seed-sweep section, the last of the file: the results test compares
/// everything before it (the seed runs take minutes) and checks the section is there.
inline constexpr const char* kSeedSectionHeading = "## Claims over seeds";

/// Seeds per campaign cell: a Wilson 95 % interval at most ±0.1 wide on a detection share.
inline constexpr std::uint64_t kDefaultCampaignSeeds = 100;

inline constexpr const char* kDefaultCampaignDir = "sweeps/experiments";

struct ExperimentsCommand {
  std::string dir = "scenarios/attacks";  ///< every *.toml in it, in name order
  std::string markdown;                   ///< write the results here (empty: stdout)
  bool quiet = false;                     ///< no per-run progress on stderr
  /// > 0: a section with each scenario's claims over seeds 1..seeds (seed_sweep.hpp), of
  /// `dir` and of every folder in seed_dirs; fails when a scenario's claims do not hold.
  std::uint64_t seeds = 0;
  std::vector<std::string> seed_dirs;
  unsigned jobs = 1;  ///< threads for the seed runs
  /// Seeds 1..campaign_seeds of every scenario and sweep factor, run as campaigns into
  /// campaign_dir/<file stem> and campaign_dir/<file stem>.scale (replaced each time;
  /// `ncs report` draws their figures).
  std::uint64_t campaign_seeds = kDefaultCampaignSeeds;
  std::string campaign_dir = kDefaultCampaignDir;
};

/// kExitOk when every scenario met its expectations, kExitExpectationFailed otherwise,
/// kExitBadInput when a scenario does not load.
int run_experiments(const ExperimentsCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
