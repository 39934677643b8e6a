// `ncs run` end to end: the three processes over LCM in the launcher's private network
// namespace. Real time, so each test takes the scenario's duration (10–30 s).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/ncs_command.hpp"
#include "support/run_timing.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string scenario(const std::string& f) { return std::string(NCS_SOURCE_DIR) + "/" + f; }

// Runs the ncs command to completion; returns its exit code.

fs::path run_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / ("ncs-run-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

json summary(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return json::parse(in);
}

std::vector<std::vector<std::string>> csv_rows(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

class RunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root for the launcher's private network namespace";
  }
};

}  // namespace

TEST_F(RunTest, ThreeProcessesKeepTheCartPoleUprightAndCountersAgree) {
  const auto dir = run_dir("upright");
  ASSERT_EQ(ncs::test::run_ncs(
                {"run", scenario("scenarios/cart_pole.toml"), "--out", dir.string(), "-q"}),
            0);
  const json j = summary(dir);
  EXPECT_EQ(j["mode"], "run");
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_TRUE(j["expect"]["passed"].get<bool>());
  EXPECT_EQ(j["samples"], 1000);
  for (const char* p : {"plant", "estimator", "controller"}) {
    EXPECT_EQ(j["processes"][p]["exit_code"], 0) << p;
    EXPECT_TRUE(j["processes"][p]["done"].get<bool>()) << p;
    // The launcher solved the design once; every process ran with that one.
    EXPECT_EQ(j["processes"][p]["counters"]["design.from_launcher"], 1) << p;
  }
  // What each sender says it delivered is what the launcher heard on that channel, and
  // what the receivers accepted.
  for (const char* link : {"sensor", "estimate", "actuation"}) {
    EXPECT_EQ(j["links"][link]["delivered"], j["links"][link]["received_by_launcher"]) << link;
    EXPECT_EQ(j["links"][link]["dropped"], 0) << link;
  }
  const auto& pc = j["processes"]["plant"]["counters"];
  const auto& ec = j["processes"]["estimator"]["counters"];
  const auto& cc = j["processes"]["controller"]["counters"];
  EXPECT_EQ(pc["samples"], 1001);  // sample N closes the interval of sample N − 1
  EXPECT_EQ(ec["accepted"], pc["link.sensor.delivered"]);
  EXPECT_EQ(cc["estimates"], ec["link.estimate.delivered"]);
  EXPECT_EQ(pc["commands_applied"].get<std::int64_t>() + pc["commands_stale"].get<std::int64_t>(),
            cc["link.actuation.delivered"].get<std::int64_t>());
  // End to end is the plant's own measure: one latency per command it applied, from the
  // sample's instant, so at least the three hops (and under one period on loopback).
  const auto& e2e = j["end_to_end_latency_us"];
  std::int64_t stamped = 0;
  for (const auto& n : e2e["histogram"]["counts"]) stamped += n.get<std::int64_t>();
  EXPECT_EQ(stamped, pc["commands_applied"].get<std::int64_t>());
  EXPECT_GT(e2e["p50"].get<double>(), 0.0);
  EXPECT_LE(e2e["p50"].get<double>(), e2e["p99"].get<double>());
  EXPECT_LT(e2e["p50"].get<double>(), 10'000.0);  // Ts = 10 ms
  for (const auto& [key, value] : pc.items()) EXPECT_FALSE(key.starts_with("end_to_end.")) << key;

  // The event log opens with LCM's own reader and holds every channel.
  lcm::LogFile log((dir / "events.lcmlog").string(), "r");
  ASSERT_TRUE(log.good());
  std::map<std::string, std::int64_t> per_channel;
  while (const lcm::LogEvent* ev = log.readNextEvent()) ++per_channel[ev->channel];
  EXPECT_EQ(per_channel["NCS_SENSOR"],
            j["links"]["sensor"]["received_by_launcher"].get<std::int64_t>());
  EXPECT_EQ(per_channel["NCS_TRUTH"], 1001);
  for (const char* ch :
       {"NCS_ESTIMATE", "NCS_ACTUATION", "NCS_RESIDUAL", "NCS_HEARTBEAT", "NCS_CONTROL"}) {
    EXPECT_GT(per_channel[ch], 0) << ch;
  }
  EXPECT_EQ(csv_rows(dir / "timeseries.csv").size(), 1001u);

  // LCM's C reader with the C types generated from msgs/ decodes the same events.
  const std::string reader = std::string(NCS_BINARY_DIR) + "/bin/read_log";
  const std::string cmd =
      reader + " " + (dir / "events.lcmlog").string() + " > " + (dir / "c.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream c_out(dir / "c.txt");
  std::string channel;
  std::int64_t events = 0, decoded = 0;
  while (c_out >> channel >> events >> decoded) {
    EXPECT_EQ(events, per_channel[channel]) << channel;
    EXPECT_EQ(decoded, events) << channel;
  }
  fs::remove_all(dir);
}

TEST_F(RunTest, SensorLossKeepsTheLoopStableAndFalseAlarmsCalibrated) {
  // 20 % Bernoulli loss on the sensor link for 30 s (≈ 2400 updates): the scenario's
  // [expect] checks stability and each detector's count against the 99 % binomial
  // interval of alpha; a correct monitor fails it with 1 % probability per detector.
  // Without the time series (it reads none): the same scoring, summary only.
  const auto dir = run_dir("loss");
  EXPECT_EQ(
      ncs::test::run_ncs({"run", scenario("tests/lcm/scenarios/cart_pole_sensor_loss_30s.toml"),
                          "--out", dir.string(), "-q", "--no-timeseries"}),
      0);
  EXPECT_FALSE(fs::exists(dir / "timeseries.csv"));
  const json j = summary(dir);
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  const double lost =
      j["links"]["sensor"]["dropped"].get<double>() / j["links"]["sensor"]["sent"].get<double>();
  EXPECT_NEAR(lost, 0.2, 0.03);
  EXPECT_EQ(j["processes"]["estimator"]["counters"]["missing"], j["links"]["sensor"]["dropped"]);
  fs::remove_all(dir);
}

TEST_F(RunTest, ActuationDelayAgreesWithTheSimulation) {
  // A constant 20 ms (two-sample) actuation delay in both modes. The plant draws the same
  // noise for a seed in both, so what differs is only real time: deliveries jitter by
  // milliseconds around 20 ms (worse when the shared VM stalls). 10 % on the cost and on
  // each state's rms estimation error is several times the difference measured (≈ 1 %).
  // The claim is for a run that kept to its schedule: one whose own counters show the
  // machine fell behind is run again, at most three runs (tests/support/run_timing.hpp).
  const auto sim_dir = run_dir("delay-sim");
  const auto file = scenario("scenarios/cart_pole_actuation_delay.toml");
  ASSERT_EQ(ncs::test::run_ncs({"sim", file, "--out", sim_dir.string(), "-q"}), 0);
  const json a = summary(sim_dir);
  int exit_code = -1;  // of the run returned: a run that fell behind may fail its [expect]
  const json b = ncs::test::first_run_that_kept_up([&](int attempt) {
    const auto run = run_dir("delay-run-" + std::to_string(attempt));
    exit_code = ncs::test::run_ncs({"run", file, "--out", run.string(), "-q"});
    const json j = fs::exists(run / "summary.json") ? summary(run) : json::object();
    fs::remove_all(run);
    return j;
  });
  ASSERT_EQ(ncs::test::why_not_kept_up(b), "") << "no run of three kept up";
  EXPECT_EQ(exit_code, 0);
  EXPECT_NEAR(b["cost"].get<double>(), a["cost"].get<double>(), 0.10 * a["cost"].get<double>());
  for (std::size_t i = 0; i < 4; ++i) {
    const double ea = a["rms_estimation_error"][i], eb = b["rms_estimation_error"][i];
    EXPECT_NEAR(eb, ea, 0.10 * ea) << "state " << i;
  }
  EXPECT_NEAR(b["end_to_end_latency_us"]["p50"].get<double>(), 20000.0, 2000.0);
  fs::remove_all(sim_dir);
}

// `ncs run --speed 20` of a Ts = 1 s plant: 600 s of plant time in 30 s. The plant draws
// the same noise for a seed in both modes and each link the same losses, so the run at 20×
// must follow ncs sim's path sample by sample, up to what real time adds: each hop's
// wall-clock latency (a few hundred µs) is 20× longer in plant time, a few ms of a 1 s
// period. A clock that did not scale the 1.5 s actuation delay would hold each command for
// 30 samples instead, and one that did not scale the sample grid would take 600 s.
TEST_F(RunTest, TwentyTimesFasterFollowsTheSimulation) {
  const auto sim_dir = run_dir("speed-sim"), run = run_dir("speed-run");
  const auto file = scenario("tests/lcm/scenarios/qt_pminus_delay_loss_600s.toml");
  ASSERT_EQ(ncs::test::run_ncs({"sim", file, "--out", sim_dir.string(), "-q"}), 0);
  ASSERT_EQ(ncs::test::run_ncs({"run", file, "--out", run.string(), "-q", "--speed", "20"}), 0);
  const json a = summary(sim_dir), b = summary(run);
  EXPECT_EQ(b["speed"], 20.0);
  EXPECT_TRUE(b["expect"]["passed"].get<bool>()) << b["expect"].dump();
  EXPECT_LT(b["wall_time_s"].get<double>(), 60.0);  // 30 s of run, start and stop around it
  // The machine kept up: within the bound the launcher stops a run at.
  EXPECT_LE(b["deadline_misses"].get<double>(), 0.01 * 600);
  // The same losses (the link's draws are the seed's), and the delay scaled to wall time:
  // 1.5 s / 20 = 75 ms plus the hops.
  EXPECT_EQ(b["links"]["sensor"]["dropped"], a["links"]["sensor"]["dropped"]);
  EXPECT_NEAR(b["end_to_end_latency_us"]["p50"].get<double>(), 75'000.0, 7'500.0);
  EXPECT_NEAR(b["cost"].get<double>(), a["cost"].get<double>(), 0.05 * a["cost"].get<double>());
  for (std::size_t i = 0; i < 4; ++i) {
    const double ea = a["rms_estimation_error"][i], eb = b["rms_estimation_error"][i];
    EXPECT_NEAR(eb, ea, 0.05 * ea) << "state " << i;
  }
  // Sample by sample: the true levels, and the χ² statistic the monitor saw.
  const auto sim_rows = csv_rows(sim_dir / "timeseries.csv"),
             run_rows = csv_rows(run / "timeseries.csv");
  ASSERT_EQ(run_rows.size(), sim_rows.size());
  ASSERT_EQ(run_rows.front(), sim_rows.front());
  const auto& header = sim_rows.front();
  for (std::size_t c = 0; c < header.size(); ++c) {
    const bool level = header[c].rfind("x.", 0) == 0, chi2 = header[c] == "chi2.stat";
    if (!level && !chi2) continue;
    double diff2 = 0.0, spread2 = 0.0, mean = 0.0;
    std::size_t n = 0;
    for (std::size_t r = 1; r < sim_rows.size(); ++r) {
      if (sim_rows[r][c].empty() || run_rows[r][c].empty()) continue;
      mean += std::stod(sim_rows[r][c]);
      ++n;
    }
    ASSERT_GT(n, 500u) << header[c];
    mean /= static_cast<double>(n);
    for (std::size_t r = 1; r < sim_rows.size(); ++r) {
      if (sim_rows[r][c].empty() || run_rows[r][c].empty()) continue;
      const double x = std::stod(sim_rows[r][c]), y = std::stod(run_rows[r][c]);
      diff2 += (x - y) * (x - y);
      spread2 += (x - mean) * (x - mean);
    }
    // The paths differ by under 2 % of how much the signal itself moves (measured: under
    // 0.07 % for every level and for χ²; with the delay left unscaled, far above).
    EXPECT_LT(std::sqrt(diff2 / spread2), 0.02) << header[c];
  }
  fs::remove_all(sim_dir);
  fs::remove_all(run);
}

// At 1000× the cart-pole's 10 ms period is 10 µs of wall time, far under a timer wake-up
// on any machine: the plant misses deadlines, and the run must stop with that reason
// rather than score a loop that did not run at the scenario's timing.
TEST_F(RunTest, ARunTheMachineCannotKeepUpWithStopsAndSaysSo) {
  const auto dir = run_dir("speed-behind");
  EXPECT_EQ(ncs::test::run_ncs({"run", scenario("scenarios/cart_pole.toml"), "--out", dir.string(),
                                "-q", "--speed", "1000"}),
            3);
  const json j = summary(dir);
  bool said = false;
  for (const auto& e : j["errors"])
    said =
        said || e.get<std::string>().find("cannot keep up with --speed 1000") != std::string::npos;
  EXPECT_TRUE(said) << j["errors"].dump();
  EXPECT_GT(j["deadline_misses"].get<double>(), 5.0);
  fs::remove_all(dir);
}

TEST_F(RunTest, ASpeedTheClockCannotDriveIsRefusedBeforeAnythingStarts) {
  const auto dir = run_dir("speed-refused");
  for (const char* bad : {"0", "nan", "5000"})
    EXPECT_EQ(ncs::test::run_ncs({"run", scenario("scenarios/cart_pole.toml"), "--out",
                                  dir.string(), "-q", "--speed", bad}),
              2)
        << bad;
  EXPECT_FALSE(fs::exists(dir));
}

TEST_F(RunTest, KilledControllerIsReportedAndThePlantFallsBackToItsSafeInput) {
  const auto dir = run_dir("kill");
  // actuation_timeout_s = 0.1 in this scenario; safe_u defaults to the operating input 0.
  EXPECT_EQ(ncs::test::run_ncs({"run", scenario("scenarios/cart_pole_actuation_delay.toml"),
                                "--out", dir.string(), "-q", "--kill", "controller@3"}),
            3);
  const json j = summary(dir);
  EXPECT_EQ(j["processes"]["controller"]["signal"], 9);
  EXPECT_EQ(j["processes"]["plant"]["exit_code"], 0);
  EXPECT_EQ(j["counters"]["plant"]["safe_input"], 1);
  ASSERT_FALSE(j["errors"].empty());
  EXPECT_NE(j["errors"][0].get<std::string>().find("controller exited unexpectedly"),
            std::string::npos);
  // The record is complete, and the input is the safe one from the timeout on.
  const auto rows = csv_rows(dir / "timeseries.csv");
  ASSERT_EQ(rows.size(), 1001u);
  const auto& header = rows[0];
  const auto u_col =
      static_cast<std::size_t>(std::find(header.begin(), header.end(), "u.F [N]") - header.begin());
  ASSERT_LT(u_col, header.size());
  int nonzero_before = 0;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const double t = std::stod(rows[r][0]), u = std::stod(rows[r][u_col]);
    if (t < 2.9 && u != 0.0) ++nonzero_before;
    // 3.0 s kill + 0.1 s timeout + one sample for the switch + the 20 ms delay in flight.
    if (t >= 3.15) {
      EXPECT_EQ(u, 0.0) << "t = " << t;
    }
  }
  EXPECT_GT(nonzero_before, 200);
  fs::remove_all(dir);
}

TEST_F(RunTest, HeavyLossOnAnUnstablePlantIsReportedAsARunaway) {
  // 60 % sensor loss against the 89 % arrival rate this plant's Kalman filter needs: the
  // run must report the runaway loop (its [expect] asks for exactly that).
  const auto dir = run_dir("diverge");
  EXPECT_EQ(ncs::test::run_ncs({"run", scenario("scenarios/unstable_sensor_loss.toml"), "--out",
                                dir.string(), "-q"}),
            0);
  const json j = summary(dir);
  EXPECT_FALSE(j["stable"].get<bool>());
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  fs::remove_all(dir);
}
