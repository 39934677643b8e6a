// `ncs run` with every loop link over Cyclone DDS: the processes in the launcher's private
// network namespace, the same cart-pole as the LCM tests. Real time: 10 s per run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/ncs_command.hpp"
#include "support/run_timing.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string source(const std::string& f) { return std::string(NCS_SOURCE_DIR) + "/" + f; }

fs::path run_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / ("ncs-dds-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

struct RunOutcome {
  int exit_code = -1;
  json summary = json::object();
};

RunOutcome run(const std::string& scenario, const std::string& name) {
  const auto dir = run_dir(name);
  RunOutcome r;
  r.exit_code = ncs::test::run_ncs({"run", source(scenario), "--out", dir.string(), "-q"});
  std::ifstream in(dir / "summary.json");
  if (in) r.summary = json::parse(in);
  return r;
}

// The launcher scores what it hears on LCM; it hears DDS links through
// ncs::dds::mirror_dds_links_to_lcm (docs/dds.md).
bool launcher_observes_dds(const json& j) {
  std::int64_t heard = 0;
  for (const char* link : {"sensor", "estimate", "actuation"})
    heard += j["links"][link].value("received_by_launcher", std::int64_t{0});
  return heard > 0;
}

std::int64_t counter(const json& j, const char* process, const char* name) {
  return j["processes"][process]["counters"].value(name, std::int64_t{-1});
}

class DdsRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root for the launcher's private network namespace";
  }
};

}  // namespace

TEST_F(DdsRunTest, CartPoleOverDdsStaysUprightAndEverySampleIsAccountedFor) {
  const RunOutcome r = run("scenarios/cart_pole_dds.toml", "upright");
  const json& j = r.summary;
  ASSERT_TRUE(j.contains("processes")) << "ncs run exited " << r.exit_code << " without a summary";
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_EQ(j["samples"], 1000);
  for (const char* p : {"plant", "estimator", "controller"})
    EXPECT_EQ(j["processes"][p]["exit_code"], 0) << p;

  // Sender side: nothing refused by DDS, no malformed sample anywhere.
  EXPECT_EQ(counter(j, "plant", "samples"), 1001);
  EXPECT_EQ(counter(j, "plant", "link.sensor.delivered"), 1001);
  EXPECT_EQ(counter(j, "plant", "link.sensor.publish_failures"), 0);
  EXPECT_EQ(counter(j, "estimator", "malformed"), 0);
  EXPECT_EQ(counter(j, "plant", "commands_malformed"), 0);
  // Receiver side: every sensor sample is either accepted or counted missing. Keep-last-1
  // hands on only the newest of a backlog, so a stalled estimator skips ahead instead of
  // queueing; how many it skips depends on the machine's load (none on an idle one, 1-10 %
  // on the shared 2-core VM), so only the accounting is exact.
  const std::int64_t accepted = counter(j, "estimator", "accepted");
  EXPECT_EQ(accepted + counter(j, "estimator", "missing"), 1001);
  EXPECT_GT(accepted, 500);
  EXPECT_EQ(counter(j, "estimator", "link.estimate.sent"), accepted);
  const std::int64_t estimates = counter(j, "controller", "estimates");
  EXPECT_LE(estimates, counter(j, "estimator", "link.estimate.delivered"));
  EXPECT_GT(estimates, 500);
  EXPECT_LE(counter(j, "plant", "commands_applied") + counter(j, "plant", "commands_stale"),
            counter(j, "controller", "link.actuation.delivered"));

  ASSERT_TRUE(launcher_observes_dds(j)) << "the launcher heard none of the DDS links";
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  // The launcher observes each DDS topic with a deep history, so it hears every delivered
  // sample (best-effort over the namespace's loopback loses none).
  for (const char* link : {"sensor", "estimate", "actuation"})
    EXPECT_EQ(j["links"][link]["received_by_launcher"], j["links"][link]["delivered"]) << link;
}

