// `ncs run` of scenarios with [hosts] and [dds] security: three hosts as network namespaces
// joined by a bridge (plant in the field, estimator and controller in the control room, the
// attacker on a gateway in the middle of the sensor link), over LCM with TTL 1 and over DDS;
// and the cart-pole over secured DDS. Real time: 15 s per host run, 10 s for the secured one.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "ncs/transport/child_process.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kNcs = std::string(NCS_BINARY_DIR) + "/bin/ncs";
std::string source(const std::string& f) { return std::string(NCS_SOURCE_DIR) + "/" + f; }

constexpr int kExitRuntimeError = 3;  // ncs: a process did not start or the run failed

struct RunOutcome {
  int exit_code = -1;
  json summary = json::object();
  std::string stderr_text;
};

// `ncs run SCENARIO --out DIR -q EXTRA...` with `env` (empty: the test's own environment);
// its stderr is returned.
RunOutcome run(const std::string& scenario, const std::string& name,
               const std::vector<std::string>& extra = {}, std::vector<std::string> env = {}) {
  const auto dir =
      fs::temp_directory_path() / ("ncs-hosts-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ncs::transport::ChildOptions options;
  options.argv = {kNcs, "run", source(scenario), "--out", dir.string(), "-q"};
  options.argv.insert(options.argv.end(), extra.begin(), extra.end());
  if (!env.empty()) options.environment = std::move(env);
  RunOutcome r;
  ncs::transport::ChildResult child;
  try {
    child = ncs::transport::run_child(std::move(options));
  } catch (const std::system_error&) {
    return r;
  }
  r.exit_code = child.status.exited() ? child.status.exit_code() : 128 + child.status.signal();
  r.stderr_text = std::move(child.err);
  std::ifstream in(dir / "summary.json");
  if (in) r.summary = json::parse(in);
  return r;
}

std::int64_t counter(const json& j, const char* process, const char* name) {
  return j["processes"][process]["counters"].value(name, std::int64_t{-1});
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The bias attack between hosts: stable, detected, and every sample accounted for from the
// plant through the attacker to the estimator and to the launcher.
void expect_attacked_loop_accounted_for(const RunOutcome& r) {
  const json& j = r.summary;
  ASSERT_TRUE(j.contains("processes")) << "ncs run exited " << r.exit_code << " without a summary\n"
                                       << r.stderr_text;
  EXPECT_EQ(r.exit_code, 0) << j["expect"].dump() << "\n" << r.stderr_text;
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  for (const char* d : {"chi2", "cusum"})
    EXPECT_TRUE(j["detectors"][d]["detected"].get<bool>()) << d;
  for (const char* p : {"plant", "estimator", "controller", "attacker"})
    EXPECT_EQ(j["processes"][p]["exit_code"], 0) << p;
  // The launcher said where each process runs.
  EXPECT_TRUE(has(r.stderr_text, "host field (10.77.0.1 on eth0): plant")) << r.stderr_text;
  EXPECT_TRUE(has(r.stderr_text, "host control (10.77.0.2 on eth0): estimator, controller"));
  EXPECT_TRUE(has(r.stderr_text, "host gateway (10.77.0.3 on eth0): attacker"));

  const std::int64_t sent = counter(j, "plant", "link.sensor.delivered");
  EXPECT_EQ(sent, 1501);
  EXPECT_EQ(counter(j, "plant", "samples"), 1501);
  const std::int64_t forwarded = counter(j, "attacker", "sensor.forwarded");
  EXPECT_LE(forwarded, sent);
  EXPECT_GT(forwarded, sent / 2);  // DDS keep-last-1 may skip some under load, never invent
  EXPECT_EQ(counter(j, "attacker", "sensor.malformed"), 0);
  EXPECT_EQ(counter(j, "estimator", "malformed"), 0);
  EXPECT_EQ(counter(j, "plant", "commands_malformed"), 0);
  const std::int64_t accepted = counter(j, "estimator", "accepted");
  EXPECT_EQ(accepted + counter(j, "estimator", "missing"), sent);
  EXPECT_LE(accepted, forwarded);
  EXPECT_EQ(counter(j, "estimator", "link.estimate.sent"), accepted);
  EXPECT_LE(counter(j, "controller", "estimates"),
            counter(j, "estimator", "link.estimate.delivered"));
  EXPECT_LE(counter(j, "plant", "commands_applied") + counter(j, "plant", "commands_stale"),
            counter(j, "controller", "link.actuation.delivered"));
  // The launcher, on the bridge, hears what reaches the estimator's host: the attacker's
  // output on the sensor link, and every estimate and command.
  EXPECT_GT(j["links"]["sensor"]["received_by_launcher"].get<std::int64_t>(), sent / 2);
  EXPECT_LE(j["links"]["sensor"]["received_by_launcher"].get<std::int64_t>(), forwarded);
  for (const char* link : {"estimate", "actuation"})
    EXPECT_EQ(j["links"][link]["received_by_launcher"], j["links"][link]["delivered"]) << link;
}

class HostsRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root for the launcher's network namespace and the hosts' ones";
  }
};

}  // namespace

