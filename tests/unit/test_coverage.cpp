// Scoring never passes what it did not see: the recorder fails [expect] when fewer samples
// were scored, or fewer estimates heard, than the configured impairments explain; and the
// bound is one a correct lossy run passes (a Monte Carlo of the loss, independent of the
// bound's formula).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "ncs/core/scenario.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/launch/run_recorder.hpp"

using namespace ncs;

namespace {

Scenario scenario_with(const std::string& links) {
  return load_scenario_string(
      "duration_s = 10\n[plant]\nmodel = \"double_integrator\"\nTs = 0.01\nW = [1e-6, 1e-6]\n"
      "V = [1e-4]\n" +
          links,
      "s.toml");
}

// Feeds a recorder the genuine loop at its operating point: truth for each k where
// `truth(k)`, an estimate where `estimate(k)`. Returns the [expect] failures.
template <class TruthHeard, class EstimateHeard>
std::vector<std::string> record(const Scenario& s, TruthHeard truth, EstimateHeard estimate) {
  const SystemDesign d = design_system(s);
  RunRecorder rec(s, d, nullptr, 0);
  const std::uint64_t N = s.samples();
  for (std::uint64_t k = 0; k <= N; ++k) {
    if (truth(k)) {
      TruthSample t;
      t.header.k = k;
      t.x = Vector::Zero(2);
      t.u_applied = Vector::Zero(1);
      t.y = Vector::Zero(1);
      rec.on_truth(t);
    }
    if (estimate(k)) {
      EstimateSample e;
      e.header.k = k;
      e.x_hat = Vector::Zero(2);
      rec.on_estimate(e);
    }
  }
  return rec.finish().failures;
}

bool mentions(const std::vector<std::string>& failures, const std::string& text) {
  for (const auto& f : failures)
    if (f.find(text) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST(Coverage, EverySampleSeenPasses) {
  const Scenario s = scenario_with("");
  EXPECT_TRUE(record(
                  s, [](auto) { return true; }, [](auto) { return true; })
                  .empty());
}

TEST(Coverage, UnscoredSamplesFailWithTheReason) {
  const Scenario s = scenario_with("");
  // A plant killed at 3 s: truth stops at k = 300.
  const auto f = record(
      s, [](std::uint64_t k) { return k < 300; }, [](auto) { return true; });
  ASSERT_TRUE(mentions(f, "701 of 1000 samples were not scored"))
      << fmt::format("{}", fmt::join(f, "\n"));
  // One lost truth is one too many: the truth channel is not impaired.
  EXPECT_TRUE(mentions(record(
                           s, [](std::uint64_t k) { return k != 500; }, [](auto) { return true; }),
                       "were not scored"));
}

TEST(Coverage, ASilentEstimatorFailsEvenOnALossyLink) {
  const Scenario s = scenario_with("[links.sensor.impair]\nloss = 0.2\n");
  std::mt19937_64 rng(7);
  std::bernoulli_distribution heard(0.8);
  // Estimates stop at 7 s: 560 heard of 1000, where 0.8 loss-free delivery explains ~800.
  const auto f = record(
      s, [](auto) { return true; }, [&](std::uint64_t k) { return k < 700 && heard(rng); });
  EXPECT_TRUE(mentions(f, "estimates heard for")) << fmt::format("{}", fmt::join(f, "\n"));
}

// Monte Carlo of the configured loss itself: 400 runs of 1000 samples through Bernoulli and
// Gilbert–Elliott losses drawn here (not by the code under test). The bound fails a correct
// run with probability about 1e-6, so none of them may fail.
TEST(Coverage, CorrectLossyRunsPassTheBound) {
  const Scenario s = scenario_with(
      "[links.sensor.impair]\nloss = 0.3\n"
      "[links.estimate.impair]\nburst = { p_good_bad = 0.02, p_bad_good = 0.2, loss_bad = 0.9 }\n");
  const auto& ge = *s.links.estimate.impair.burst;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int failed = 0, lowest = 1001;
  for (int run = 0; run < 400; ++run) {
    bool bad = false;
    int heard_count = 0;
    const auto heard = [&](std::uint64_t) {
      bad = bad ? u(rng) >= ge.p_bad_good : u(rng) < ge.p_good_bad;  // state first, then loss
      const bool lost = u(rng) < 0.3 || u(rng) < (bad ? ge.loss_bad : ge.loss_good);
      heard_count += lost ? 0 : 1;
      return !lost;
    };
    if (mentions(record(
                     s, [](auto) { return true; }, heard),
                 "estimates heard for"))
      ++failed;
    lowest = std::min(lowest, heard_count);
  }
  EXPECT_EQ(failed, 0) << "lowest count heard " << lowest;
}
