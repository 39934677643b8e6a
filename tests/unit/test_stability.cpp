// The stability verdict and the estimation metrics at every sample: `ncs design` on an
// unstable loop, the run-time verdict against the stationary closed-loop covariance,
// overflow, and the filter's steps (issue 12, items 2 and 3).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "ncs/launch/commands.hpp"
#include "ncs/launch/simulation.hpp"

using namespace ncs;
namespace fs = std::filesystem;

namespace {

fs::path temp_path(const std::string& name) {
  return fs::temp_directory_path() / ("ncs-stability-" + name + "-" + std::to_string(::getpid()));
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// x⁺ = 0.9 x + u + w, y = x + v, a state feedback placing the loop's pole at `pole`.
std::string scalar_with_pole(double pole, double duration_s) {
  return "name = \"pole\"\nduration_s = " + std::to_string(duration_s) +
         "\n[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.01\nA = [[0.9]]\nB = [[1.0]]\n"
         "C = [[1.0]]\nx0 = [1.0]\nW = [1e-4]\nV = [1e-4]\n[controller]\nkind = \"place\"\n"
         "poles = [" +
         std::to_string(pole) + "]\n[monitor]\ndetectors = [\"chi2\"]\n";
}

SimulationResult simulate_text(const std::string& text, std::uint64_t seed) {
  const Scenario s = load_scenario_string(text, "stability.toml");
  return simulate(s, design_system(s), {seed, nullptr});
}

}  // namespace

TEST(StabilityDesign, AnUnstablePoleGetsItsOwnExitCodeAndAWarning) {
  const auto file = temp_path("pole.toml");
  std::ofstream(file) << scalar_with_pole(1.02, 5.0);
  std::ostringstream out, err;
  EXPECT_EQ(run_design({file.string(), true}, out, err), kExitUnstableDesign);
  EXPECT_NE(err.str().find("closed loop is unstable"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("|z| = 1.02"), std::string::npos) << err.str();
  const auto j = nlohmann::json::parse(out.str());
  EXPECT_FALSE(j["closed_loop_stable"].get<bool>());
  ASSERT_EQ(j["unstable_closed_loop_eigenvalues"].size(), 1u);
  EXPECT_NEAR(j["unstable_closed_loop_eigenvalues"][0][0].get<double>(), 1.02, 1e-9);
  EXPECT_FALSE(j["stationary_covariance"]["nominal"]["mean_square_stable"].get<bool>());

  // The same plant with its pole at 0.98 is fine.
  std::ofstream(file) << scalar_with_pole(0.98, 5.0);
  std::ostringstream out2, err2;
  EXPECT_EQ(run_design({file.string(), false}, out2, err2), kExitOk) << err2.str();
  EXPECT_EQ(err2.str(), "");
  fs::remove(file);
}

TEST(StabilityVerdict, APoleAtOnePointZeroTwoIsCaughtAtTheTimeTheStateLeavesItsBound) {
  // The case: the fixed 10³ bound let x grow 2·10⁴ times and still said stable.
  const auto r = simulate_text(scalar_with_pole(1.02, 5.0), 3);
  EXPECT_FALSE(r.score.stable);
  ASSERT_TRUE(r.score.diverged_at_s.has_value());
  // Without a stationary covariance (the loop is not stable) the coarse rule applies:
  // |x| > 10³ (1 + |x0|) = 2000 is reached near k = ln(2000) / ln(1.02) ≈ 384 samples.
  EXPECT_NEAR(*r.score.diverged_at_s, std::log(2000.0) / std::log(1.02) * 0.01, 0.1);
}

TEST(StabilityVerdict, StableLoopsOfGeneratedSystemsPassOverSeedsAndAPushedPoleFails) {
  // Random stable designs: the covariance rule must not fire by chance (k = 10 σ), and the
  // same plants with one closed-loop pole pushed just outside the circle must fail.
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> pick(0.0, 1.0);
  int cases = 0;
  for (int c = 0; c < 6; ++c) {
    const double a = 0.8 + 0.5 * pick(rng);     // open loop 0.8 .. 1.3
    const double pole = 0.3 + 0.6 * pick(rng);  // a stable closed loop
    const double noise = std::pow(10.0, -4.0 + 2.0 * pick(rng));
    const std::string text =
        "duration_s = 20\n[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.01\nA = [[" +
        std::to_string(a) + "]]\nB = [[1.0]]\nC = [[1.0]]\nx0 = [" +
        std::to_string(4.0 * pick(rng) - 2.0) + "]\nW = [" + std::to_string(noise) + "]\nV = [" +
        std::to_string(noise) + "]\n[controller]\nkind = \"place\"\npoles = [" +
        std::to_string(pole) + "]\n[monitor]\ndetectors = [\"chi2\"]\n";
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      const auto r = simulate_text(text, seed);
      EXPECT_TRUE(r.score.stable) << text << "seed " << seed << ": " << r.score.unstable_reason;
      EXPECT_FALSE(r.score.estimate_diverged) << r.score.estimate_diverged_reason;
    }
    std::string pushed = text;
    pushed.replace(pushed.find("poles = [") + 9, std::to_string(pole).size(), "1.01");
    EXPECT_FALSE(simulate_text(pushed, 1).score.stable) << pushed;
    ++cases;
  }
  EXPECT_EQ(cases, 6);
}

TEST(StabilityVerdict, AStableLoopOfEightyStatesIsNotCalledDivergentByChance) {
  // The state's squared distance in the Σ_xx⁻¹ norm is about χ²(80) here: a fixed radius
  // of 10 is crossed in about 6 % of samples, so every run of 300 samples was "UNSTABLE".
  // The 10-σ radius in dim z = 162 is crossed with a 10-σ event's probability per sample
  // (union bound over the 10 × 300 samples: below 1e-19).
  std::mt19937_64 rng(40);
  std::normal_distribution<double> g;
  const int n = 80, m = 2, p = 4;
  const auto matrix = [&](int rows, int cols, double scale) {
    std::string out = "[";
    for (int i = 0; i < rows; ++i) {
      out += i ? ", [" : "[";
      for (int j = 0; j < cols; ++j) out += (j ? ", " : "") + std::to_string(scale * g(rng));
      out += "]";
    }
    return out + "]";
  };
  std::string w;
  for (int i = 0; i < n; ++i) w += (i ? ", " : "") + std::string("1e-4");
  const std::string scenario =
      "duration_s = 3\n[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.01\nA = " +
      matrix(n, n, 1.05 / (2.0 * std::sqrt(n))) + "\nB = " + matrix(n, m, 1.0) +
      "\nC = " + matrix(p, n, 1.0) + "\nW = [" + w +
      "]\nV = [1e-3, 1e-3, 1e-3, 1e-3]\n[controller]\nkind = \"lqr\"\n[monitor]\n"
      "detectors = [\"chi2\"]\n";
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const auto r = simulate_text(scenario, seed);
    EXPECT_TRUE(r.score.stable) << "seed " << seed << ": " << r.score.unstable_reason;
    EXPECT_FALSE(r.score.estimate_diverged)
        << "seed " << seed << ": " << r.score.estimate_diverged_reason;
  }
}

