// LCM instance with typed publish/subscribe that counts, per channel, what failed to decode.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "ncs/transport/control_auth.hpp"

namespace ncs::transport {

class EventLoop;

/// Per-channel totals since the bus was created. `received`, `decoded` and `decode_failures`
/// count deliveries to subscriptions (a datagram seen by two subscriptions counts twice);
/// received == decoded + decode_failures + auth_refused.
struct ChannelCounters {
  std::uint64_t received = 0;
  std::uint64_t decoded = 0;
  std::uint64_t decode_failures = 0;  ///< wrong fingerprint, truncated, trailing bytes
  /// An authenticated subscription's datagram refused before decoding (no or bad trailer,
  /// unknown sender, bad tag, replay); the authenticator counts each reason.
  std::uint64_t auth_refused = 0;
  std::uint64_t published = 0;
  std::uint64_t publish_failures = 0;  ///< encode or send failed
};

/// Ports a udpm bus uses above its URL's port: one per channel (lcm_port_offset).
inline constexpr int kLcmPortSpan = 38;

/// The port of `channel` above its bus URL's port, 1..kLcmPortSpan. LCM filters by channel
/// name only after a datagram has woken the receiving thread, so every channel has a port
/// of its own and a process wakes for the channels it subscribed to, not for every one on
/// the bus: the run protocol's channels at fixed offsets 1..6, any other (a link's) at 7 +
/// (FNV-1a of the name mod 32). Two names sharing a port cost wake-ups, never correctness.
int lcm_port_offset(std::string_view channel);

/// The URL `channel` travels on: a udpm `url` with its port moved by lcm_port_offset();
/// any other provider (memq, file) unchanged. Throws std::invalid_argument for a udpm URL
/// whose port is not a number or leaves no room for the span.
std::string lcm_channel_url(const std::string& url, std::string_view channel);

/// Owns the lcm::LCM instances of one URL, one per channel port in use (lcm_channel_url):
/// the protocol channels' opened by the constructor, a link's by its sample channel, any
/// other when first published or subscribed. Typed subscriptions decode the
/// datagram themselves, so a message that does not decode is counted instead of only
/// printed (the stock wrapper's behaviour). Single-threaded: use it from the thread that
/// runs the EventLoop it is attached to.
class LcmBus {
 public:
  /// Host-only multicast (TTL 0); on one host it needs 224.0.0.0/4 routed to a multicast lo.
  /// Channels use the ports above 7667 (kLcmPortSpan of them).
  static constexpr const char* kDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";
  /// LCM drops, without telling anyone, what arrives while a subscription's queue (30 by
  /// default) is full; a 100 ms scheduling stall at 500 messages/s needs 50.
  static constexpr int kSubscriptionQueueCapacity = 4096;

  /// Throws std::runtime_error naming the URL when LCM cannot start (e.g. no multicast
  /// route), std::invalid_argument for a udpm URL without room for its channels' ports.
  explicit LcmBus(const std::string& url = kDefaultUrl);
  /// Detaches from the loop it was attached to; that loop must still exist.
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  [[nodiscard]] const std::string& url() const { return url_; }
  /// Runs, when a message arrives on any channel subscribed to (now or later), the
  /// dispatch of that channel's port in `loop`.
  void attach(EventLoop& loop);
  void detach();
  /// Dispatches every message that reached a receiving port before this call, as a final
  /// drain. Each port has a receive thread of its own, which may not yet have queued what
  /// its socket holds, so without this there is no order between channels. Sends a fence
  /// datagram to itself on each port (channel NCS_FENCE_<pid>, 8 bytes: a random nonce;
  /// any other datagram there is a decode failure of that channel) and handles that
  /// port's messages until the fence is back; skips the port of a handler that calls it. Rethrows
  /// what a handler threw. False when a fence was not back within `timeout_ns` (some of what was
  /// sent before may be unhandled).
  bool handle_all_sent_before_now(std::int64_t timeout_ns);

  /// Opens `channel`'s port now (the protocol channels' in the constructor), so that the
  /// first send on it in a run creates no socket: a node is set up before its READY.
  void open_for_publishing(const std::string& channel);
  /// Encodes and sends `msg`; returns false (and counts publish_failures) on failure.
  template <class Msg>
  bool publish(const std::string& channel, const Msg& msg);
  /// Sends raw bytes as they are, e.g. a foreign or truncated datagram in a test.
  bool publish_bytes(const std::string& channel, const void* data, std::size_t size);

