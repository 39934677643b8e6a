// [links.NAME] CAN keys: defaults, values, and refusals that name file, line and key.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "ncs/core/scenario.hpp"

using namespace ncs;

namespace {

const std::string kBase = R"(
name = "t"
duration_s = 1.0
[plant]
model = "double_integrator"
Ts = 0.1
W = [1e-4, 1e-4]
V = [1e-2]
[controller]
kind = "lqr"
Q = [[1.0, 0.0], [0.0, 1.0]]
R = [1.0]
)";

std::string error_of(const std::string& text) {
  try {
    load_scenario_string(text, "s.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

void expect_error(const std::string& links, const std::string& prefix,
                  const std::string& fragment) {
  const auto e = error_of(kBase + links);
  ASSERT_FALSE(e.empty()) << "accepted:\n" << links;
  EXPECT_EQ(e.rfind(prefix, 0), 0u) << e;
  EXPECT_NE(e.find(fragment), std::string::npos) << e;
}

}  // namespace

TEST(CanScenario, DefaultsPerLink) {
  const auto s = load_scenario_string(kBase + R"(
[links.sensor]
transport = "can"
[links.actuation]
transport = "can"
fd = true
iface = "vcan1"
[links.estimate]
transport = "can"
protection = "e2e"
)",
                                      "s.toml");
  EXPECT_EQ(s.links.sensor.transport, "can");
  EXPECT_EQ(s.links.sensor.can.iface, "vcan0");
  EXPECT_EQ(s.links.sensor.can.base_id, 0x110u);
  EXPECT_EQ(s.links.sensor.can.data_id, 0x110u);
  EXPECT_FALSE(s.links.sensor.can.fd);
  EXPECT_EQ(s.links.sensor.can.protection, CanProtection::kNone);
  EXPECT_DOUBLE_EQ(s.links.sensor.can.scale, 1e-3);
  EXPECT_EQ(s.links.actuation.can.base_id, 0x180u);
  EXPECT_TRUE(s.links.actuation.can.fd);
  EXPECT_EQ(s.links.actuation.can.iface, "vcan1");
  EXPECT_EQ(s.links.estimate.can.base_id, 0x120u);
  EXPECT_EQ(s.links.estimate.can.protection, CanProtection::kE2e);
}

TEST(CanScenario, ExplicitValuesAndKeyFileRelativeToScenario) {
  const std::string dir = "/tmp/ncs_can_scenario_" + std::to_string(::getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  std::ofstream(dir + "/link.key") << "000102030405060708090a0b0c0d0e0f\n";
  const std::string path = dir + "/s.toml";
  std::ofstream(path) << kBase << R"(
[links.sensor]
transport = "can"
id = 0x400
data_id = 0x1234
protection = "secoc"
key_file = "link.key"
scale = 0.0001
)";
  const auto s = load_scenario_file(path);
  EXPECT_EQ(s.links.sensor.can.base_id, 0x400u);
  EXPECT_EQ(s.links.sensor.can.data_id, 0x1234u);
  EXPECT_EQ(s.links.sensor.can.protection, CanProtection::kSecoc);
  EXPECT_EQ(s.links.sensor.can.key_file, dir + "/link.key");
  EXPECT_DOUBLE_EQ(s.links.sensor.can.scale, 1e-4);
  std::remove((dir + "/link.key").c_str());
  std::remove(path.c_str());
  ::rmdir(dir.c_str());
}

TEST(CanScenario, RefusalsNameFileLineAndKey) {
  expect_error("[links.sensor]\ntransport = \"udp\"\n", "s.toml:14: links.sensor.transport",
               "not one of");
  expect_error("[links.sensor]\niface = \"vcan0\"\n", "s.toml:14: links.sensor.iface",
               "only for transport = \"can\"");
  expect_error("[links.sensor]\ntransport = \"can\"\nid = 0x7F5\n", "s.toml:15: links.sensor.id",
               "outside 0..2032");
  expect_error("[links.sensor]\ntransport = \"can\"\nid = -1\n", "s.toml:15: links.sensor.id",
               "outside");
  expect_error("[links.sensor]\ntransport = \"can\"\nprotection = \"crc\"\n",
               "s.toml:15: links.sensor.protection", "not one of: none, e2e, secoc");
  expect_error("[links.sensor]\ntransport = \"can\"\nprotection = \"secoc\"\n",
               "s.toml:13: links.sensor.key_file", "required with protection = \"secoc\"");
  expect_error("[links.sensor]\ntransport = \"can\"\nkey_file = \"k\"\n",
               "s.toml:15: links.sensor.key_file", "only used with protection = \"secoc\"");
  expect_error(
      "[links.sensor]\ntransport = \"can\"\nprotection = \"secoc\"\nkey_file = "
      "\"/nonexistent/k\"\n",
      "s.toml:16: links.sensor.key_file", "cannot read");
  expect_error("[links.sensor]\ntransport = \"can\"\nfd = true\nscale = 0.1\n",
               "s.toml:16: links.sensor.scale", "float32");
  expect_error("[links.sensor]\ntransport = \"can\"\nscale = 0\n", "s.toml:15: links.sensor.scale",
               "> 0");
  expect_error("[links.sensor]\ntransport = \"can\"\nfd = 1\n", "s.toml:15: links.sensor.fd",
               "true or false");
  expect_error("[links.sensor]\ntransport = \"can\"\niface = \"a/b\"\n",
               "s.toml:15: links.sensor.iface", "not an interface name");
  expect_error("[links.sensor]\ntransport = \"can\"\nbitrate = 5\n", "s.toml:", "bitrate");
}

TEST(CanScenario, OverlappingIdBlocksOnOneInterfaceAreRefused) {
  expect_error(
      "[links.sensor]\ntransport = \"can\"\nid = 0x200\n[links.estimate]\ntransport = \"can\"\nid "
      "= 0x20F\n",
      "s.toml:18: links.estimate.id", "overlap link sensor");
  // Same ids on different interfaces are separate buses.
  EXPECT_EQ(error_of(kBase + "[links.sensor]\ntransport = \"can\"\nid = 0x200\n[links.estimate]\n"
                             "transport = \"can\"\nid = 0x200\niface = \"vcan1\"\n"),
            "");
}
