// The `ncs` subcommands as library functions, so tests run them without a shell.
#pragma once

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace ncs {

/// Exit codes shared by every command.
enum ExitCode : int {
  kExitOk = 0,
  kExitExpectationFailed = 1,  ///< the run worked, its [expect] block did not hold
  kExitBadInput = 2,           ///< scenario or design refused; nothing ran
  kExitRuntimeError = 3,
  /// `ncs design`: the report is complete, but the nominal closed loop has an eigenvalue on
  /// or outside the unit circle (`ncs sim` and `ncs run` warn and still run it).
  kExitUnstableDesign = 4,
};

struct DesignCommand {
  std::string scenario;  ///< empty: the built-in default
  bool json = false;
  std::vector<std::string> set = {};  ///< "KEY=VALUE" overrides of scenario keys, in order
};
int run_design(const DesignCommand& cmd, std::ostream& out, std::ostream& err);

struct SimCommand {
  std::string scenario;  ///< empty: the built-in default
  std::optional<std::uint64_t> seed;
  std::string out_dir;  ///< empty: runs/<scenario name>
  bool quiet = false;
  bool force = false;      ///< replace an earlier run in out_dir (see RunDirectory)
  bool timeseries = true;  ///< false: no timeseries.csv (campaigns need only the summary)
  std::vector<std::string> set = {};  ///< "KEY=VALUE" overrides of scenario keys, in order
};
int run_sim(const SimCommand& cmd, std::ostream& out, std::ostream& err);

/// `ncs sim SCENARIO --seeds N`: seeds first_seed .. first_seed + seeds − 1 in virtual
/// time, no run directory; prints the share whose [expect] claims held and returns
/// kExitOk when it is at least kRequiredPassShare (seed_sweep.hpp).
struct SimSeedsCommand {
  std::string scenario;  ///< empty: the built-in default
  std::uint64_t first_seed = 1;
  std::uint64_t seeds = 0;
  unsigned jobs = 1;                  ///< threads
  bool quiet = false;                 ///< print only when the claims do not hold
  std::vector<std::string> set = {};  ///< "KEY=VALUE" overrides of scenario keys, in order
};
int run_sim_seeds(const SimSeedsCommand& cmd, std::ostream& out, std::ostream& err);

struct RunCommand {
  std::string scenario;  ///< empty: the built-in default
  std::string out_dir;   ///< empty: runs/<scenario name>
  std::string lcm_url;   ///< empty: LcmBus::kDefaultUrl
  std::string bin_dir;   ///< where the ncs-* executables are (empty: next to this executable)
  bool quiet = false;    ///< no score and no progress line
  bool force = false;    ///< replace an earlier run in out_dir (see RunDirectory)
  std::vector<std::string> kill;      ///< fault injection, each "NAME@SECONDS"
  bool timeseries = true;             ///< false: no timeseries.csv
  std::vector<std::string> set = {};  ///< "KEY=VALUE" overrides of scenario keys, in order
  double speed = 1.0;                 ///< plant seconds per wall second (RunOptions::speed)
};
/// Separate processes over LCM in real time, in a private network namespace; writes
/// summary.json, timeseries.csv, events.lcmlog and scenario.toml into the run directory.
/// kExitRuntimeError when a process fails to start, dies or the network cannot be isolated.
int run_run(const RunCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
