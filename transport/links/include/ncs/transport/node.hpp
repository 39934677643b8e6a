// What every ncs-* process shares: the ready/start/stop handshake with the launcher, its
// heartbeats with counters, and sending over an impaired link in real time.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "ncs/core/impaired_link.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/links.hpp"
#include "ncs/transport/run_clock.hpp"

namespace ncs::transport {

/// The life cycle of protocol.hpp for one process.
class ProcessNode {
 public:
  /// `clock` is started at START; a START whose speed is not the clock's is refused.
  /// `design_from_launcher`: the process runs the design `ncs run` handed it (reported in
  /// its heartbeats as the counter design.from_launcher, 1 or 0).
  ProcessNode(std::string name, EventLoop& loop, LcmBus& bus, RunClock& clock,
              bool design_from_launcher = false);

  /// Called once, when START arrives, with the CLOCK_MONOTONIC time of sample 0 [ns]
  /// (the clock has started by then).
  void on_start(std::function<void(std::int64_t t0_ns)> f) { on_start_ = std::move(f); }
  /// The counters to report in heartbeats.
  void counters(std::function<Counters()> f) { counters_ = std::move(f); }
  /// Starts READY heartbeats: call after every subscription is in place.
  void ready();
  /// Reports DONE (the plant, after its last sample) but keeps serving until STOP, so
  /// late messages are still counted.
  void report_done();
  /// Reports DONE with the final counters and stops the loop (on STOP).
  void finish();
  bool running() const;

 private:
  void beat();

  std::string name_;
  EventLoop& loop_;
  LcmBus& bus_;
  RunClock& clock_;
  std::int8_t state_;
  bool speed_refused_ = false;  // said once on stderr
  bool design_from_launcher_ = false;
  std::function<void(std::int64_t)> on_start_;
  std::function<Counters()> counters_;
};

/// Sends samples over one link of the scenario, impaired at the sender: each copy goes on
/// the wire at its delivery time (an event-loop timer); sent_ns stays the send time. The
/// link's delays are plant time, so `clock` maps them to wall time (--speed).
class ImpairedPublisher {
 public:
  ImpairedPublisher(SampleChannel& channel, EventLoop& loop, const LinkConfig& link,
                    std::uint64_t seed, const RunClock& clock);

  /// Offers `sample` to the link at CLOCK_MONOTONIC `now_ns` [ns], its sent_ns stamp.
  void send(LinkSample sample, std::int64_t now_ns);
  const LinkCounters& link_counters() const { return link_.counters(); }
  /// "link.NAME.sent" ... and the channel's own counters, for heartbeats.
  void append_counters(Counters& out) const;

 private:
  SampleChannel& channel_;
  EventLoop& loop_;
  const RunClock& clock_;
  std::string name_;
  ImpairedLink link_;
};

}  // namespace ncs::transport
