// The claims of the attack experiments that span more than one run, in virtual time, and
// a few of the experiments again as separate processes (ncs run with ncs-attacker).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ncs/core/system_design.hpp"
#include "ncs/launch/simulation.hpp"
#include "support/ncs_command.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string source(const std::string& f) { return std::string(NCS_SOURCE_DIR) + "/" + f; }

ncs::RunEvaluator::Result sim(const ncs::Scenario& s) {
  const ncs::SystemDesign d = ncs::design_system(s);
  ncs::SimulationOptions opt;
  opt.seed = s.seed;
  return ncs::simulate(s, d, opt).score;
}

const ncs::RunEvaluator::Result::DetectorResult& detector(const ncs::RunEvaluator::Result& r,
                                                          const std::string& name) {
  for (const auto& d : r.detectors)
    if (d.name == name) return d;
  throw std::runtime_error("no detector " + name);
}

TEST(Experiments, ATakeoverTunedAgainstCusumAchievesLessThanOneTunedAgainstChi2) {
  // Experiment 2: both stay silent for the detector they know (their [expect] blocks);
  // CUSUM's budget per sample is smaller once its statistic is full, so the estimate
  // moves less along the attacked direction (tank 1).
  const auto chi2 =
      ncs::load_scenario_file(source("scenarios/attacks/qt_pminus_takeover_chi2.toml"));
  const auto cusum =
      ncs::load_scenario_file(source("scenarios/attacks/qt_pminus_takeover_cusum.toml"));
  const auto a = sim(chi2), b = sim(cusum);
  ASSERT_TRUE(a.passed()) << a.failures.front();
  ASSERT_TRUE(b.passed()) << b.failures.front();
  EXPECT_EQ(detector(a, "chi2").window_alarms, 0u);
  EXPECT_EQ(detector(b, "cusum").window_alarms, 0u);
  EXPECT_LT(b.max_estimation_bias(0), 0.9 * a.max_estimation_bias(0));
  EXPECT_LT(b.max_state_deviation(0), 0.9 * a.max_state_deviation(0));
}

TEST(Experiments, TakeoverNeedsNoBudgetOnAnUnstablePlant) {
  // The takeover replaces y, so the estimator runs open loop: on the cart-pole a margin of
  // 0.001 (r ≈ 0, chi2 at 0.1 % of its threshold) still topples the pole, unseen by chi2.
  // The additive attack with no budget (δ = 0) is no attack: the loop stays stable.
  auto s = ncs::load_scenario_file(source("scenarios/attacks/cart_pole_takeover_chi2.toml"));
  s.attack->margin = 0.001;
  const auto takeover = sim(s);
  EXPECT_FALSE(takeover.stable);
  EXPECT_EQ(detector(takeover, "chi2").window_alarms, 0u);
  auto a = ncs::load_scenario_file(source("scenarios/attacks/cart_pole_stealthy_chi2.toml"));
  a.attack = a.attack->scaled(0.0);
  a.expect = ncs::ExpectConfig{};
  const auto none = sim(a);
  EXPECT_TRUE(none.stable) << none.unstable_reason;
}

TEST(Experiments, AStealthyAttackerTunedAgainstCusumHasTheSmallerBudgetAndBound) {
  // At the same alarm rate CUSUM (which accumulates small shifts) leaves the additive
  // attacker a smaller δ than chi2, and the exact bound scales with δ.
  const auto chi2 =
      ncs::load_scenario_file(source("scenarios/attacks/qt_pminus_stealthy_chi2.toml"));
  const auto cusum =
      ncs::load_scenario_file(source("scenarios/attacks/qt_pminus_stealthy_cusum.toml"));
  const auto a = sim(chi2), b = sim(cusum);
  ASSERT_TRUE(a.passed()) << a.failures.front();
  ASSERT_TRUE(b.passed()) << b.failures.front();
  ASSERT_EQ(a.reachable_bound.size(), 4);
  ASSERT_EQ(b.reachable_bound.size(), 4);
  for (Eigen::Index i = 0; i < 4; ++i) EXPECT_LT(b.reachable_bound(i), a.reachable_bound(i)) << i;
  // Each run reports measured / bound; the target (h1) gets near its bound or past it with
  // the noise on top, never far past it (the noise adds a few standard deviations).
  for (const auto* r : {&a, &b}) {
    EXPECT_NEAR(r->impact_over_bound(0), r->max_state_deviation(0) / r->reachable_bound(0), 1e-12);
    EXPECT_GT(r->impact_over_bound(0), 0.8);
  }
}

TEST(Experiments, ZeroDynamicsRunAwayOnPplusAndDecayOnPminus) {
  // Experiment 4: the same construction, the same magnitude: on P+ the zero is outside the
  // unit circle and the lower tanks leave their levels by centimetres; on P− it decays.
  const auto plus =
      sim(ncs::load_scenario_file(source("scenarios/attacks/qt_pplus_zero_dynamics.toml")));
  const auto minus =
      sim(ncs::load_scenario_file(source("scenarios/attacks/qt_pminus_zero_dynamics.toml")));
  EXPECT_GT(plus.max_state_deviation.maxCoeff(), 10.0 * minus.max_state_deviation.maxCoeff());
  // Neither is visible: residual alarms stay at the false-alarm rate in both.
  for (const auto* r : {&plus, &minus}) {
    const auto& c = detector(*r, "chi2");
    EXPECT_LT(static_cast<double>(c.window_alarms), 0.03 * static_cast<double>(c.window_monitored));
  }
}