TEST(StabilityVerdict, AnOverflowedRunReportsNoFiniteStatistic) {
  // A pole at z = 1e3: the state passes 1e308 within ~103 samples and becomes inf.
  const auto dir = temp_path("overflow");
  const auto file = temp_path("overflow.toml");
  std::ofstream(file) << scalar_with_pole(1e3, 3.0);
  std::ostringstream out, err;
  EXPECT_EQ(run_sim({file.string(), 1, dir.string(), true}, out, err), kExitOk) << err.str();
  const auto j = nlohmann::json::parse(slurp(dir / "summary.json"));
  EXPECT_FALSE(j["stable"].get<bool>());
  ASSERT_TRUE(j.contains("overflow_reason")) << j.dump(2);
  EXPECT_TRUE(j["cost"].is_null());
  for (const char* key : {"rms_estimation_error", "max_abs_state"})
    for (const auto& v : j[key]) EXPECT_TRUE(v.is_null()) << key;
  EXPECT_TRUE(j["estimation"]["mean_trace_P_prior"].is_null());
  for (const auto& v : j["estimation"]["rms_prediction_error"]) EXPECT_TRUE(v.is_null());
  fs::remove_all(dir);
  fs::remove(file);
}

TEST(EstimationMetrics, EverySampleHasAFilterStepAndLossShowsInThem) {
  // x⁺ = 1.2 x + u + w behind a sensor link losing half the samples (above Sinopoli's
  // λ_c = 0.306): the metrics cover every sample, lost ones included.
  const std::string base =
      "duration_s = 50\n[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.01\nA = [[1.2]]\n"
      "B = [[1.0]]\nC = [[1.0]]\nW = [1.0]\nV = [1.0]\n[monitor]\ndetectors = [\"chi2\"]\n";
  const Scenario s = load_scenario_string(base, "scalar.toml");
  const SystemDesign d = design_system(s);
  const auto clean = simulate(s, d, {4, nullptr});
  const auto lossy = simulate_text(base + "[links.sensor.impair]\nloss = 0.5\n", 4);
  const auto scored = clean.score.samples;
  EXPECT_EQ(clean.score.estimation.samples, scored);
  // All but the gap after the last arrival (30 losses in a row: p = 2⁻³⁰).
  EXPECT_GE(lossy.score.estimation.samples + 30, scored);
  EXPECT_LE(lossy.score.estimation.samples, scored);

  // Without loss the prediction error's variance is the filter's steady P_{k|k−1} (the
  // Riccati solution of the design), and tr P stays on it: a χ² check of the sample
  // variance over 5000 nearly independent errors (a(1 − m) ≈ 0.4) at about 4 σ.
  const double P = d.observer.P_prior(0, 0);
  const double var = std::pow(clean.score.estimation.all.rms_prediction_error(0), 2);
  EXPECT_NEAR(var / P, 1.0, 4.0 * std::sqrt(2.0 / 5000.0) * 1.5) << var << " vs " << P;
  EXPECT_NEAR(clean.score.estimation.all.mean_trace_P_prior, P, 1e-9 * P);
  EXPECT_LT(clean.score.estimation.all.rms_filtered_error(0),
            clean.score.estimation.all.rms_prediction_error(0));

  // With loss, both errors and tr P are larger, and the arrival-only figure hides it.
  EXPECT_GT(lossy.score.estimation.all.mean_trace_P_prior, 1.5 * P);
  EXPECT_GT(lossy.score.estimation.all.rms_filtered_error(0),
            1.2 * lossy.score.rms_estimation_error(0));
  EXPECT_NEAR(lossy.score.estimation.growth_trace_P, 1.0, 0.5);  // bounded: λ > λ_c
}