TEST_F(DdsRunTest, LcmAndDdsGiveTheSameCostAndEstimationError) {
  // Same scenario, same seed: only the transport differs. Real-time runs differ by the
  // samples that scheduling drops, so agreement is within 10 %, not exact. The DDS links keep
  // 8 samples, as LCM queues: with keep-last-1 a loaded machine (load 3-4 on the 2-core VM)
  // made the estimator skip enough samples to raise the cost by 15 %, a property of the QoS
  // (see the first test), not of the transport. The claim is for runs that kept to their
  // schedule: a run whose own counters show the machine fell behind is run again, at most
  // three runs per transport (tests/support/run_timing.hpp).
  // A run that fell behind may fail its [expect]: the exit code is that of the run kept.
  const auto kept_up_run = [](const char* scenario, const std::string& name) {
    RunOutcome kept;
    kept.summary = ncs::test::first_run_that_kept_up([&](int attempt) {
      kept = run(scenario, name + "-" + std::to_string(attempt));
      return kept.summary;
    });
    return kept;
  };
  const RunOutcome lcm_run = kept_up_run("scenarios/cart_pole.toml", "lcm");
  const RunOutcome dds_run = kept_up_run("tests/dds/scenarios/cart_pole_dds_queued.toml", "dds");
  const json& lcm = lcm_run.summary;
  const json& dds = dds_run.summary;
  ASSERT_TRUE(lcm.contains("cost") && dds.contains("cost"));
  ASSERT_TRUE(launcher_observes_dds(dds)) << "the launcher heard none of the DDS links";
  ASSERT_EQ(ncs::test::why_not_kept_up(lcm), "") << "no LCM run of three kept up";
  ASSERT_EQ(ncs::test::why_not_kept_up(dds), "") << "no DDS run of three kept up";
  EXPECT_EQ(lcm_run.exit_code, 0);
  EXPECT_EQ(dds_run.exit_code, 0);
  const double c_lcm = lcm["cost"].get<double>(), c_dds = dds["cost"].get<double>();
  EXPECT_LT(std::abs(c_dds - c_lcm), 0.10 * c_lcm) << "cost lcm " << c_lcm << " dds " << c_dds;
  const auto& e_lcm = lcm["rms_estimation_error"];
  const auto& e_dds = dds["rms_estimation_error"];
  ASSERT_EQ(e_lcm.size(), 4u);
  ASSERT_EQ(e_dds.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(e_dds[i].is_number()) << "state " << i << ": no estimate reached the launcher";
    const double a = e_lcm[i].get<double>(), b = e_dds[i].get<double>();
    EXPECT_LT(std::abs(b - a), 0.10 * a) << "state " << i << ": lcm " << a << " dds " << b;
  }
}

TEST_F(DdsRunTest, AManInTheMiddleOverDdsRelaysTheLoopAndIsDetected) {
  // ncs-attacker takes the plant's samples from ncs_sensor_upstream and publishes the biased
  // ones on ncs_sensor: the attack position maps onto DDS topics as it does onto LCM channels.
  const RunOutcome r = run("scenarios/cart_pole_bias_dds.toml", "bias");
  const json& j = r.summary;
  ASSERT_TRUE(j.contains("processes")) << "ncs run exited " << r.exit_code << " without a summary";
  EXPECT_EQ(r.exit_code, 0) << j["expect"].dump();  // stable, detected by chi2 and CUSUM in 0.5 s
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  const std::int64_t sent = counter(j, "plant", "link.sensor.delivered");
  EXPECT_EQ(sent, 1501);
  const std::int64_t forwarded = counter(j, "attacker", "sensor.forwarded");
  EXPECT_LE(forwarded, sent);
  EXPECT_GT(forwarded, sent / 2);  // keep-last-1 may skip a few under load, never invent
  EXPECT_EQ(counter(j, "estimator", "accepted") + counter(j, "estimator", "missing"), sent);
  for (const char* d : {"chi2", "cusum"})
    EXPECT_TRUE(j["detectors"][d]["detected"].get<bool>()) << d;
}
