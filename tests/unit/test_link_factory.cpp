// The link factory: every transport is found by the name a scenario gives it, and a name
// it does not know is refused naming the link, the known transports and the nearest.
#include <gtest/gtest.h>

#include "ncs/core/scenario.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/links.hpp"

using namespace ncs;
using namespace ncs::transport;

namespace {

std::string refusal(const std::string& transport) {
  const Scenario s = default_scenario();
  EventLoop loop;
  LcmBus bus("memq://");  // in-process: no network needed
  LinkConfig link = s.links.sensor;
  link.transport = transport;
  try {
    open_sample_channel(link, SampleKind::kSensor, ChannelContext{s, loop, bus, 1.0});
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(LinkFactory, AnUnknownTransportIsRefusedWithTheKnownOnesAndTheNearest) {
  EXPECT_EQ(refusal("dsd"),
            "link sensor: unknown transport: 'dsd' is not one of: lcm, can, dds (did you mean "
            "'dds'?)");
  EXPECT_EQ(refusal("pigeon"),
            "link sensor: unknown transport: 'pigeon' is not one of: lcm, can, dds");
}

TEST(LinkFactory, LcmOpensByName) {
  const Scenario s = default_scenario();
  EventLoop loop;
  LcmBus bus("memq://");
  const auto channel =
      open_sample_channel(s.links.sensor, SampleKind::kSensor, ChannelContext{s, loop, bus, 1.0});
  EXPECT_NE(channel, nullptr);
}
