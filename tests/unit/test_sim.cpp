// `ncs sim` and `ncs design` end to end: determinism, refused designs, run directories.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "ncs/controller/state_feedback.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/launch/commands.hpp"
#include "ncs/launch/csv_number.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/parallel_for.hpp"
#include "ncs/launch/seed_sweep.hpp"
#include "ncs/launch/simulation.hpp"
#include "ncs/transport/lcm_sample_channel.hpp"
#include "ncs/transport/links.hpp"

using namespace ncs;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path temp_dir(const std::string& name) {
  const auto d =
      fs::temp_directory_path() / ("ncs-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

fs::path write_scenario(const fs::path& dir, const std::string& text) {
  const fs::path file = dir.string() + ".toml";
  std::ofstream(file) << text;
  return file;
}

std::string scenario(const std::string& file) {
  return std::string(NCS_SOURCE_DIR) + "/scenarios/" + file;
}

}  // namespace

TEST(Sim, SameSeedGivesByteIdenticalTimeSeries) {
  const auto a = temp_dir("det-a"), b = temp_dir("det-b"), c = temp_dir("det-c");
  std::ostringstream out, err;
  ASSERT_EQ(run_sim({"", 7, a.string(), true}, out, err), kExitOk) << err.str();
  ASSERT_EQ(run_sim({"", 7, b.string(), true}, out, err), kExitOk) << err.str();
  ASSERT_EQ(run_sim({"", 8, c.string(), true}, out, err), kExitOk) << err.str();
  const auto ta = slurp(a / "timeseries.csv");
  EXPECT_GT(ta.size(), 10000u);
  EXPECT_EQ(ta, slurp(b / "timeseries.csv"));
  EXPECT_NE(ta, slurp(c / "timeseries.csv"));  // and the seed matters
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

// fmt's "{:.10g}" / "{:.9f}" (what the CSV was written with before) is the oracle for the
// to_chars writer: byte-identical over every exponent, signs, integers and the specials.
TEST(CsvNumber, MatchesPrintfsTenSignificantDigitsAndNineDecimals) {
  std::mt19937_64 rng(7);
  std::vector<double> values = {0.0,
                                -0.0,
                                1.0,
                                0.1,
                                1e-5,
                                123456789012.0,
                                1e16,
                                -2.5e-300,
                                5e-324,
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN()};
  std::uniform_int_distribution<std::uint64_t> bits;
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 200000; ++i) {
    const std::uint64_t b = bits(rng);
    double v = 0.0;
    std::memcpy(&v, &b, sizeof v);  // any bit pattern: every exponent and NaN payload
    values.push_back(v);
    values.push_back(unit(rng) * std::pow(10.0, static_cast<double>(i % 40 - 20)));
  }
  std::string mine;
  for (const double v : values) {
    mine.clear();
    append_csv_number(mine, v);
    ASSERT_EQ(mine, fmt::format(",{:.10g}", v)) << std::hexfloat << v;
  }
  for (int i = 0; i < 200000; ++i) {
    const double t = static_cast<double>(i) * (i % 3 == 0 ? 0.01 : i % 3 == 1 ? 1.0 : 0.001);
    mine.clear();
    append_csv_time(mine, t);
    ASSERT_EQ(mine, fmt::format("{:.9f}", t)) << t;
  }
  mine.clear();
  append_csv_count(mine, 18446744073709551615ULL);
  EXPECT_EQ(mine, "18446744073709551615");
}

// The scaled fast path rounds in double arithmetic; it must hand every value within 10^-4 of
// a tie at the 10th digit to to_chars, and get the carry into the next decade and the
// switch between "%f" and "%e" style right. Decimals with an 11th digit of 5 parse to the
// doubles nearest a tie, their neighbours lie on either side; digits .49989, .49991, .50009
// and .50011 after the 10th lie just outside and just inside the 10^-4 band.
TEST(CsvNumber, TiesAndPowersOfTenMatchPrintf) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<long long> ten_digits(1000000000LL, 9999999999LL);
  std::uniform_int_distribution<int> exponent(-40, 40);
  std::vector<double> values;
  for (int i = 0; i < 100000; ++i) {
    const int e = exponent(rng);
    const long long digits = ten_digits(rng);
    for (const std::string& text :
         {fmt::format("{}5e{}", digits, e - 10), fmt::format("{}49989e{}", digits, e - 14),
          fmt::format("{}49991e{}", digits, e - 14), fmt::format("{}50009e{}", digits, e - 14),
          fmt::format("{}50011e{}", digits, e - 14), fmt::format("9.9999999995e{}", e),
          fmt::format("9.99999999949999e{}", e), fmt::format("1e{}", e)}) {
      const double v = std::strtod(text.c_str(), nullptr);
      for (const double w : {v, std::nextafter(v, 0.0), std::nextafter(v, HUGE_VAL)}) {
        values.push_back(w);
        values.push_back(-w);
      }
    }
  }
  std::string mine;
  char buf[32];
  for (const double v : values) {
    mine.clear();
    append_csv_number(mine, v);
    std::snprintf(buf, sizeof buf, ",%.10g", v);
    ASSERT_EQ(mine, buf) << std::hexfloat << v;
  }
  // The fast path is the one taken for ordinary numbers (it is the point of it).
  std::normal_distribution<double> normal;
  int fast = 0;
  for (int i = 0; i < 10000; ++i) {
    const double v = normal(rng) * std::pow(10.0, static_cast<double>(i % 41 - 20));
    char* end = csv_detail::format_ten_digits(buf, v);
    if (end == nullptr) continue;
    ++fast;
    mine.assign(buf, end);
    ASSERT_EQ(mine, fmt::format(",{:.10g}", v)) << std::hexfloat << v;
  }
  EXPECT_GT(fast, 9990);
}

