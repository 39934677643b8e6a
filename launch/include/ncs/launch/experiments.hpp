// `ncs experiments`: runs every attack scenario of a folder in virtual time (and each
// sweep factor), checks each [expect] block and writes one markdown table of results.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

namespace ncs {

/// The heading of the seed-sweep section, the last of the file: the results test compares
/// everything before it (the seed runs take minutes) and checks the section is there.
inline constexpr const char* kSeedSectionHeading = "## Claims over seeds";

struct ExperimentsCommand {
  std::string dir = "scenarios/attacks";  ///< every *.toml in it, in name order
  std::string markdown;                   ///< write the results here (empty: stdout)
  bool quiet = false;                     ///< no per-run progress on stderr
  /// > 0: a section with each scenario's claims over seeds 1..seeds (seed_sweep.hpp), of
  /// `dir` and of every folder in seed_dirs; fails when a scenario's claims do not hold.
  std::uint64_t seeds = 0;
  std::vector<std::string> seed_dirs;
  unsigned jobs = 1;  ///< threads for the seed runs
};

/// kExitOk when every scenario met its expectations, kExitExpectationFailed otherwise,
/// kExitBadInput when a scenario does not load.
int run_experiments(const ExperimentsCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
