// The run protocol every process speaks over LCM: channel names, the ready handshake and
// the counters each process reports.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"

namespace ncs::transport {

// Evaluation and control channels (the loop's own channels come from [links.NAME].channel).
inline constexpr const char* kTruthChannel = "NCS_TRUTH";          // truth_t, plant → scoring
inline constexpr const char* kResidualChannel = "NCS_RESIDUAL";    // residual_t, estimator →
inline constexpr const char* kHeartbeatChannel = "NCS_HEARTBEAT";  // heartbeat_t, all → launcher
inline constexpr const char* kControlChannel = "NCS_CONTROL";      // control_t, launcher → all
inline constexpr const char* kAttackChannel = "NCS_ATTACK";        // attack_t, attacker → scoring
inline constexpr const char* kFilterStepChannel =
    "NCS_FILTER_STEP";  // filter_step_t, estimator → scoring

// Handshake, with every step repeated until acknowledged (LCM is UDP):
//  1. each process publishes heartbeat READY every kHeartbeatPeriodNs once it has subscribed;
//  2. the launcher, once all are READY, publishes control START{t0_ns} every
//     kHeartbeatPeriodNs until every process reports RUNNING; t0 is at least
//     kStartLeadNs ahead, so sample 0 happens at the same instant for all;
//  3. the plant takes samples k = 0..N at t0 + k·Ts and then reports DONE;
//  4. the launcher publishes STOP; each process reports DONE with its final counters and
//     exits 0. A process also stops cleanly on SIGINT/SIGTERM.
inline constexpr std::int64_t kHeartbeatPeriodNs = 100'000'000;  // 100 ms
inline constexpr std::int64_t kStartLeadNs = 200'000'000;        // 200 ms
/// The plant's end-to-end latency (sample instant → command applied, wall ns) in its
/// counters once it is DONE: end_to_end.count, .p50_ns, .p99_ns, .max_ns, .bin.I.
inline constexpr const char* kEndToEndCounter = "end_to_end";

// Process names, as in heartbeat_t.process and as executables "ncs-<name>".
inline constexpr const char* kPlant = "plant";
inline constexpr const char* kEstimator = "estimator";
inline constexpr const char* kController = "controller";
inline constexpr const char* kAttacker = "attacker";
/// The launcher signs control_t as this sender.
inline constexpr const char* kLauncher = "launcher";

// The control plane is authenticated (control_auth.hpp): every control_t, heartbeat_t,
// truth_t, residual_t, filter_step_t and attack_t datagram ends in a trailer with its
// sender, a per-sender sequence number and an AES-128-CMAC under that sender's key, derived
// from a per-run key. The loop's own channels ([links.NAME].channel) carry no trailer.
//
// How a process gets its keys, out of band (never on the wire, never in the run directory):
//  - started by `ncs run`: an inherited pipe whose descriptor number is in
//    kControlKeyFdEnv; the launcher writes the process's keys into it and closes its end;
//  - started by hand (RunOptions::spawn_processes = false): kControlKeyFileEnv names a file
//    holding the run key (32 hex digits, read_key_file), owned by the user and not readable
//    by group or others (mode 0600 or stricter); the launcher gets the same file.
inline constexpr const char* kControlKeyFdEnv = "NCS_CONTROL_KEY_FD";
inline constexpr const char* kControlKeyFileEnv = "NCS_CONTROL_KEY_FILE";

// The design, solved once by `ncs run` (a process started by hand solves its own): an
// inherited sealed memory file (sealed_memory_file.hpp) whose descriptor number is in
// kDesignFdEnv, holding encode_design's bytes for the scenario text and seed the process
// is started with (design_codec.hpp); the process refuses bytes made for any other.
inline constexpr const char* kDesignFdEnv = "NCS_DESIGN_FD";

/// The senders whose authenticated messages `process` reads: the launcher's control_t,
/// and for the controller the estimator's residual_t. Their keys are handed to it too.
inline std::vector<std::string> control_senders_read_by(const std::string& process) {
  if (process == kController) return {kLauncher, kEstimator};
  return {kLauncher};
}

/// A link a man-in-the-middle attacker sits on: its sender publishes here, and only the
/// attacker forwards to the link's own channel (a compromised gateway between segments).
inline bool intercepted(const Scenario& s, const LinkConfig& link) {
  if (!s.attack || s.attack->spoofs()) return false;
  return &link == &s.links.sensor ? s.attack->on_sensor_link()
                                  : &link == &s.links.actuation && s.attack->on_actuation_link();
}
inline std::string upstream_channel(const LinkConfig& link) { return link.channel + "_UPSTREAM"; }
/// The channel the link's sender publishes on.
inline std::string sender_channel(const Scenario& s, const LinkConfig& link) {
  return intercepted(s, link) ? upstream_channel(link) : link.channel;
}

}  // namespace ncs::transport
