#include "ncs/transport/lcm_sample_channel.hpp"

#include <ncs/actuation_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/sensor_t.hpp>

#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs::transport {

namespace {

// LCM: one channel per link, one lcm-gen type per sample kind (translators.hpp).
class LcmSampleChannel final : public SampleChannel {
 public:
  LcmSampleChannel(LcmBus& bus, std::string channel, SampleKind kind, SampleShape shape)
      : bus_(bus), channel_(std::move(channel)), kind_(kind), shape_(shape) {}

  bool send(const WireSample& s) override {
    switch (kind_) {
      case SampleKind::kSensor:
        return bus_.publish(channel_, to_sensor(s.header, s.a, s.b, s.sent_ns));
      case SampleKind::kEstimate:
        return bus_.publish(channel_, to_estimate(s.header, s.a, s.sent_ns));
      case SampleKind::kActuation:
        return bus_.publish(channel_, to_actuation(s.header, s.a, s.sent_ns));
    }
    return false;
  }

  void subscribe(Handler handler) override {
    handlers_.push_back(std::move(handler));
    if (handlers_.size() > 1) return;  // one LCM subscription serves every handler
    switch (kind_) {
      case SampleKind::kSensor:
        bus_.subscribe<ncs::sensor_t>(channel_, [this](const auto& m, const auto&) {
          deliver(from_wire(m, shape_.p, shape_.m, in_));
        });
        break;
      case SampleKind::kEstimate:
        bus_.subscribe<ncs::estimate_t>(
            channel_, [this](const auto& m, const auto&) { deliver(from_wire(m, shape_.n, in_)); });
        break;
      case SampleKind::kActuation:
        bus_.subscribe<ncs::actuation_t>(
            channel_, [this](const auto& m, const auto&) { deliver(from_wire(m, shape_.m, in_)); });
        break;
    }
  }

  std::size_t wire_bytes(const WireSample& s) const override {
    return lcm_wire_bytes(kind_, static_cast<std::size_t>(s.a.size()),
                          static_cast<std::size_t>(s.b.size()));
  }

  std::uint64_t rejected() const override { return malformed_; }

  void append_counters(const std::string& prefix, Counters& out) const override {
    const auto c = bus_.counters(channel_);
    out.emplace_back(prefix + "malformed", static_cast<std::int64_t>(malformed_));
    out.emplace_back(prefix + "decode_failures", static_cast<std::int64_t>(c.decode_failures));
    out.emplace_back(prefix + "publish_failures", static_cast<std::int64_t>(c.publish_failures));
  }

 private:
  void deliver(bool well_formed) {
    if (!well_formed) {
      ++malformed_;  // wrong sizes, NaN, negative k: the translators said no
      return;
    }
    for (const auto& h : handlers_) h(in_);
  }

  LcmBus& bus_;
  std::string channel_;
  SampleKind kind_;
  SampleShape shape_;
  std::vector<Handler> handlers_;
  std::uint64_t malformed_ = 0;
  WireSample in_;
};

}  // namespace

std::size_t lcm_wire_bytes(SampleKind kind, std::size_t a, std::size_t b) {
  // Fingerprint, k, t_ns, sent_ns, flags, then each array with its int16 length.
  std::size_t bytes = 8 + 3 * 8 + 4 + 2 + 8 * a;
  if (kind == SampleKind::kSensor) bytes += 2 + 8 * b;
  return bytes;
}

std::unique_ptr<SampleChannel> open_lcm_sample_channel(LcmBus& bus, std::string channel,
                                                       SampleKind kind, SampleShape shape) {
  return std::make_unique<LcmSampleChannel>(bus, std::move(channel), kind, shape);
}

}  // namespace ncs::transport