TEST(ParallelFor, RunsEveryIndexOnceAndRethrowsTheFirstFailure) {
  for (const unsigned jobs : {0u, 1u, 2u, 7u, 300u}) {
    std::vector<std::atomic<int>> hits(1000);
    parallel_for(hits.size(), jobs, [&](std::size_t i) { ++hits[i]; });
    for (std::size_t i = 0; i < hits.size(); ++i) ASSERT_EQ(hits[i].load(), 1) << i << " " << jobs;
  }
  std::atomic<int> ran{0};
  EXPECT_THROW(parallel_for(100, 4,
                            [&](std::size_t i) {
                              ++ran;
                              if (i % 10 == 3)
                                throw std::runtime_error("index " + std::to_string(i));
                            }),
               std::runtime_error);
  EXPECT_EQ(ran.load(), 100);  // the other indices still ran
  parallel_for(0, 4, [](std::size_t) { FAIL() << "no index to run"; });
}

TEST(Sim, NoTimeseriesWritesTheSameSummaryAndNoCsv) {
  const auto with = temp_dir("ts-with"), without = temp_dir("ts-without");
  std::ostringstream out, err;
  SimCommand a{"", 3, with.string(), true};
  SimCommand b = a;
  b.out_dir = without.string();
  b.timeseries = false;
  ASSERT_EQ(run_sim(a, out, err), kExitOk) << err.str();
  ASSERT_EQ(run_sim(b, out, err), kExitOk) << err.str();
  EXPECT_TRUE(fs::exists(with / "timeseries.csv"));
  EXPECT_FALSE(fs::exists(without / "timeseries.csv"));
  auto ja = nlohmann::json::parse(slurp(with / "summary.json"));
  auto jb = nlohmann::json::parse(slurp(without / "summary.json"));
  ja.erase("wall_time_s");
  jb.erase("wall_time_s");
  EXPECT_EQ(ja, jb);
  for (const auto& d : {with, without}) fs::remove_all(d);
}

