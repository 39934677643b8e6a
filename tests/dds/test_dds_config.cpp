// Codec-free DDS pieces: the generated Cyclone configuration, the network safety checks,
// QoS mapping and the [links.NAME.dds] scenario keys. No socket is opened.
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "ncs/core/scenario.hpp"
#include "ncs/dds/config.hpp"
#include "ncs/dds/qos.hpp"
#include "ncs/dds/sample_channel.hpp"

using namespace ncs;
using namespace ncs::dds;

namespace {

const char* const kBase = R"(
name = "t"
duration_s = 1.0
[plant]
model = "double_integrator"
Ts = 0.01
[controller]
Q = [1.0, 1.0]
R = [1.0]
)";

Scenario with_links(const std::string& links) {
  return load_scenario_string(std::string(kBase) + links, "t.toml");
}

std::string error_of(const std::string& links) {
  try {
    with_links(links);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(DdsConfig, MulticastLoopbackNamesOnlyThatInterface) {
  NetworkConfig net;  // lo, multicast
  const std::string xml = cyclone_config_xml(net);
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\" multicast=\"true\"/>"), std::string::npos)
      << xml;
  EXPECT_NE(xml.find("<AllowMulticast>true</AllowMulticast>"), std::string::npos);
  EXPECT_EQ(xml.find("autodetermine"), std::string::npos);  // never Cyclone's own choice
  EXPECT_EQ(xml.find("<Peers>"), std::string::npos);
  EXPECT_EQ(cyclone_config_xml(net), xml);  // deterministic
}

TEST(DdsConfig, UnicastListsPeersAndAParticipantIndexRange) {
  NetworkConfig net;
  net.multicast = false;
  net.peers = {"127.0.0.1"};
  net.max_participants = 8;
  const std::string xml = cyclone_config_xml(net);
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos);
  EXPECT_NE(xml.find("<MaxAutoParticipantIndex>7</MaxAutoParticipantIndex>"), std::string::npos);
}

TEST(DdsConfig, RefusesAddressesThatCouldLeaveTheHost) {
  NetworkConfig net;
  net.multicast = false;
  net.peers = {"8.8.8.8"};
  EXPECT_THROW(validate(net), std::runtime_error);
  net.peers = {"not-an-address"};
  EXPECT_THROW(validate(net), std::runtime_error);
  net.peers = {"127.0.0.2"};
  EXPECT_NO_THROW(validate(net));
  if (!in_private_network_namespace()) {
    net.peers = {"10.77.0.2"};  // private, but only inside a private namespace
    EXPECT_THROW(validate(net), std::runtime_error);
  }
  net.peers.clear();
  net.interface = "no-such-itf0";
  EXPECT_THROW(validate(net), std::runtime_error);
}

TEST(DdsQos, LoopLinksAreBestEffortKeepLastOneByDefault) {
  const Scenario s = with_links("");
  for (const LinkConfig* l : {&s.links.sensor, &s.links.estimate, &s.links.actuation}) {
    const LinkQos q = link_qos(*l);
    EXPECT_EQ(q.reliability, Reliability::kBestEffort) << l->name;
    EXPECT_EQ(q.history_depth, 1);
    EXPECT_EQ(q.deadline_ns, 0);
    EXPECT_EQ(l->dds.topic, "ncs_" + l->name);
  }
  LinkConfig events;
  events.name = "events";
  EXPECT_EQ(link_qos(events).reliability, Reliability::kReliable);
}

TEST(DdsQos, ScenarioKeysMapOntoQosPolicies) {
  const Scenario s = with_links(R"(
[links.sensor]
transport = "dds"
[links.sensor.dds]
topic = "rt/ncs/sensor"
partition = "run_7"
domain_id = 7
reliability = "reliable"
history_depth = 4
deadline_s = 0.05
)");
  const auto& d = s.links.sensor.dds;
  EXPECT_EQ(s.links.sensor.transport, "dds");
  EXPECT_EQ(d.topic, "rt/ncs/sensor");
  EXPECT_EQ(d.domain_id, 7);
  const LinkQos q = link_qos(s.links.sensor);
  EXPECT_EQ(q.reliability, Reliability::kReliable);
  EXPECT_EQ(q.history_depth, 4);
  EXPECT_EQ(q.deadline_ns, 50'000'000);
  EXPECT_EQ(q.partition, "run_7");

  // The dds_qos_t carries them.
  const QosPtr qos = endpoint_qos(q);
  dds_reliability_kind_t rel{};
  dds_duration_t blocking = 0;
  ASSERT_TRUE(dds_qget_reliability(qos.get(), &rel, &blocking));
  EXPECT_EQ(rel, DDS_RELIABILITY_RELIABLE);
  dds_history_kind_t hist{};
  int32_t depth = 0;
  ASSERT_TRUE(dds_qget_history(qos.get(), &hist, &depth));
  EXPECT_EQ(hist, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 4);
  dds_duration_t deadline = 0;
  ASSERT_TRUE(dds_qget_deadline(qos.get(), &deadline));
  EXPECT_EQ(deadline, DDS_MSECS(50));
  uint32_t n = 0;
  char** parts = nullptr;
  ASSERT_TRUE(dds_qget_partition(qos.get(), &n, &parts));
  ASSERT_EQ(n, 1u);
  EXPECT_STREQ(parts[0], "run_7");
  for (uint32_t i = 0; i < n; ++i) dds_free(parts[i]);
  dds_free(parts);
  // XCDR1 only: the encoding the dds_sample fuzz target covers (docs/fuzzing.md).
  dds_data_representation_id_t* reps = nullptr;
  ASSERT_TRUE(dds_qget_data_representation(qos.get(), &n, &reps));
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(reps[0], DDS_DATA_REPRESENTATION_XCDR1);
  dds_free(reps);
}

