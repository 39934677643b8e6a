// The launcher's ears: every channel of a run into its LCM event log, and the loop's own
// samples into the RunRecorder that scores ncs sim too, with the hops' latencies.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <ncs/actuation_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <optional>
#include <string>
#include <vector>

#include "event_log.hpp"
#include "ncs/launch/evaluation.hpp"
#include "ncs/launch/run_recorder.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/run_clock.hpp"
#include "ncs/transport/sample_channel.hpp"

namespace ncs {

class RunListener {
 public:
  struct Hooks {
    std::function<void(const heartbeat_t&)> heartbeat;
    /// A command newer than any before reached the plant's side of the actuation link.
    std::function<void(std::uint64_t k)> command_heard;
    /// The event log could not be written (the message names the file and the cause);
    /// nothing more is logged.
    std::function<void(const std::string& message)> log_failed;
  };

  /// Subscribes on `bus`, which must authenticate (LcmBus::authenticate_with): heartbeats
  /// are taken from `processes` only, each signed by the process it names. `event_log`
  /// empty: no log, else a new file (never overwritten, no symbolic link followed) flushed
  /// every kLogFlushPeriodNs. Throws when it cannot be created. `speed`: the run's
  /// (RunClock), for the mirrors of CAN and DDS links, which time in wall time.
  RunListener(const Scenario& scenario, const SystemDesign& design, transport::EventLoop& loop,
              transport::LcmBus& bus, const std::string& event_log, std::ostream* csv,
              std::vector<std::string> processes, Hooks hooks, double speed);

  /// How often the event log is handed to the kernel: what a SIGKILL can lose [ns].
  static constexpr std::int64_t kLogFlushPeriodNs = 100'000'000;
  /// Flushes, syncs and closes the event log; false (after log_failed) when that failed.
  bool close_log();

  /// The run's clock, started at sample 0, once the run starts.
  void start(const transport::RunClock& clock) { clock_ = clock; }

  /// Scores what was heard (once, at the end); explains on `err` what it could not score.
  RunEvaluator::Result score(std::ostream& err);
  /// links.NAME: the sender's counters `link_counters(process, "link.NAME.")` with the
  /// latency and the count the launcher heard.
  nlohmann::json links(
      const std::function<LinkCounters(const char* process, const std::string& prefix)>&
          link_counters) const;
  nlohmann::json end_to_end_latency_us() const { return summary_us(end_to_end_); }

  std::uint64_t truths() const { return truths_; }
  std::uint64_t alarms() const { return alarms_; }
  std::uint64_t attack_messages() const { return attack_messages_; }
  std::uint64_t events_logged() const { return events_logged_; }
  std::optional<std::uint64_t> last_command_k() const { return last_actuation_k_; }

 private:
  void record(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  static void record_thunk(const lcm::ReceiveBuffer* rbuf, const std::string& channel, void* self) {
    static_cast<RunListener*>(self)->record(rbuf, channel);
  }
  void on_command_sent(const actuation_t& msg);

  const Scenario& scenario_;
  Hooks hooks_;
  void log_failure(const std::exception& e);
  std::unique_ptr<EventLogWriter> log_;
  std::uint64_t events_logged_ = 0;
  std::vector<std::unique_ptr<transport::SampleChannel>> mirrors_;  // links not on LCM
  RunRecorder recorder_;
  std::optional<transport::RunClock> clock_;
  std::uint64_t truths_ = 0, alarms_ = 0, malformed_ = 0, attack_messages_ = 0;
  // Samples heard per link (sensor, estimate, actuation); a CAN sample has no send time,
  // so these are not the latency recorders' counts.
  std::array<std::uint64_t, 3> heard_{};
  LatencyRecorder sensor_latency_, estimate_latency_, actuation_latency_, end_to_end_;
  std::optional<std::uint64_t> last_actuation_k_;
};

}  // namespace ncs