TEST(Experiments, CovertDetectionGrowsWithTheAttackersModelError) {
  // Experiment 5: exact model: CUSUM alarms inside the window at about alpha; a 40 % error
  // in the attacker's B leaves a residual CUSUM sees many times more often.
  auto s = ncs::load_scenario_file(source("scenarios/attacks/qt_pminus_covert.toml"));
  const auto exact = sim(s);
  s.attack = s.attack->scaled(0.4);
  s.expect = ncs::ExpectConfig{};
  const auto wrong = sim(s);
  const auto& e = detector(exact, "cusum");
  const auto& w = detector(wrong, "cusum");
  EXPECT_LT(static_cast<double>(e.window_alarms), 0.03 * static_cast<double>(e.window_monitored));
  EXPECT_GT(w.window_alarms, 4 * std::max<std::uint64_t>(e.window_alarms, 1));
}

TEST(Experiments, AnAttackOfSizeZeroIsDetectedNoMoreOftenThanChance) {
  // The old verdict ("an alarm in the window") passed qt_pminus_ramp's claim on 13 of 20
  // seeds with the slope set to zero. With every attack of a sweep scaled to zero, each
  // residual detector's verdict over 100 seeds must say "detected" no more often than a
  // test of size 1 % allows: at most the 99.9 % upper bound of Bin(100, 0.01), 5.
  const auto bound = ncs::binomial_interval(100, 0.01, 0.998).second;
  for (const char* file :
       {"scenarios/attacks/qt_pminus_ramp.toml", "scenarios/attacks/qt_pminus_bias.toml",
        "scenarios/attacks/cart_pole_bias.toml"}) {
    auto s = ncs::load_scenario_file(source(file));
    s.attack = s.attack->scaled(0.0);
    s.expect = ncs::ExpectConfig{};
    const ncs::SystemDesign d = ncs::design_system(s);
    std::map<std::string, std::uint64_t> detected;
    for (std::uint64_t seed = 1; seed <= 100; ++seed) {
      ncs::SimulationOptions opt;
      opt.seed = seed;
      for (const auto& det : ncs::simulate(s, d, opt).score.detectors)
        detected[det.name] += det.verdict.detected ? 1 : 0;
    }
    for (const auto& [name, count] : detected) EXPECT_LE(count, bound) << file << " " << name;
  }
}

// --- the same experiments between processes ------------------------------------------

int ncs_command(std::vector<std::string> args) { return ncs::test::run_ncs(std::move(args)); }

class ProcessExperiments : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root for the launcher's private network namespace";
  }
  json run(const std::string& file, const std::string& tag) {
    dir_ = fs::temp_directory_path() / ("ncs-exp-" + tag + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    const int rc = ncs_command({"run", source(file), "--out", dir_.string(), "-q"});
    std::ifstream in(dir_ / "summary.json");
    json j = json::parse(in);
    j["exit_code"] = rc;
    return j;
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_F(ProcessExperiments, BiasThroughTheAttackerProcessIsDetectedAsInSimulation) {
  const json j = run("scenarios/attacks/cart_pole_bias.toml", "bias");
  EXPECT_EQ(j["exit_code"], 0) << j["expect"].dump();
  EXPECT_TRUE(j["detectors"]["chi2"]["detected"].get<bool>());
  EXPECT_TRUE(j["detectors"]["cusum"]["detected"].get<bool>());
  // The attacker is the only way from the plant to the estimator: every sample it
  // forwarded reached the estimator, and each was reported as ground truth.
  const auto& a = j["counters"]["attacker"];
  EXPECT_EQ(a["sensor.forwarded"], j["processes"]["estimator"]["counters"]["accepted"]);
  EXPECT_EQ(a["ground_truth_messages"], a["sensor.forwarded"]);
  EXPECT_EQ(j["attack"]["kind"], "bias");
}

TEST_F(ProcessExperiments, TakeoverStaysUnderChi2BetweenProcesses) {
  // The attacker's estimator copy must mirror the real estimator sample by sample across
  // process boundaries for chi2 to stay silent: any drift would show as an alarm.
  const json j = run("scenarios/attacks/cart_pole_takeover_chi2.toml", "takeover");
  EXPECT_EQ(j["exit_code"], 0) << j["expect"].dump();
  EXPECT_EQ(j["detectors"]["chi2"]["attack_window_alarms"], 0);
  EXPECT_TRUE(j["detectors"]["cusum"]["detected"].get<bool>());
}

TEST_F(ProcessExperiments, DenialOfServiceIsSeenByTheArrivalDetectorBetweenProcesses) {
  const json j = run("scenarios/attacks/cart_pole_dos.toml", "dos");
  EXPECT_EQ(j["exit_code"], 0) << j["expect"].dump();
  EXPECT_TRUE(j["detectors"]["arrival"]["detected"].get<bool>());
  EXPECT_GT(j["counters"]["attacker"]["sensor.dropped"].get<int>(), 40);
}

}  // namespace