TEST_F(HostsRunTest, ThreeHostsOverLcmWithTtl1RunTheAttackedLoop) {
  const RunOutcome r = run("scenarios/cart_pole_bias_hosts.toml", "lcm");
  expect_attacked_loop_accounted_for(r);
  // LCM queues: over TTL 1 nothing is lost between the hosts.
  EXPECT_EQ(counter(r.summary, "attacker", "sensor.forwarded"), 1501);
  EXPECT_EQ(counter(r.summary, "estimator", "accepted"), 1501);
}

TEST_F(HostsRunTest, ThreeHostsOverDdsRunTheAttackedLoop) {
  expect_attacked_loop_accounted_for(run("scenarios/cart_pole_bias_hosts_dds.toml", "dds"));
}

TEST_F(HostsRunTest, LcmWithTtl0StaysOnEachHostSoTheRunNeverStarts) {
  // The traffic really crosses interfaces: with TTL 0 no heartbeat leaves a host, the
  // launcher on the bridge hears no READY and nothing runs.
  const RunOutcome r = run("scenarios/cart_pole_bias_hosts.toml", "ttl0",
                           {"--lcm-url", "udpm://239.255.76.67:7667?ttl=0"});
  EXPECT_EQ(r.exit_code, kExitRuntimeError);
  EXPECT_FALSE(r.summary.contains("processes"));
  EXPECT_TRUE(has(r.stderr_text,
                  "no READY heartbeat within 10 s from: plant, estimator, "
                  "controller, attacker"))
      << r.stderr_text;
}

TEST_F(HostsRunTest, WithoutTheHostsItRefusesAndSaysHowToStartEachProcessByHand) {
  // Host namespaces turned off: the hosts are not built, as without root and user namespaces.
  const RunOutcome r =
      run("scenarios/cart_pole_bias_hosts_dds.toml", "manual", {}, {"NCS_HOST_NAMESPACES=off"});
  EXPECT_EQ(r.exit_code, kExitRuntimeError);
  EXPECT_FALSE(r.summary.contains("processes"));
  const std::string& e = r.stderr_text;
  EXPECT_TRUE(has(e, "cannot build the scenario's [hosts] as network namespaces")) << e;
  EXPECT_TRUE(has(e, "host namespaces turned off (NCS_HOST_NAMESPACES=off)")) << e;
  const std::string scenario = source("scenarios/cart_pole_bias_hosts_dds.toml");
  const std::string url = "'udpm://239.255.76.67:7667?ttl=1'";
  const auto field = e.find("  on host field:\n");
  const auto control = e.find("  on host control:\n");
  const auto gateway = e.find("  on host gateway:\n");
  ASSERT_NE(field, std::string::npos) << e;
  ASSERT_NE(control, std::string::npos) << e;
  ASSERT_NE(gateway, std::string::npos) << e;
  EXPECT_LT(field, control);
  EXPECT_LT(control, gateway);
  for (const char* process : {"plant", "estimator", "controller", "attacker"}) {
    const std::string line = std::string("NCS_DDS_INTERFACE=<its interface> ncs-") + process +
                             " --scenario '" + scenario + "' --lcm-url " + url;
    const auto at = e.find(line);
    EXPECT_NE(at, std::string::npos) << line << "\n" << e;
    const auto host_of = std::string(process) == "plant"      ? field
                         : std::string(process) == "attacker" ? gateway
                                                              : control;
    EXPECT_GT(at, host_of) << process;
  }
  EXPECT_TRUE(has(e, "NCS_DDS_PEERS")) << e;
}

TEST_F(HostsRunTest, SecuredDdsLoopRunsWithAnIdentityPerProcess) {
  const RunOutcome r = run("scenarios/cart_pole_dds_secure.toml", "secure");
  const json& j = r.summary;
  ASSERT_TRUE(j.contains("processes")) << "ncs run exited " << r.exit_code << " without a summary\n"
                                       << r.stderr_text;
  EXPECT_EQ(r.exit_code, 0) << j["expect"].dump() << "\n" << r.stderr_text;
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  EXPECT_TRUE(has(r.stderr_text, "DDS Security on, throw-away PKI in")) << r.stderr_text;
  const fs::path pki =
      fs::temp_directory_path() / ("ncs-hosts-secure-" + std::to_string(::getpid())) / "pki";
  for (const char* name : {"plant", "estimator", "controller", "launcher"})
    for (const char* file : {"_cert.pem", "_key.pem", "_permissions.p7s"})
      EXPECT_TRUE(fs::exists(pki / (std::string(name) + file))) << name << file;
  EXPECT_EQ(counter(j, "plant", "link.sensor.delivered"), 1001);
  EXPECT_EQ(counter(j, "plant", "link.sensor.publish_failures"), 0);
  const std::int64_t accepted = counter(j, "estimator", "accepted");
  EXPECT_EQ(accepted + counter(j, "estimator", "missing"), 1001);
  EXPECT_GT(accepted, 500);
  EXPECT_EQ(counter(j, "estimator", "malformed"), 0);
  // The launcher's mirrors join with their own identity ("launcher") and hear every sample.
  for (const char* link : {"sensor", "estimate", "actuation"})
    EXPECT_EQ(j["links"][link]["received_by_launcher"], j["links"][link]["delivered"]) << link;
}
