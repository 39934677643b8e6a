#include "ncs/can/can_sample_channel.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "ncs/core/sample_clock.hpp"

namespace ncs::can {

using transport::SampleKind;

namespace {

std::optional<AesKey> key_for(const LinkConfig& link) {
  if (link.can.protection != CanProtection::kSecoc) return std::nullopt;
  try {
    return read_key_file(link.can.key_file);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("link {}: {}", link.name, e.what()));
  }
}

LinkLayout layout_for(const LinkConfig& link, SampleKind kind, transport::SampleShape shape) {
  try {
    return LinkLayout(link.can, kind, shape);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(fmt::format("link {}: {}", link.name, e.what()));
  }
}

CanSocket open_socket(const LinkConfig& link) {
  try {
    return CanSocket(link.can.iface, CanSocketOptions{.fd = link.can.fd, .ids = {}});
  } catch (const std::system_error& e) {
    throw std::system_error(e.code(), fmt::format("link {}: {}", link.name, e.what()));
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("link {}: {}", link.name, e.what()));
  }
}

constexpr FrameVerdict kRejections[] = {FrameVerdict::kUnknownId,  FrameVerdict::kWrongLength,
                                        FrameVerdict::kBadCrc,     FrameVerdict::kRepeated,
                                        FrameVerdict::kAuthFailed, FrameVerdict::kNotFresh,
                                        FrameVerdict::kMalformed};

}  // namespace

std::size_t can_wire_bytes(const LinkConfig& link, SampleKind kind, transport::SampleShape shape) {
  return static_cast<std::size_t>(
      (Encoder(layout_for(link, kind, shape), key_for(link)).sample_bits() + 7) / 8);
}

CanSampleChannel::CanSampleChannel(const LinkConfig& link, SampleKind kind,
                                   transport::SampleShape shape, std::int64_t period_ns,
                                   transport::EventLoop& loop, double speed)
    : link_name_(link.name),
      loop_(loop),
      socket_(open_socket(link)),
      encoder_(layout_for(link, kind, shape), key_for(link)),
      decoder_(encoder_.layout(), period_ns, key_for(link)),
      opened_ns_(transport::monotonic_ns()),
      speed_(speed) {
  // Until someone subscribes the filter passes error frames only, which are counted.
  loop_.add_reader(socket_.fd(), [this] { drain(); });
}

CanSampleChannel::~CanSampleChannel() { loop_.remove_reader(socket_.fd()); }

bool CanSampleChannel::send(const transport::LinkMessage& message) {
  const std::int64_t now = transport::monotonic_ns();
  bool all_sent = true;
  for (const Frame& frame : encoder_.encode(message.sample))
    all_sent = socket_.send(frame, now) && all_sent;
  if (!all_sent) ++send_failures_;
  return all_sent;
}

void CanSampleChannel::subscribe(Handler handler) {
  handlers_.push_back(std::move(handler));
  if (handlers_.size() > 1) return;
  // The whole block: ids the shape does not use arrive and are counted as unknown.
  std::vector<std::uint32_t> ids;
  for (int i = 0; i < kIdsPerLink; ++i)
    ids.push_back(encoder_.layout().config().base_id + static_cast<std::uint32_t>(i));
  socket_.set_filter(ids);
}

std::size_t CanSampleChannel::wire_bytes(const transport::LinkSample& /*sample*/) const {
  return static_cast<std::size_t>((encoder_.sample_bits() + 7) / 8);
}

std::uint64_t CanSampleChannel::rejected() const {
  std::uint64_t total = decoder_.incomplete();
  for (const FrameVerdict v : kRejections) total += verdicts(v);
  return total;
}

void CanSampleChannel::drain() {
  // Bounded: a flooding sender cannot keep this callback from returning to the loop.
  for (int i = 0; i < 256; ++i) {
    auto received = socket_.receive();
    if (!received) return;
    const auto since_opened = static_cast<double>(transport::monotonic_ns() - opened_ns_);
    const FrameVerdict v = decoder_.accept(
        received->frame, static_cast<std::int64_t>(std::ceil(since_opened * speed_)));
    ++verdicts_[static_cast<std::size_t>(v)];
    if (v != FrameVerdict::kSample) continue;
    last_timestamp_ns_ = received->timestamp_ns;
    for (const auto& h : handlers_) h(decoder_.sample());
  }
}

void CanSampleChannel::append_counters(const std::string& prefix, transport::Counters& out) const {
  const auto add = [&](const char* name, std::uint64_t v) {
    out.emplace_back(prefix + name, static_cast<std::int64_t>(v));
  };
  const auto& c = socket_.counters();
  add("frames_sent", c.frames_sent);
  add("frames_received", c.frames_received);
  add("send_failures", send_failures_);
  add("enobufs", c.enobufs);
  add("backoff_drops", c.backoff_drops);
  add("error_frames", c.error_frames);
  add("kernel_drops", c.kernel_drops);
  add("saturated", encoder_.saturated());
  add("incomplete", decoder_.incomplete());
  add("resyncs", decoder_.resyncs());
  add("resync_attempts", decoder_.resync_attempts());
  for (const FrameVerdict v : kRejections) add(to_string(v), verdicts(v));
}

std::unique_ptr<transport::SampleChannel> open_can_sample_channel(
    const LinkConfig& link, SampleKind kind, const transport::ChannelContext& ctx,
    const std::string& channel_override) {
  const auto& model = *ctx.scenario.model;
  const transport::SampleShape shape{model.n(), model.m(), model.p()};
  const auto period_ns = period_ns_of(ctx.scenario.plant.Ts);
  // Senders always name their LCM channel; only another one (the attacker's upstream
  // channel) moves the link.
  if (channel_override.empty() || channel_override == link.channel)
    return std::make_unique<CanSampleChannel>(link, kind, shape, period_ns, ctx.loop, ctx.speed);
  LinkConfig upstream = link;
  upstream.can.base_id += kUpstreamIdOffset;
  if (upstream.can.base_id + kIdsPerLink - 1 > kMaxStandardId)
    throw std::runtime_error(fmt::format(
        "link {}: the upstream id block 0x{:03X} (id + 0x{:X}) does not fit 11 bits; use an id "
        "of at most 0x{:03X}",
        link.name, upstream.can.base_id, kUpstreamIdOffset,
        kMaxStandardId + 1 - kUpstreamIdOffset - kIdsPerLink));
  return std::make_unique<CanSampleChannel>(upstream, kind, shape, period_ns, ctx.loop, ctx.speed);
}

}  // namespace ncs::can
