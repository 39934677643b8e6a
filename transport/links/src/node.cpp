#include "ncs/transport/node.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <iostream>
#include <memory>
#include <ncs/control_t.hpp>
#include <ncs/heartbeat_t.hpp>

#include "ncs/transport/protocol.hpp"

namespace ncs::transport {

ProcessNode::ProcessNode(std::string name, EventLoop& loop, LcmBus& bus, RunClock& clock,
                         bool design_from_launcher)
    : name_(std::move(name)),
      loop_(loop),
      bus_(bus),
      clock_(clock),
      state_(ncs::heartbeat_t::STARTING),
      design_from_launcher_(design_from_launcher) {
  // Only the launcher's signed START and STOP count (a forged STOP stopped every process).
  bus_.subscribe_authenticated<ncs::control_t>(
      kControlChannel, {kLauncher}, [this](const ncs::control_t& c, const std::string&) {
        if (c.command == ncs::control_t::START && c.speed != clock_.speed()) {
          // A launcher on another clock (a process started by hand with another --speed):
          // running would put this process's samples on the wrong grid.
          if (!speed_refused_)
            std::cerr << fmt::format(
                "ncs-{}: refusing START at speed {} (this process runs at --speed {})\n", name_,
                c.speed, clock_.speed());
          speed_refused_ = true;
          return false;
        }
        if (c.command == ncs::control_t::START && state_ == ncs::heartbeat_t::READY) {
          state_ = ncs::heartbeat_t::RUNNING;
          clock_.start(c.t0_ns);
          beat();  // acknowledge at once, so the launcher stops repeating START
          if (on_start_) on_start_(c.t0_ns);
        } else if (c.command == ncs::control_t::STOP) {
          finish();
        } else if (c.command != ncs::control_t::START) {
          return false;  // no such command
        }
        return true;
      });
}

bool ProcessNode::running() const { return state_ == ncs::heartbeat_t::RUNNING; }

void ProcessNode::ready() {
  state_ = ncs::heartbeat_t::READY;
  beat();
  loop_.add_periodic(monotonic_ns() + kHeartbeatPeriodNs, kHeartbeatPeriodNs,
                     [this](std::uint64_t) { beat(); });
}

void ProcessNode::report_done() {
  state_ = ncs::heartbeat_t::DONE;
  beat();
}

void ProcessNode::finish() {
  // What was sent here before STOP is counted before DONE: each channel has its own port
  // and receive thread (LcmBus), so a sample sent before STOP can still be behind it.
  if (!bus_.handle_all_sent_before_now(10 * kHeartbeatPeriodNs))
    std::cerr << fmt::format(
        "ncs-{}: a port's fence did not come back within 1 s of STOP; DONE may leave out "
        "samples sent before it\n",
        name_);
  state_ = ncs::heartbeat_t::DONE;
  beat();
  loop_.stop();
}

void ProcessNode::beat() {
  ncs::heartbeat_t hb;
  hb.process = name_;
  hb.pid = static_cast<std::int32_t>(::getpid());
  hb.state = state_;
  hb.sent_ns = monotonic_ns();
  Counters all = counters_ ? counters_() : Counters{};
  bus_.authenticator()->append_counters(all);  // and what it refused on the control plane
  all.emplace_back("design.from_launcher", design_from_launcher_ ? 1 : 0);
  for (const auto& [name, value] : all) {
    hb.counter_name.push_back(name);
    hb.counter.push_back(value);
  }
  hb.ncounters = static_cast<std::int16_t>(hb.counter.size());
  bus_.publish_authenticated(kHeartbeatChannel, hb);
}

ImpairedPublisher::ImpairedPublisher(SampleChannel& channel, EventLoop& loop,
                                     const LinkConfig& link, std::uint64_t seed,
                                     const RunClock& clock)
    : channel_(channel),
      loop_(loop),
      clock_(clock),
      name_(link.name),
      link_(link.impair, seed, link.name) {}

void ImpairedPublisher::send(LinkSample sample, std::int64_t now_ns) {
  // The link runs on plant time (its delays, jitter and bandwidth are the scenario's).
  const auto d = link_.offer(clock_.plant_ns(now_ns), channel_.wire_bytes(sample));
  if (d.copies == 0) return;
  auto shared = std::make_shared<LinkMessage>(LinkMessage{std::move(sample), now_ns});
  for (int c = 0; c < d.copies; ++c) {
    const std::int64_t at = clock_.monotonic_at(d.delivery_ns[static_cast<std::size_t>(c)]);
    if (at <= now_ns) {
      channel_.send(*shared);
    } else {
      loop_.add_timer_at(at, [this, shared] { channel_.send(*shared); });
    }
  }
}

void ImpairedPublisher::append_counters(Counters& out) const {
  const auto& c = link_.counters();
  const std::string p = "link." + name_ + ".";
  out.emplace_back(p + "sent", static_cast<std::int64_t>(c.sent));
  out.emplace_back(p + "delivered", static_cast<std::int64_t>(c.delivered));
  out.emplace_back(p + "dropped", static_cast<std::int64_t>(c.dropped));
  out.emplace_back(p + "duplicated", static_cast<std::int64_t>(c.duplicated));
  out.emplace_back(p + "reordered", static_cast<std::int64_t>(c.reordered));
  out.emplace_back(p + "late", static_cast<std::int64_t>(c.late));
  channel_.append_counters(p, out);
}

}  // namespace ncs::transport
