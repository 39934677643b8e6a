// One end of a loop link (sensor, estimate or actuation) over its transport: LCM, CAN or
// DDS. Nodes and the attacker see only typed samples (link_sample.hpp); wire types stay
// inside each transport.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "ncs/core/counters.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/transport/link_sample.hpp"

namespace ncs::transport {

class EventLoop;
class LcmBus;

using Counters = CounterList;

/// The vector sizes a channel checks every received sample against.
struct SampleShape {
  int n = 0;  ///< states
  int m = 0;  ///< inputs
  int p = 0;  ///< outputs
};

/// The sizes of a sample's vectors in wire order: sensor (p, m), estimate (n, 0),
/// actuation (m, 0).
inline std::pair<std::size_t, std::size_t> vector_sizes(SampleKind kind, SampleShape shape) {
  const auto n = static_cast<std::size_t>(shape.n), m = static_cast<std::size_t>(shape.m),
             p = static_cast<std::size_t>(shape.p);
  switch (kind) {
    case SampleKind::kSensor:
      return {p, m};
    case SampleKind::kEstimate:
      return {n, 0};
    case SampleKind::kActuation:
      return {m, 0};
  }
  return {0, 0};
}

class SampleChannel {
 public:
  using Handler = std::function<void(const LinkMessage&)>;
  virtual ~SampleChannel() = default;

  /// The kind of sample this channel carries; every message sent or delivered holds it.
  [[nodiscard]] virtual SampleKind kind() const = 0;
  /// Puts one sample on the wire now (impairments are applied before, by ImpairedPublisher).
  /// Returns false, and counts it, when the transport refused it. The message must hold
  /// this channel's kind (std::invalid_argument otherwise: a programming error).
  virtual bool send(const LinkMessage& message) = 0;
  /// Calls `handler` for every well-formed sample received; anything else is counted and
  /// dropped. May be called more than once (every handler sees every sample).
  virtual void subscribe(Handler handler) = 0;
  /// Typed subscribe: `handler(const S&, std::int64_t sent_ns)` for a channel of S's kind.
  template <class S, class F>
  void on(F handler) {
    require_kind(kind_of_v<S>);
    subscribe([handler = std::move(handler)](const LinkMessage& m) {
      handler(std::get<S>(m.sample), m.sent_ns);
    });
  }
  /// Bytes the sample occupies on the wire, for a link's bandwidth cap (a CAN frame's
  /// stuffed bit length / 8, an LCM datagram's size, ...).
  [[nodiscard]] virtual std::size_t wire_bytes(const LinkSample& sample) const = 0;
  /// Samples that arrived but were not handed on: malformed (sizes, NaN), and for
  /// authenticated links failed or stale MACs. Nodes report it as their "malformed".
  [[nodiscard]] virtual std::uint64_t rejected() const = 0;
  /// Calls `handler` each time the transport's deadline QoS reports a period without a
  /// sample (DDS `deadline_s`). Transports without a deadline QoS (LCM, CAN) never call it.
  virtual void notify_deadline_missed(std::function<void()> handler) { (void)handler; }
  /// Transport-level counters ("malformed", "decode_failures", "auth_failures", ...), each
  /// name prefixed with `prefix`.
  virtual void append_counters(const std::string& prefix, Counters& out) const = 0;

 protected:
  /// Throws std::invalid_argument unless `kind` is this channel's.
  void require_kind(SampleKind kind) const;
};

/// What a transport may need to open a channel.
struct ChannelContext {
  const Scenario& scenario;
  EventLoop& loop;
  LcmBus& bus;
  /// Plant seconds per wall second (RunClock): scales what a transport times in wall time.
  double speed = 1.0;
};

}  // namespace ncs::transport
