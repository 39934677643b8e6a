// `ncs run`: plant, estimator and controller as separate processes over LCM, in real time,
// inside a private network namespace; the launcher records every channel and scores the run.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "ncs/launch/evaluation.hpp"

namespace ncs {

/// How the launcher keeps LCM traffic off the host network.
enum class NetworkIsolation {
  kNetworkNamespace,  ///< root: unshare(CLONE_NEWNET)
  kUserNamespace,     ///< unprivileged: unshare(CLONE_NEWUSER), then CLONE_NEWNET inside it
};

/// Human-readable name of `isolation`, for the "ncs run: network isolation: ..." line.
const char* describe(NetworkIsolation isolation);

/// Moves the calling process into a private network namespace with only a multicast
/// loopback: a plain network namespace when it can (root), otherwise an unprivileged user and
/// network namespace. Must be called while single-threaded, before any LCM instance, thread or
/// child exists (children inherit the namespace). Throws std::runtime_error saying why each
/// way failed; it never leaves the process on the host network without saying so.
NetworkIsolation isolate_network();

/// One line of /proc/self/{uid,gid}_map mapping `outside_id` to root inside: "0 <id> 1\n".
std::string id_map_line(std::uint64_t outside_id);

/// argv of one process: exe --scenario FILE --lcm-url URL [--speed X] (exe is argv[0]);
/// --speed only when `speed` is not 1, as the shortest text that reads back as `speed`.
std::vector<std::string> process_argv(const std::string& exe, const std::string& scenario_path,
                                      const std::string& lcm_url, double speed = 1.0);

/// The LCM URL of a run: `requested`, else LcmBus::kDefaultUrl (TTL 0, one host), or
/// ncs::dds::kMultiHostLcmUrl (TTL 1) when the scenario has [hosts].
std::string run_lcm_url(const Scenario& scenario, const std::string& requested);

/// For a scenario with [hosts] where `ncs run` cannot build the hosts itself (no root): the
/// command lines that start each process by hand on real hosts, grouped by host.
std::string manual_host_commands(const Scenario& scenario, const std::string& scenario_path,
                                 const std::string& lcm_url, double speed = 1.0);

/// Directory of the running executable (/proc/self/exe), where the ncs-* executables live.
std::string executable_directory();

struct RunOptions {
  std::string scenario_path;  ///< absolute path of the scenario file given to the children
  /// What the children must read there: the text the launcher's scenario and design came
  /// from. The design is handed to them tied to it; empty: each child solves its own.
  std::string scenario_text;
  std::string bin_dir;  ///< where ncs-<name> live (empty: executable_directory())
  std::string lcm_url;  ///< empty: LcmBus::kDefaultUrl
  /// Plant seconds per wall second (transport::RunClock): 20 runs a 600 s scenario in 30 s.
  /// Above 1 a run whose plant misses more than kMaxSpeedMissShare of its sample deadlines
  /// is stopped as one this machine cannot keep up with.
  double speed = 1.0;
  std::string event_log;  ///< LCM event log path, created new (empty: none)
  /// Run directory, for the DDS Security PKI (empty: the event log's directory, else ".").
  std::string run_dir;
  std::ostream* timeseries_csv = nullptr;
  std::int64_t ready_timeout_ns = 10'000'000'000;
  std::int64_t stop_grace_ns = 2'000'000'000;  ///< after STOP, before SIGTERM
  std::int64_t term_grace_ns = 1'000'000'000;  ///< after SIGTERM, before SIGKILL
  bool progress = true;                        ///< live progress line on `err`
  bool progress_in_place = false;              ///< err is a terminal: rewrite the line with '\r'
  /// false: start nothing and coordinate processes started by hand (manual_host_commands):
  /// wait for their READY, START them, record and score; [hosts] and the PKI are then the
  /// user's (give the launcher NCS_DDS_INTERFACE, and NCS_DDS_SECURITY_DIR with
  /// NCS_DDS_IDENTITY=launcher for a secured scenario). kill_at is ignored.
  bool spawn_processes = true;
  /// spawn_processes off: the run key file the hand-started processes' NCS_CONTROL_KEY_FILE
  /// names (mode 0600; empty: the launcher's own NCS_CONTROL_KEY_FILE). Spawned processes
  /// get a fresh random key through an inherited pipe instead.
  std::string control_key_file;
  /// Fault injection: SIGKILL process `first` at run time `second` [s] after t0.
  std::vector<std::pair<std::string, double>> kill_at;
};

/// The share of missed sample deadlines beyond which a run at --speed above 1 stops.
inline constexpr double kMaxSpeedMissShare = 0.01;
/// Misses a fast run may have regardless of the share (the first samples after START).
inline constexpr std::uint64_t kSpeedMissAllowance = 5;

struct RunResult {
  bool started = false;  ///< START was acknowledged by every process (else nothing is scored)
  RunEvaluator::Result score;
  nlohmann::json links;                  ///< name → counters (DONE heartbeats) and latency
  nlohmann::json end_to_end_latency_us;  ///< sensor sample → actuation received for it
  nlohmann::json processes;              ///< name → {exit_code, signal, counters, done}
  nlohmann::json counters;               ///< like ncs sim's "counters", from the heartbeats
  std::uint64_t deadline_misses = 0;
  std::uint64_t events_logged = 0;
  /// The authenticated control plane's verdicts: "launcher" (what it received, per reason),
  /// "channels" (the same per channel) and "processes" (each one's, from its heartbeats).
  nlohmann::json control_plane;
  double wall_time_s = 0.0;
  /// Everything that makes the run fail regardless of expectations, each already printed
  /// on `err` as "ncs run: ...": a process that did not start, was never READY, exited
  /// unexpectedly, went silent (no heartbeat for 5 periods) or reported DONE before the
  /// run's end, the plant that never reported DONE, a signal, an event log write failed.
  std::vector<std::string> errors;
};

/// Starts the processes, runs the handshake and the scenario in real time, stops them and
/// scores the run. Call isolate_network() first. Never leaves a child running; throws only
/// when the launcher itself cannot work (LCM, the log file), after stopping the children.
RunResult run_processes(const Scenario& scenario, const SystemDesign& design,
                        const RunOptions& options, std::ostream& err);

}  // namespace ncs
