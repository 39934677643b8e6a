#include "ncs/transport/links.hpp"

#include <fmt/format.h>

#include <functional>
#include <stdexcept>

#include "ncs/can/can_sample_channel.hpp"  // transport "can"
#include "ncs/core/registry.hpp"
#include "ncs/dds/lcm_mirror.hpp"
#include "ncs/dds/sample_channel.hpp"            // transport "dds"
#include "ncs/transport/lcm_sample_channel.hpp"  // transport "lcm"

namespace ncs::transport {

namespace {

struct TransportKind {
  std::function<std::unique_ptr<SampleChannel>(const LinkConfig&, SampleKind, const ChannelContext&,
                                               const std::string& channel_override)>
      open;
  /// Bytes one sample takes on the wire, for a link's bandwidth cap (ncs sim's too).
  std::function<std::size_t(const LinkConfig&, SampleKind, SampleShape)> wire_bytes;
  /// `ncs run` hears the link on LCM without a mirror channel (lcm is LCM; dds mirrors its
  /// links itself, with a deeper reader history than a link's own reader).
  bool heard_on_lcm = false;
};

// Every transport, by the name a scenario gives it. An explicit list rather than
// self-registration: this is the one library that links every transport, and the list's
// order is the order in which an error names them.
const Registry<TransportKind>& transports() {
  static const Registry<TransportKind> registry = [] {
    Registry<TransportKind> r("transport", Registry<TransportKind>::Order::kAdded);
    r.add("lcm", {[](const LinkConfig& link, SampleKind kind, const ChannelContext& ctx,
                     const std::string& channel_override) {
                    const auto& model = *ctx.scenario.model;
                    return open_lcm_sample_channel(
                        ctx.bus, channel_override.empty() ? link.channel : channel_override, kind,
                        SampleShape{model.n(), model.m(), model.p()});
                  },
                  [](const LinkConfig&, SampleKind kind, SampleShape shape) {
                    const auto [a, b] = vector_sizes(kind, shape);
                    return lcm_wire_bytes(kind, a, b);
                  },
                  true});
    r.add("can", {[](const LinkConfig& link, SampleKind kind, const ChannelContext& ctx,
                     const std::string& channel_override) {
                    return can::open_can_sample_channel(link, kind, ctx, channel_override);
                  },
                  can::can_wire_bytes, false});
    r.add("dds", {[](const LinkConfig& link, SampleKind kind, const ChannelContext& ctx,
                     const std::string& channel_override) {
                    // The channel override names the DDS topic (the attacker's
                    // man-in-the-middle position).
                    const auto& model = *ctx.scenario.model;
                    // The deadline QoS is the scenario's plant time; DDS times it in wall
                    // time (the channel copies what it needs, so the copy may go).
                    LinkConfig timed = link;
                    timed.dds.deadline_s /= ctx.speed;
                    return dds::open_dds_sample_channel(
                        timed, kind, SampleShape{model.n(), model.m(), model.p()}, ctx.loop,
                        channel_override);
                  },
                  [](const LinkConfig&, SampleKind kind, SampleShape shape) {
                    const auto [a, b] = vector_sizes(kind, shape);
                    return dds::dds_wire_bytes(kind, a, b);
                  },
                  true});
    return r;
  }();
  return registry;
}

const TransportKind& transport_of(const LinkConfig& link) {
  if (const auto* t = transports().find(link.transport)) return *t;
  throw std::runtime_error(fmt::format("link {}: unknown transport: {}", link.name,
                                       unknown_name_message(link.transport, transports().names())));
}

}  // namespace

std::unique_ptr<SampleChannel> open_sample_channel(const LinkConfig& link, SampleKind kind,
                                                   const ChannelContext& ctx,
                                                   const std::string& channel_override) {
  return transport_of(link).open(link, kind, ctx, channel_override);
}

std::size_t link_wire_bytes(const LinkConfig& link, SampleKind kind, SampleShape shape) {
  return transport_of(link).wire_bytes(link, kind, shape);
}

std::vector<std::unique_ptr<SampleChannel>> mirror_links_to_lcm(const ChannelContext& ctx) {
  std::vector<std::unique_ptr<SampleChannel>> out;
  // DDS keeps a deep reader history for its mirror (keep-last-1 would skip samples).
  for (auto& m : dds::mirror_dds_links_to_lcm(ctx.scenario, ctx.loop, ctx.bus))
    out.push_back(std::move(m));
  const auto& model = *ctx.scenario.model;
  const SampleShape shape{model.n(), model.m(), model.p()};
  const auto& links = ctx.scenario.links;
  for (const auto& [link, kind] : {std::pair{&links.sensor, SampleKind::kSensor},
                                   std::pair{&links.estimate, SampleKind::kEstimate},
                                   std::pair{&links.actuation, SampleKind::kActuation}}) {
    if (transport_of(*link).heard_on_lcm) continue;
    auto rx = open_sample_channel(*link, kind, ctx);
    std::shared_ptr<SampleChannel> lcm =
        open_lcm_sample_channel(ctx.bus, link->channel, kind, shape);
    rx->subscribe([lcm](const LinkMessage& message) { lcm->send(message); });
    out.push_back(std::move(rx));
  }
  return out;
}

void wait_for_links(std::int64_t timeout_ns) { dds::wait_for_discovery(timeout_ns); }

}  // namespace ncs::transport