TEST(StabilityBasis, TheLoopsStateVarianceIsTheStationaryCovariance) {
  // The design's Σ from the jump-system equations against the testbed's own loop: the
  // sample variance of x over a long run, every sample, under sensor loss, and under
  // command loss with each missing-command rule (steady gain, which is the model's fixed M).
  // 20000 samples with the loop's correlation time of a few samples: about 2 % standard
  // error; a wrong Σ (a loss or the rule ignored: checked below to be ≥ 20 % off) is far off.
  struct Case {
    double sensor_loss, actuation_loss;
    const char* missing;
  };
  for (const Case c : {Case{0.0, 0.0, "hold"}, Case{0.3, 0.0, "hold"}, Case{0.0, 0.3, "hold"},
                       Case{0.0, 0.3, "zero"}, Case{0.2, 0.2, "zero"}}) {
    const std::string text =
        "duration_s = 200\n[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.01\n"
        "A = [[1.2]]\nB = [[1.0]]\nC = [[1.0]]\nW = [1.0]\nV = [0.5]\n"
        "actuation_timeout_s = 0\nmissing_command = \"" +
        std::string(c.missing) +
        "\"\n[estimator]\ngain = \"steady\"\n[monitor]\ndetectors = [\"chi2\"]\n"
        "[links.sensor.impair]\nloss = " +
        std::to_string(c.sensor_loss) +
        "\n[links.actuation.impair]\nloss = " + std::to_string(c.actuation_loss) + "\n";
    const Scenario s = load_scenario_string(text, "variance.toml");
    const SystemDesign d = design_system(s);
    const bool lossy = c.sensor_loss > 0 || c.actuation_loss > 0;
    const auto& basis = lossy ? d.stationary_lossy : d.stationary_nominal;
    ASSERT_TRUE(basis.exists);
    EXPECT_DOUBLE_EQ(basis.command_arrival, 1.0 - c.actuation_loss);
    if (c.actuation_loss > 0) {
      // Discriminating: the same loop with its command loss or its rule ignored.
      const auto sensor_only = stationary_closed_loop_covariance(
          d.discrete, d.K, d.observer.M, s.plant.W, s.plant.V, LoopArrivals{1.0 - c.sensor_loss});
      LoopArrivals other_rule{1.0 - c.sensor_loss, 1.0 - c.actuation_loss,
                              s.plant.missing_command == MissingCommand::kHold
                                  ? MissingCommand::kZero
                                  : MissingCommand::kHold};
      const auto flipped = stationary_closed_loop_covariance(d.discrete, d.K, d.observer.M,
                                                             s.plant.W, s.plant.V, other_rule);
      for (const auto* wrong : {&sensor_only, &flipped}) {
        if (!wrong->exists) continue;
        EXPECT_GT(std::abs(wrong->joint(0, 0) / basis.joint(0, 0) - 1.0), 0.2)
            << c.missing << " " << c.actuation_loss;
      }
    }
    std::ostringstream csv;
    simulate(s, d, {7, &csv});
    std::istringstream rows(csv.str());
    std::string line;
    std::getline(rows, line);  // header: t, k, x.x1, ...
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    while (std::getline(rows, line)) {
      const auto a = line.find(',', line.find(',') + 1) + 1;
      const double x = std::stod(line.substr(a, line.find(',', a) - a));
      sum += x;
      sum2 += x * x;
      ++n;
    }
    const double var = sum2 / n - (sum / n) * (sum / n);
    EXPECT_NEAR(var / basis.joint(0, 0), 1.0, 0.1)
        << "sensor loss " << c.sensor_loss << ", actuation loss " << c.actuation_loss << ", "
        << c.missing << ": " << var << " vs " << basis.joint(0, 0);
  }
}