  /// Calls `handler` for each datagram on `channel` (a plain name: its port is chosen by
  /// name) that decodes as Msg and uses every byte; anything else only increments
  /// decode_failures.
  template <class Msg>
  void subscribe(const std::string& channel,
                 std::function<void(const Msg&, const lcm::ReceiveBuffer&)> handler);

  /// The control plane's signer and verifier (control_auth.hpp), not owned: it must outlive
  /// every authenticated publish and delivery. Without one, the *_authenticated calls throw.
  void authenticate_with(ControlAuthenticator* auth) { auth_ = auth; }
  [[nodiscard]] ControlAuthenticator* authenticator() const { return auth_; }

  /// Encodes `msg`, appends its trailer (sender, sequence number, tag) and sends it.
  template <class Msg>
  bool publish_authenticated(const std::string& channel, const Msg& msg);

  /// Calls `handler(msg, sender)` for each datagram on `channel` (a plain name) whose trailer
  /// verifies as one of `senders`', checked before its body is decoded, and whose body then
  /// decodes as Msg to its last byte. `handler` returns false for a message it finds
  /// malformed. Each datagram's verdict is counted by the authenticator, per reason.
  template <class Msg>
  void subscribe_authenticated(const std::string& channel, std::vector<std::string> senders,
                               std::function<bool(const Msg&, const std::string& sender)> handler);

  /// Counters for `channel` exactly as passed to publish/subscribe (zeros when unknown).
  [[nodiscard]] ChannelCounters counters(const std::string& channel) const;
  [[nodiscard]] const std::map<std::string, ChannelCounters>& all_counters() const {
    return counters_;
  }

  /// The instance that carries `channel`, receiving, for what this class does not wrap.
  lcm::LCM& lcm_for(const std::string& channel);
  /// Calls `handler(rbuf, channel, user)` for every datagram on any channel's port (a
  /// recorder of the whole bus), subscribed with `queue_capacity`.
  void subscribe_every_channel(void (*handler)(const lcm::ReceiveBuffer*, const std::string&,
                                               void*),
                               void* user, int queue_capacity = kSubscriptionQueueCapacity);

 private:
  // One lcm::LCM per channel port. Receiving once something subscribed on it: only then is
  // its receive thread started (LCM starts it with getFileno or subscribe).
  struct Port {
    std::string url;
    std::unique_ptr<lcm::LCM> lcm;
    bool receiving = false;
    bool fence_subscribed = false;
    std::uint64_t fence_nonce = 0;  // the current call's fence, random
    bool fence_back = false;
    ChannelCounters* fence_counters = nullptr;  // counters_[NCS_FENCE_<pid>]
  };
  struct EveryChannel {
    void (*handler)(const lcm::ReceiveBuffer*, const std::string&, void*);
    void* user;
    int queue_capacity;
  };

  // Heap-allocated so its address, given to LCM as the C callback's context, stays valid.
  struct RawSubscription {
    LcmBus* bus = nullptr;
    ChannelCounters* counters = nullptr;  // std::map nodes do not move
    // Decodes, counts decoded or decode_failures, and calls the handler when it decoded.
    std::function<void(const lcm::ReceiveBuffer&, ChannelCounters&)> deliver;
  };

  static void on_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                     RawSubscription* sub);
  void add_raw_subscription(
      const std::string& channel,
      std::function<void(const lcm::ReceiveBuffer&, ChannelCounters&)> deliver);

  Port& port_of(const std::string& channel);
  Port& open_port(const std::string& url);
  void start_receiving(Port& port);
  static void subscribe_every_channel_on(Port& port, const EveryChannel& every);
  void handle_ready(Port& port);

