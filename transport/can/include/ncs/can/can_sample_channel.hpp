// SampleChannel over SocketCAN: one link's samples as frames on its interface (codec.hpp).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ncs/can/can_socket.hpp"
#include "ncs/can/codec.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/sample_channel.hpp"

namespace ncs::can {

class CanSampleChannel final : public transport::SampleChannel {
 public:
  /// Opens link.can.iface (throws naming the link and interface), reads the secoc key file,
  /// and registers the socket with `loop`. `period_ns` is the sample period Ts [ns]; `speed`
  /// is plant seconds per wall second (ncs run --speed).
  CanSampleChannel(const LinkConfig& link, transport::SampleKind kind, transport::SampleShape shape,
                   std::int64_t period_ns, transport::EventLoop& loop, double speed = 1.0);
  ~CanSampleChannel() override;
  CanSampleChannel(const CanSampleChannel&) = delete;
  CanSampleChannel& operator=(const CanSampleChannel&) = delete;

  [[nodiscard]] transport::SampleKind kind() const override { return encoder_.layout().kind(); }
  /// Throws std::invalid_argument for a sample of another kind or size.
  bool send(const transport::LinkMessage& message) override;
  void subscribe(Handler handler) override;
  /// Worst-case stuffed bits of the sample's frames / 8, rounded up [bytes].
  [[nodiscard]] std::size_t wire_bytes(const transport::LinkSample& sample) const override;
  [[nodiscard]] std::uint64_t rejected() const override;
  void append_counters(const std::string& prefix, transport::Counters& out) const override;

  /// Reads every queued frame now (the event loop calls this when the socket is readable).
  void drain();
  [[nodiscard]] const CanSocket& socket() const { return socket_; }
  /// Per-verdict totals, indexed by FrameVerdict.
  [[nodiscard]] std::uint64_t verdicts(FrameVerdict v) const {
    return verdicts_[static_cast<std::size_t>(v)];
  }
  /// Kernel receive timestamp of the last frame that completed a sample (CLOCK_REALTIME) [ns].
  [[nodiscard]] std::int64_t last_sample_timestamp_ns() const { return last_timestamp_ns_; }

 private:
  std::string link_name_;
  transport::EventLoop& loop_;
  CanSocket socket_;
  Encoder encoder_;
  Decoder decoder_;
  std::vector<Handler> handlers_;
  std::uint64_t send_failures_ = 0;
  std::uint64_t verdicts_[9] = {};
  std::int64_t last_timestamp_ns_ = 0;
  // CLOCK_MONOTONIC at construction [ns]: a process opens its links before the run's START,
  // so t0 is later and speed·(now - opened_ns_) bounds the plant time from above (SecOC
  // resync).
  std::int64_t opened_ns_ = 0;
  double speed_ = 1.0;
};

/// Id offset of a link's upstream block: where the sender of an intercepted link transmits,
/// and only the man-in-the-middle gateway forwards to the link's own ids.
inline constexpr std::uint32_t kUpstreamIdOffset = 0x400;

/// Bytes (stuffed bits / 8) of the frames one `kind` sample takes on `link`, for its
/// bandwidth cap; reads the link's key file for a SecOC link.
std::size_t can_wire_bytes(const LinkConfig& link, transport::SampleKind kind,
                           transport::SampleShape shape);

/// The factory branch of open_sample_channel() for transport = "can". A `channel_override`
/// other than the link's own channel (the attacker's upstream channel) moves the link to its
/// upstream id block, base_id + kUpstreamIdOffset, on the same interface.
std::unique_ptr<transport::SampleChannel> open_can_sample_channel(
    const LinkConfig& link, transport::SampleKind kind, const transport::ChannelContext& ctx,
    const std::string& channel_override = {});

}  // namespace ncs::can
