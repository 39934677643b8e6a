// `ncs experiments`: runs every attack scenario of a folder in virtual time (and each
// sweep factor), checks each [expect] block and writes one markdown table of results.
#pragma once

#include <ostream>
#include <string>

namespace ncs {

struct ExperimentsCommand {
  std::string dir = "scenarios/attacks";  ///< every *.toml in it, in name order
  std::string markdown;                   ///< write the results here (empty: stdout)
  bool quiet = false;                     ///< no per-run progress on stderr
};

/// kExitOk when every scenario met its expectations, kExitExpectationFailed otherwise,
/// kExitBadInput when a scenario does not load.
int run_experiments(const ExperimentsCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
