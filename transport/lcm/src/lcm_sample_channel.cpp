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
      : bus_(bus), channel_(std::move(channel)), kind_(kind), shape_(shape) {
    bus_.open_for_publishing(channel_);  // before READY, not at the run's first sample
  }

  SampleKind kind() const override { return kind_; }

  bool send(const LinkMessage& message) override {
    require_kind(transport::kind_of(message.sample));
    return std::visit(
        [&](const auto& sample) {
          return bus_.publish(channel_, to_wire(sample, message.sent_ns));
        },
        message.sample);
  }

  void subscribe(Handler handler) override {
    handlers_.push_back(std::move(handler));
    if (handlers_.size() > 1) return;  // one LCM subscription serves every handler
    in_.sample = empty_sample(kind_);
    switch (kind_) {
      case SampleKind::kSensor:
        bus_.subscribe<ncs::sensor_t>(channel_, [this](const auto& m, const auto&) {
          deliver(
              from_wire(m, shape_.p, shape_.m, std::get<SensorSample>(in_.sample), in_.sent_ns));
        });
        break;
      case SampleKind::kEstimate:
        bus_.subscribe<ncs::estimate_t>(channel_, [this](const auto& m, const auto&) {
          deliver(from_wire(m, shape_.n, std::get<EstimateSample>(in_.sample), in_.sent_ns));
        });
        break;
      case SampleKind::kActuation:
        bus_.subscribe<ncs::actuation_t>(channel_, [this](const auto& m, const auto&) {
          deliver(from_wire(m, shape_.m, std::get<ActuationSample>(in_.sample), in_.sent_ns));
        });
        break;
    }
  }

  std::size_t wire_bytes(const LinkSample& sample) const override {
    const auto v = vectors_of(sample);
    return lcm_wire_bytes(kind_, static_cast<std::size_t>(v.first->size()),
                          v.second ? static_cast<std::size_t>(v.second->size()) : 0);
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
  LinkMessage in_;  // the last received sample, reused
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
