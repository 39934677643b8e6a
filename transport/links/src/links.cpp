#include "ncs/transport/links.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "ncs/can/can_sample_channel.hpp"  // transport "can"
#include "ncs/dds/lcm_mirror.hpp"
#include "ncs/dds/sample_channel.hpp"  // transport "dds"
#include "ncs/transport/lcm_sample_channel.hpp"  // transport "lcm"

namespace ncs::transport {


std::unique_ptr<SampleChannel> open_sample_channel(const LinkConfig& link, SampleKind kind,
                                                   const ChannelContext& ctx,
                                                   const std::string& channel_override) {
  const auto& model = *ctx.scenario.model;
  const SampleShape shape{model.n(), model.m(), model.p()};
  if (link.transport == "lcm") {
    return open_lcm_sample_channel(
        ctx.bus, channel_override.empty() ? link.channel : channel_override, kind, shape);
  }
  // transport "can"
  if (link.transport == "can")
    return can::open_can_sample_channel(link, kind, ctx, channel_override);
  // transport "dds"
  if (link.transport == "dds") {
    // The channel override names the DDS topic (the attacker's man-in-the-middle position).
    return dds::open_dds_sample_channel(link, kind, shape, ctx.loop, channel_override);
  }
  throw std::runtime_error(fmt::format("link {}: transport \"{}\" is not available in this build",
                                       link.name, link.transport));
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
    if (link->transport == "lcm" || link->transport == "dds") continue;
    auto rx = open_sample_channel(*link, kind, ctx);
    std::shared_ptr<SampleChannel> lcm = open_lcm_sample_channel(ctx.bus, link->channel, kind, shape);
    rx->subscribe([lcm](const WireSample& sample) { lcm->send(sample); });
    out.push_back(std::move(rx));
  }
  return out;
}

void wait_for_links(std::int64_t timeout_ns) { dds::wait_for_discovery(timeout_ns); }

}  // namespace ncs::transport