  std::string url_;
  std::map<std::string, Port> ports_;          // by URL
  std::map<std::string, Port*> channel_port_;  // by channel; map nodes do not move
  std::vector<EveryChannel> every_channel_;
  EventLoop* loop_ = nullptr;
  Port* dispatching_ = nullptr;  // the port whose handler is running, if any
  std::map<std::string, ChannelCounters> counters_;
  std::vector<std::unique_ptr<RawSubscription>> subscriptions_;
  std::vector<std::uint8_t> encode_buffer_;  // reused, so steady publishing does not allocate
  std::vector<std::uint8_t> sealed_buffer_;  // the same, with the trailer
  std::exception_ptr handler_error_;         // a handler must not throw through LCM's C frames
  ControlAuthenticator* auth_ = nullptr;

  ControlAuthenticator& require_authenticator(const std::string& channel) const;
  /// msg into encode_buffer_; false (and a publish failure counted) when it does not encode.
  template <class Msg>
  bool encode(const std::string& channel, const Msg& msg);
};

template <class Msg>
bool LcmBus::encode(const std::string& channel, const Msg& msg) {
  const int size = msg.getEncodedSize();
  encode_buffer_.resize(static_cast<std::size_t>(std::max(size, 0)));
  if (size >= 0 && msg.encode(encode_buffer_.data(), 0, size) == size) return true;
  ++counters_[channel].publish_failures;
  return false;
}

template <class Msg>
bool LcmBus::publish(const std::string& channel, const Msg& msg) {
  return encode(channel, msg) &&
         publish_bytes(channel, encode_buffer_.data(), encode_buffer_.size());
}

/// Decodes one whole datagram as Msg. False, and `out` unspecified, for a foreign
/// fingerprint, a truncated or padded datagram, or a length field that lies; it never reads
/// outside [data, data + size) (the generated decoders' string lengths are bounded below
/// at generation, cmake/patch_lcm_decoders.cmake).
template <class Msg>
bool decode_datagram(const void* data, std::size_t size, Msg& out) {
  if (size > static_cast<std::size_t>(std::numeric_limits<int>::max())) return false;
  const int length = static_cast<int>(size);
  try {
    return out.decode(data, 0, length) == length;
  } catch (const std::exception&) {
    return false;  // a negative array length makes the generated resize() throw
  }
}

template <class Msg>
bool LcmBus::publish_authenticated(const std::string& channel, const Msg& msg) {
  ControlAuthenticator& auth = require_authenticator(channel);
  if (!encode(channel, msg)) return false;
  auth.seal(channel, encode_buffer_, sealed_buffer_);
  return publish_bytes(channel, sealed_buffer_.data(), sealed_buffer_.size());
}

template <class Msg>
void LcmBus::subscribe_authenticated(
    const std::string& channel, std::vector<std::string> senders,
    std::function<bool(const Msg&, const std::string& sender)> handler) {
  ControlAuthenticator* auth = &require_authenticator(channel);
  add_raw_subscription(
      channel, [auth, channel, senders = std::move(senders), handler = std::move(handler)](
                   const lcm::ReceiveBuffer& rbuf, ChannelCounters& counters) {
        const auto* data = static_cast<const std::uint8_t*>(rbuf.data);
        std::string sender;
        std::size_t body = 0;
        const AuthVerdict v = auth->open(channel, data, rbuf.data_size, senders, sender, body);
        if (v != AuthVerdict::kAccepted) {
          ++counters.auth_refused;
          auth->count(channel, v);
          return;
        }
        Msg msg;
        if (!decode_datagram(data, body, msg)) {
          ++counters.decode_failures;
          auth->count(channel, AuthVerdict::kMalformed);
          return;
        }
        ++counters.decoded;
        // Counted before the handler runs, so a heartbeat it sends (DONE on STOP) includes it.
        auth->count(channel, AuthVerdict::kAccepted);
        if (!handler(msg, sender)) auth->recount_as_malformed(channel);
      });
}

template <class Msg>
void LcmBus::subscribe(const std::string& channel,
                       std::function<void(const Msg&, const lcm::ReceiveBuffer&)> handler) {
  add_raw_subscription(channel, [handler = std::move(handler)](const lcm::ReceiveBuffer& rbuf,
                                                               ChannelCounters& counters) {
    Msg msg;
    if (!decode_datagram(rbuf.data, rbuf.data_size, msg)) {
      ++counters.decode_failures;
      return;
    }
    ++counters.decoded;
    handler(msg, rbuf);
  });
}

}  // namespace ncs::transport