TEST(DdsScenario, BadKeysNameFileLineAndKey) {
  EXPECT_NE(error_of("[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\ndomain_id = 300\n")
                .find("t.toml:13: links.sensor.dds.domain_id: 300 is outside 0..232"),
            std::string::npos)
      << error_of("[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\ndomain_id = 300\n");
  EXPECT_NE(
      error_of(
          "[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\nreliability = \"mostly\"\n")
          .find("links.sensor.dds.reliability: 'mostly' is not one of"),
      std::string::npos);
  EXPECT_NE(error_of("[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\ntopic = \"a b\"\n")
                .find("links.sensor.dds.topic: 'a b' is not a topic name"),
            std::string::npos);
  EXPECT_NE(error_of("[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\nhistory_depth = 0\n")
                .find("links.sensor.dds.history_depth"),
            std::string::npos);
  EXPECT_NE(error_of("[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\ndeadline_s = -1\n")
                .find("links.sensor.dds.deadline_s: must be in [0, 1e+07] s, got -1"),
            std::string::npos);
  EXPECT_NE(error_of("[links.sensor]\ntransport = \"dds\"\n[links.sensor.dds]\ndeadline = 1\n")
                .find("links.sensor.dds.deadline"),
            std::string::npos);
  EXPECT_NE(error_of("[links.sensor.dds]\ntopic = \"x\"\n")
                .find("links.sensor.dds: only for transport = \"dds\""),
            std::string::npos);
}

TEST(DdsTopic, AnAttackersChannelOverrideMapsOntoTheTopic) {
  LinkConfig l;
  l.name = "sensor";
  l.channel = "NCS_SENSOR";
  EXPECT_EQ(topic_for(l, ""), "ncs_sensor");
  EXPECT_EQ(topic_for(l, "NCS_SENSOR"), "ncs_sensor");
  EXPECT_EQ(topic_for(l, "NCS_SENSOR_UPSTREAM"), "ncs_sensor_upstream");
  l.dds.topic = "rt/plant/y";
  EXPECT_EQ(topic_for(l, "NCS_SENSOR_UPSTREAM"), "rt/plant/y_upstream");
  EXPECT_EQ(topic_for(l, "elsewhere"), "elsewhere");
}

TEST(HostsScenario, EveryProcessGetsItsHost) {
  const Scenario s = with_links(
      "[hosts]\nplant = \"field\"\nestimator = \"control\"\ncontroller = \"control\"\n");
  EXPECT_EQ(s.hosts, (std::map<std::string, std::string>{
                         {"plant", "field"}, {"estimator", "control"}, {"controller", "control"}}));
  EXPECT_TRUE(with_links("").hosts.empty());
  EXPECT_FALSE(with_links("").dds.security);
}

TEST(HostsScenario, BadEntriesNameFileLineAndKey) {
  const std::string all = "plant = \"field\"\nestimator = \"control\"\ncontroller = \"control\"\n";
  EXPECT_NE(error_of("[hosts]\nplant = \"field\"\nestimator = \"control\"\n")
                .find("t.toml:10: hosts.controller: required: every process needs a host "
                      "(plant, estimator, controller)"),
            std::string::npos)
      << error_of("[hosts]\nplant = \"field\"\nestimator = \"control\"\n");
  EXPECT_NE(error_of("[hosts]\n" + all + "attacker = \"gateway\"\n")
                .find("t.toml:14: hosts.attacker: only with an [attack] table"),
            std::string::npos)
      << error_of("[hosts]\n" + all + "attacker = \"gateway\"\n");
  EXPECT_NE(error_of("[hosts]\nplant = \"Field Site\"\nestimator = \"c\"\ncontroller = \"c\"\n")
                .find("t.toml:11: hosts.plant: 'Field Site' is not a host name"),
            std::string::npos);
  EXPECT_NE(error_of("[hosts]\n" + all + "pump = \"x\"\n").find("unknown key 'hosts.pump'"),
            std::string::npos);
  EXPECT_NE(error_of("[hosts]\nplant = 1\n").find("hosts.plant: expected a string"),
            std::string::npos);
  EXPECT_NE(error_of("[links.sensor]\ntransport = \"can\"\n[hosts]\n" + all)
                .find("hosts: link sensor uses transport = \"can\""),
            std::string::npos);
}

TEST(DdsScenario, SecurityNeedsADdsLink) {
  EXPECT_TRUE(with_links("[links.sensor]\ntransport = \"dds\"\n[dds]\nsecurity = true\n")
                  .dds.security);
  EXPECT_NE(error_of("[dds]\nsecurity = true\n")
                .find("t.toml:11: dds.security: no link uses transport = \"dds\""),
            std::string::npos)
      << error_of("[dds]\nsecurity = true\n");
  EXPECT_NE(error_of("[dds]\nsecurity = \"yes\"\n").find("dds.security: expected true or false"),
            std::string::npos);
  EXPECT_NE(error_of("[dds]\nsecure = true\n").find("unknown key 'dds.secure'"),
            std::string::npos);
}