TEST(Sim, SummaryHasTheDocumentedKeys) {
  const auto dir = temp_dir("summary");
  std::ostringstream out, err;
  ASSERT_EQ(run_sim({"", std::nullopt, dir.string(), true}, out, err), kExitOk) << err.str();
  const auto j = nlohmann::json::parse(slurp(dir / "summary.json"));
  for (const char* k : {"samples", "stable", "cost", "rms_estimation_error", "max_abs_state",
                        "detectors", "expect"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["samples"], 1000);
  for (const char* d : {"chi2", "cusum"}) {
    ASSERT_TRUE(j["detectors"].contains(d));
    for (const char* k : {"false_alarms", "false_alarm_rate", "first_alarm_s"})
      EXPECT_TRUE(j["detectors"][d].contains(k));
  }
  EXPECT_TRUE(j["expect"]["passed"].get<bool>());
  // The CSV has one row per sample plus the header, and the documented columns.
  const auto csv = slurp(dir / "timeseries.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1001);
  EXPECT_EQ(csv.rfind("t [s],k,x.x [m],x.xdot [m/s],x.theta [rad],x.thetadot [rad/s],"
                      "xhat.x [m],xhat.xdot [m/s],xhat.theta [rad],xhat.thetadot [rad/s],"
                      "xpred.x [m],xpred.xdot [m/s],xpred.theta [rad],xpred.thetadot [rad/s],"
                      "trace_P_pred,"
                      "y.x [m],y.theta [rad],y_rx.x [m],y_rx.theta [rad],r.x [m],r.theta [rad],"
                      "u_cmd.F [N],u.F [N],chi2.stat,chi2.threshold,chi2.alarm,"
                      "cusum.stat,cusum.threshold,cusum.alarm,attack_active\n",
                      0),
            0u);
  fs::remove_all(dir);
}

TEST(Sim, FailedExpectationExitsNonZeroAndSaysWhich) {
  const auto dir = temp_dir("expect");
  const auto file = write_scenario(dir,
                                   "name = \"tight\"\nduration_s = 2\n[plant]\nmodel = "
                                   "\"double_integrator\"\nTs = 0.1\nx0 = [1.0, 0.0]\n"
                                   "W = [1e-4, 1e-4]\nV = [1e-2]\n[expect]\nmax_cost = 1e-9\n");
  std::ostringstream out, err;
  EXPECT_EQ(run_sim({file.string(), std::nullopt, dir.string(), false}, out, err),
            kExitExpectationFailed);
  EXPECT_NE(out.str().find("expectation FAILED: cost"), std::string::npos) << out.str();
  fs::remove_all(dir);
  fs::remove(file);
}

TEST(Design, UndetectableScenarioIsRefusedAndNothingRuns) {
  const auto dir = temp_dir("undetectable");
  // The mode at s = 2 is unstable and invisible in y.
  const auto file = write_scenario(
      dir,
      "[plant]\nmodel = \"linear\"\nTs = 0.1\nA = [[-1.0, 0.0], [0.0, 2.0]]\nB = [[1.0], [1.0]]\n"
      "C = [[1.0, 0.0]]\nW = [1e-4, 1e-4]\nV = [1e-2]\n");
  std::ostringstream out, err;
  EXPECT_EQ(run_design({file.string(), false}, out, err), kExitBadInput);
  EXPECT_NE(err.str().find("not detectable"), std::string::npos) << err.str();
  EXPECT_EQ(run_sim({file.string(), std::nullopt, dir.string(), true}, out, err), kExitBadInput);
  EXPECT_FALSE(fs::exists(dir)) << "a refused scenario must not start a run";
  fs::remove(file);
}

TEST(Design, JsonHasTheDocumentedKeys) {
  std::ostringstream out, err;
  ASSERT_EQ(run_design({scenario("quadruple_tank_pplus.toml"), true}, out, err), kExitOk)
      << err.str();
  const auto j = nlohmann::json::parse(out.str());
  for (const char* k : {"n",
                        "m",
                        "p",
                        "Ts",
                        "Ad",
                        "Bd",
                        "C",
                        "controllable",
                        "observable",
                        "stabilizable",
                        "detectable",
                        "invariant_zeros",
                        "invariant_zeros_discrete",
                        "K",
                        "L",
                        "M",
                        "eig_controller",
                        "eig_observer",
                        "eig_closed_loop",
                        "separation_error",
                        "thresholds"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_LT(j["separation_error"].get<double>(), 1e-9);
  // P+ has one zero in the right half-plane (at the exact equilibrium, near +0.013 1/s).
  int rhp = 0;
  for (const auto& z : j["invariant_zeros"]) rhp += z[0].get<double>() > 0 ? 1 : 0;
  EXPECT_EQ(rhp, 1);
}

namespace {

SimulationResult simulate_text(const std::string& text) {
  const Scenario s = load_scenario_string(text, "links.toml");
  return simulate(s, design_system(s), {s.seed, nullptr});
}

const char* kDoubleIntegrator =
    "duration_s = 20\n[plant]\nmodel = \"double_integrator\"\nTs = 0.01\nx0 = [0.5, 0.0]\n"
    "W = [1e-8, 1e-6]\nV = [1e-6]\nactuation_timeout_s = 0.05\n[estimator]\nP0 = [0.5, 0.5]\n";

}  // namespace

TEST(SimLinks, ActuationDelayShowsInLatencyAndCost) {
  const Scenario base = load_scenario_file(scenario("cart_pole.toml"));
  const Scenario delayed = load_scenario_file(scenario("cart_pole_actuation_delay.toml"));
  const auto r0 = simulate(base, design_system(base), {12, nullptr});
  const auto r2 = simulate(delayed, design_system(delayed), {12, nullptr});
  EXPECT_EQ(r2.end_to_end_latency_us["p50"].get<double>(), 20000.0);
  EXPECT_EQ(r2.links["actuation"]["latency_us"]["max"].get<double>(), 20000.0);
  EXPECT_EQ(r0.end_to_end_latency_us["max"].get<double>(), 0.0);
  EXPECT_GT(r2.score.cost, r0.score.cost);  // the delay costs performance
  EXPECT_TRUE(r2.score.stable);
}

TEST(SimLinks, LostActuationsTripTheSafeInput) {
  const auto r =
      simulate_text(std::string(kDoubleIntegrator) + "[links.actuation.impair]\nloss = 1.0\n");
  EXPECT_EQ(r.links["actuation"]["dropped"].get<std::uint64_t>(),
            r.links["actuation"]["sent"].get<std::uint64_t>());
  EXPECT_EQ(r.counters["plant"]["commands_applied"], 0);
  EXPECT_EQ(r.counters["plant"]["safe_input"], 1);  // switched once, held from then on
}

TEST(SimLinks, DuplicatesAndReorderingAreDiscardedAndCounted) {
  const auto r = simulate_text(std::string(kDoubleIntegrator) +
                               "[links.sensor.impair]\ndelay_ms = 15\njitter_ms = 12\n"
                               "reorder = 0.3\nduplicate = 0.2\n");
  const auto& link = r.links["sensor"];
  EXPECT_GT(link["duplicated"].get<std::uint64_t>(), 0u);
  EXPECT_GT(link["reordered"].get<std::uint64_t>(), 0u);
  // Every copy delivered was accepted, or discarded with a reason (the run drains, as ncs
  // run does, so nothing is left in flight).
  const auto& e = r.counters["estimator"];
  const auto arrived = e["accepted"].get<std::uint64_t>() + e["duplicate"].get<std::uint64_t>() +
                       e["stale"].get<std::uint64_t>();
  EXPECT_EQ(arrived, link["delivered"].get<std::uint64_t>());
  EXPECT_GT(e["duplicate"].get<std::uint64_t>(), 0u);
  EXPECT_GT(e["stale"].get<std::uint64_t>(), 0u);
  EXPECT_TRUE(r.score.stable);
}

TEST(SimLinks, SensorLossKeepsFalseAlarmsCalibrated) {
  // The shipped scenario's [expect] holds the binomial check; here the counts add up too.
  const Scenario s = load_scenario_file(scenario("cart_pole_sensor_loss.toml"));
  const auto r = simulate(s, design_system(s), {s.seed, nullptr});
  EXPECT_TRUE(r.score.passed()) << (r.score.failures.empty() ? "" : r.score.failures[0]);
  // Samples 0..N, the last one answered as ncs run answers it.
  const auto& e = r.counters["estimator"];
  EXPECT_EQ(e["accepted"].get<std::uint64_t>() + e["missing"].get<std::uint64_t>(),
            s.samples() + 1);
  EXPECT_EQ(r.links["sensor"]["dropped"], e["missing"]);
}

TEST(SimLinks, RateCapCountsTheLinksOwnTransportsWireSize) {
  // The cart-pole over CAN at 500 kbit/s: ncs sim holds each sample for its CAN frames'
  // bit time, as the CAN channel's wire size makes ncs run do, not an LCM datagram's.
  const Scenario s = load_scenario_file(scenario("cart_pole_can.toml"));
  const auto r = simulate(s, design_system(s), {s.seed, nullptr});
  const transport::SampleShape shape{s.model->n(), s.model->m(), s.model->p()};
  const auto can_bytes =
      transport::link_wire_bytes(s.links.sensor, transport::SampleKind::kSensor, shape);
  const auto lcm_bytes =
      transport::lcm_wire_bytes(transport::SampleKind::kSensor, static_cast<std::size_t>(shape.p),
                                static_cast<std::size_t>(shape.m));
  ASSERT_NE(can_bytes, lcm_bytes);
  const double rate = s.links.sensor.impair.rate_bps;
  EXPECT_NEAR(r.links["sensor"]["latency_us"]["p50"].get<double>(),
              static_cast<double>(can_bytes) * 8.0 / rate * 1e6, 1.0);
  EXPECT_TRUE(r.score.stable);
}

TEST(SimSeeds, CountsTheSeedsWhoseClaimsHoldTheSameOnAnyNumberOfThreads) {
  // A cost bound at the median of 20 seeds' costs holds on about half of them: the sweep
  // must say the claim does not hold, and count the same seeds on one thread and on three.
  Scenario s = load_scenario_file(scenario("cart_pole.toml"));
  s.duration_s = 2.0;
  s.expect = ExpectConfig{};
  const SystemDesign d = design_system(s);
  std::vector<double> costs;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SimulationOptions opt;
    opt.seed = seed;
    costs.push_back(simulate(s, d, opt).score.cost);
  }
  std::vector<double> sorted = costs;
  std::sort(sorted.begin(), sorted.end());
  s.expect.max_cost = 0.5 * (sorted[9] + sorted[10]);
  const std::uint64_t below = static_cast<std::uint64_t>(
      std::count_if(costs.begin(), costs.end(), [&](double c) { return c <= *s.expect.max_cost; }));
  const SeedSweep one = sweep_seeds(s, 1, 20, 1), three = sweep_seeds(s, 1, 20, 3);
  EXPECT_EQ(one.passed, below);
  EXPECT_EQ(three.passed, below);
  EXPECT_EQ(one.failures.size(), 20 - below);
  ASSERT_EQ(one.failures.size(), three.failures.size());
  for (std::size_t i = 0; i < one.failures.size(); ++i)
    EXPECT_EQ(one.failures[i].first, three.failures[i].first);
  EXPECT_FALSE(one.holds());
  EXPECT_EQ(one.required(), 19u);  // 95 % of 20
  EXPECT_LT(one.wilson.first, 0.5 + 1e-9);
  EXPECT_GT(one.wilson.second, 0.5 - 1e-9);
  // Without the bound every seed passes, and 20 of 20 holds.
  s.expect.max_cost.reset();
  const SeedSweep all = sweep_seeds(s, 1, 20, 2);
  EXPECT_EQ(all.passed, 20u);
  EXPECT_TRUE(all.holds());
}

TEST(SimSeeds, RefusesZeroSeeds) {
  std::ostringstream out, err;
  EXPECT_EQ(run_sim_seeds({scenario("cart_pole.toml"), 1, 0, 1, true}, out, err), kExitBadInput);
  EXPECT_NE(err.str().find("--seeds"), std::string::npos);
}

// The watermark's price against paired runs of the loop (same seed with and without it,
// so the same noise), with a loop delay: the prediction charges the input as the plant
// applies it, u_{k−d} over the last Ts − τ of a period and u_{k−d−1} over the first τ.
// Each seed has its own excitation (the run's seed, not the file's, derives it).
TEST(Watermark, CostIncreaseWithALoopDelayMatchesPairedRuns) {
  for (const double delay_ms : {300.0, 1400.0}) {
    const std::string text = fmt::format(R"(
name = "watermark_delay"
seed = 1
duration_s = 4000.0
[plant]
model = "quadruple_tank"
setting = "P-"
Ts = 1.0
integrator = "exact"
W = [1e-4, 1e-4, 1e-4, 1e-4]
V = [1e-4, 1e-4]
[controller]
Q = [1.0, 1.0, 0.1, 0.1]
R = [1.0, 1.0]
watermark_sigma = 0.2
[monitor]
detectors = ["chi2"]
[links.sensor.impair]
delay_ms = {}
)",
                                         delay_ms);
    const Scenario with = load_scenario_string(text, "watermark_delay.toml");
    Scenario without = with;
    without.controller.watermark_sigma = 0.0;
    const SystemDesign d = design_system(with);
    const double theory = watermark_cost_increase(d, with.controller.Q, with.controller.R, 0.2);
    SystemDesign undelayed = d;
    undelayed.delayed = DelayedZoh{};
    const double delay_free =
        watermark_cost_increase(undelayed, with.controller.Q, with.controller.R, 0.2);
    std::vector<double> increase(12);
    parallel_for(increase.size(), 2, [&](std::size_t i) {
      SimulationOptions opt;
      opt.seed = i + 1;
      increase[i] = simulate(with, d, opt).score.cost - simulate(without, d, opt).score.cost;
    });
    const MeanInterval m = mean_interval(increase, 0.9999);
    RecordProperty(fmt::format("delay_{}ms", delay_ms),
                   fmt::format("measured {} ± {}, theory {}, delay-free {}", m.mean, m.half, theory,
                               delay_free));
    // The delay moves the price well past the interval: the check can tell the two apart.
    ASSERT_GT(std::abs(delay_free - theory), 3.0 * m.half) << delay_ms;
    EXPECT_NEAR(m.mean, theory, m.half + 1e-3 * theory)
        << delay_ms << " ms: delay-free formula " << delay_free;
  }
}

// With the noise negligible the watermark is the loop's only randomness: runs of two seeds
// cost the same when the file fixes its seed, and differ when the run's seed derives it.
TEST(Watermark, EachRunSeedHasItsOwnExcitationUnlessTheFileFixesIt) {
  const auto scenario = [](const std::string& extra) {
    return load_scenario_string(R"(
name = "watermark_seeds"
seed = 1
duration_s = 400.0
[plant]
model = "quadruple_tank"
setting = "P-"
Ts = 1.0
integrator = "exact"
W = [1e-14, 1e-14, 1e-14, 1e-14]
V = [1e-14, 1e-14]
[controller]
Q = [1.0, 1.0, 0.1, 0.1]
R = [1.0, 1.0]
watermark_sigma = 0.2
)" + extra + R"(
[monitor]
detectors = ["chi2"]
)",
                                "watermark_seeds.toml");
  };
  const auto cost = [](const Scenario& s, std::uint64_t seed) {
    SimulationOptions opt;
    opt.seed = seed;
    return simulate(s, design_system(s), opt).score.cost;
  };
  const Scenario fixed = scenario("watermark_seed = 7");
  EXPECT_NEAR(cost(fixed, 1), cost(fixed, 2), 1e-6 * cost(fixed, 1));
  const Scenario derived = scenario("");
  EXPECT_GT(std::abs(cost(derived, 1) - cost(derived, 2)), 0.01 * cost(derived, 1));
  // The scenario's own seed runs with the excitation the file's seed derives, as ncs run's
  // processes do.
  EXPECT_EQ(derived.controller.watermark_seed, derived_watermark_seed(1));
}

// The recorder's rows keep their buffers between the runs of a thread: a lossy run after
// another scenario's (other sizes, other rows heard) writes what it writes on a fresh
// thread, byte for byte.
TEST(Sim, ReusedRecorderRowsLeaveNothingOfTheRunBefore) {
  auto lossy =
      load_scenario_file(std::string(NCS_SOURCE_DIR) + "/scenarios/cart_pole_sensor_loss.toml");
  lossy.duration_s = 20.0;
  const auto other =
      load_scenario_file(std::string(NCS_SOURCE_DIR) + "/scenarios/attacks/qt_pminus_bias.toml");
  const auto csv_of = [](const Scenario& s) {
    std::ostringstream csv;
    SimulationOptions opt;
    opt.seed = 4;
    opt.timeseries_csv = &csv;
    simulate(s, design_system(s), opt);
    return csv.str();
  };
  std::string fresh;
  std::thread([&] { fresh = csv_of(lossy); }).join();
  csv_of(other);
  const std::string reused = csv_of(lossy);
  EXPECT_GT(fresh.size(), 1000u);
  EXPECT_EQ(reused, fresh);
}

// A campaign runs without summaries (sweep.cpp): what it scores must be what a full run
// scores, and it must carry none of what it was spared.
TEST(Sim, ARunWithoutSummariesScoresTheSameAndCarriesNone) {
  const Scenario s = load_scenario_file(scenario("attacks/cart_pole_bias.toml"));
  const SystemDesign d = design_system(s);
  SimulationOptions full;
  full.seed = 5;
  SimulationOptions bare = full;
  bare.summaries = false;
  const auto a = simulate(s, d, full);
  const auto b = simulate(s, d, bare);
  EXPECT_EQ(RunEvaluator::to_json(b.score).dump(), RunEvaluator::to_json(a.score).dump());
  EXPECT_TRUE(a.score.attacked);
  EXPECT_FALSE(a.links.empty());
  EXPECT_FALSE(a.counters.empty());
  EXPECT_TRUE(b.links.is_null() || b.links.empty());
  EXPECT_TRUE(b.counters.is_null() || b.counters.empty());
  EXPECT_TRUE(b.end_to_end_latency_us.is_null() || b.end_to_end_latency_us.empty());
}
