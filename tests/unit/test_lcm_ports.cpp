// Each LCM channel's port: the run protocol's at fixed offsets, the default links' apart
// from them and from each other, and URLs that leave no room refused by name.
#include <gtest/gtest.h>

#include <set>
#include <stdexcept>
#include <string>

#include "ncs/core/scenario.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/protocol.hpp"

namespace {

using ncs::transport::kLcmPortSpan;
using ncs::transport::lcm_channel_url;
using ncs::transport::lcm_port_offset;

std::string error_of(const std::string& url) {
  try {
    (void)lcm_channel_url(url, "NCS_SENSOR");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(LcmPorts, ProtocolChannelsHaveFixedPorts) {
  using namespace ncs::transport;
  const std::string base = LcmBus::kDefaultUrl;
  EXPECT_EQ(lcm_channel_url(base, kControlChannel), "udpm://239.255.76.67:7668?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, kHeartbeatChannel), "udpm://239.255.76.67:7669?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, kTruthChannel), "udpm://239.255.76.67:7670?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, kResidualChannel), "udpm://239.255.76.67:7671?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, kFilterStepChannel), "udpm://239.255.76.67:7672?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, kAttackChannel), "udpm://239.255.76.67:7673?ttl=0");
}

// The ports docs/design.md and the README give for the default links.
TEST(LcmPorts, DefaultLinksAreOnTheDocumentedPorts) {
  const std::string base = ncs::transport::LcmBus::kDefaultUrl;
  EXPECT_EQ(lcm_channel_url(base, "NCS_SENSOR"), "udpm://239.255.76.67:7688?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, "NCS_ACTUATION"), "udpm://239.255.76.67:7690?ttl=0");
  EXPECT_EQ(lcm_channel_url(base, "NCS_ESTIMATE"), "udpm://239.255.76.67:7696?ttl=0");
}

// Twelve channels on twelve ports: a node of a default scenario wakes only for its own.
TEST(LcmPorts, DefaultChannelsAreEachOnAPortOfTheirOwn) {
  using namespace ncs::transport;
  const ncs::LinksConfig links;
  std::set<int> offsets;
  std::vector<std::string> channels = {kControlChannel,  kHeartbeatChannel,  kTruthChannel,
                                       kResidualChannel, kFilterStepChannel, kAttackChannel};
  for (const auto* link : {&links.sensor, &links.estimate, &links.actuation}) {
    channels.push_back(link->channel);
    channels.push_back(link->channel + "_UPSTREAM");  // an intercepted link's sender
  }
  for (const auto& c : channels) {
    const int offset = lcm_port_offset(c);
    EXPECT_GE(offset, 1) << c;
    EXPECT_LE(offset, kLcmPortSpan) << c;
    offsets.insert(offset);
  }
  EXPECT_EQ(offsets.size(), channels.size());
  // Any name has a port in the span, the same on every call.
  for (const char* c : {"A", "NCS_SENSOR_2", "x_y_z_0123456789"}) {
    EXPECT_GE(lcm_port_offset(c), 7) << c;
    EXPECT_LE(lcm_port_offset(c), kLcmPortSpan) << c;
    EXPECT_EQ(lcm_port_offset(c), lcm_port_offset(std::string(c))) << c;
  }
}

TEST(LcmPorts, UrlsKeepTheirGroupAndOptions) {
  const int sensor = 7667 + lcm_port_offset("NCS_SENSOR");
  EXPECT_EQ(lcm_channel_url("udpm://239.255.76.67:7667?ttl=1", "NCS_SENSOR"),
            "udpm://239.255.76.67:" + std::to_string(sensor) + "?ttl=1");
  EXPECT_EQ(lcm_channel_url("udpm://239.1.2.3:9000", "NCS_CONTROL"), "udpm://239.1.2.3:9001");
  // LCM's own defaults: group 239.255.76.67, port 7667.
  EXPECT_EQ(lcm_channel_url("udpm://", "NCS_CONTROL"), "udpm://239.255.76.67:7668");
  EXPECT_EQ(lcm_channel_url("udpm://239.1.2.3?ttl=0", "NCS_CONTROL"),
            "udpm://239.1.2.3:7668?ttl=0");
  // Providers without ports carry every channel on the one URL.
  EXPECT_EQ(lcm_channel_url("memq://", "NCS_SENSOR"), "memq://");
}

TEST(LcmPorts, UrlsWithoutRoomOrPortAreRefusedByName) {
  EXPECT_EQ(error_of("udpm://239.1.2.3:65497"), "");
  EXPECT_NE(error_of("udpm://239.1.2.3:65498")
                .find("port 65498 leaves no room for the 38 "
                      "channel ports above it (at most 65497)"),
            std::string::npos)
      << error_of("udpm://239.1.2.3:65498");
  for (const char* bad : {"udpm://239.1.2.3:76a7", "udpm://239.1.2.3:", "udpm://239.1.2.3:-5"})
    EXPECT_NE(error_of(bad).find("is not a port number"), std::string::npos) << bad;
  EXPECT_NE(error_of("udpm://239.1.2.3:99999999999").find("is not a port number"),
            std::string::npos);
}
