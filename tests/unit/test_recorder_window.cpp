// The recorder keeps a window of rows, and only the plant's truth moves it: a forged index
// on an unauthenticated loop link cannot score rows before their messages arrive, a message
// late within the window still counts, and one past it is refused and counted (failing
// [expect] when the plant or the estimator sent it).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/estimator/estimator.hpp"
#include "ncs/launch/run_recorder.hpp"
#include "ncs/launch/simulation.hpp"

using namespace ncs;

namespace {

// 100 s at Ts = 10 ms: N = 10 000 samples, far more than the 4096-row window.
Scenario long_scenario(const std::string& extra = "") {
  return load_scenario_string(
      "duration_s = 100\n[plant]\nmodel = \"double_integrator\"\nTs = 0.01\nW = [1e-6, 1e-6]\n"
      "V = [1e-4]\n" +
          extra,
      "s.toml");
}

TruthSample truth(std::uint64_t k) {
  TruthSample t;
  t.header.k = k;
  t.x = Vector::Zero(2);
  t.u_applied = Vector::Zero(1);
  t.y = Vector::Zero(1);
  return t;
}

EstimateSample estimate(std::uint64_t k) {
  EstimateSample e;
  e.header.k = k;
  e.x_hat = Vector::Zero(2);
  return e;
}

// The report of sample k from every detector the recorder expects, in alarm when `alarm`.
ResidualReport residual(std::uint64_t k, const std::vector<std::string>& names, bool alarm) {
  ResidualReport r;
  r.header.k = k;
  r.r = Vector::Zero(1);
  for (const auto& n : names) r.detectors.push_back({n, alarm ? 100.0 : 0.5, 10.0, alarm});
  return r;
}

std::vector<std::string> detector_names(const Scenario& s, const SystemDesign& d) {
  RunRecorder probe(s, d, nullptr, 0);
  std::vector<std::string> names;
  for (const auto& det : probe.finish().detectors) names.push_back(det.name);
  return names;
}

// The genuine loop: truth and estimate of each k as k happens, and residual k heard
// `residual_lag` samples later (as a delayed sensor link holds it), in alarm at every
// 100th sample. `at(k)` runs after sample k's messages: the place to forge.
RunEvaluator::Result run(const Scenario& s, std::size_t window, std::uint64_t residual_lag,
                         const std::function<void(RunRecorder&, std::uint64_t)>& at = {}) {
  const SystemDesign d = design_system(s);
  const auto names = detector_names(s, d);
  RunRecorder rec(s, d, nullptr, window);
  const std::uint64_t N = s.samples();
  for (std::uint64_t k = 0; k <= N + residual_lag; ++k) {
    if (k <= N) {
      rec.on_truth(truth(k));
      rec.on_estimate(estimate(k));
    }
    if (k >= residual_lag && k - residual_lag < N) {
      const std::uint64_t j = k - residual_lag;
      rec.on_residual(residual(j, names, j % 100 == 50));
    }
    if (at) at(rec, k);
  }
  return rec.finish();
}

// Alarms per detector (each is in alarm at the same samples).
std::uint64_t alarms(const RunEvaluator::Result& r) {
  EXPECT_FALSE(r.detectors.empty());
  std::uint64_t n = r.detectors.empty() ? 0 : r.detectors.front().alarms;
  for (const auto& d : r.detectors) EXPECT_EQ(d.alarms, n) << d.name;
  return n;
}

}  // namespace

TEST(RecorderWindow, CoversTenSecondsEveryConfiguredDelayAndABridgedGap) {
  // 10 s at 10 ms is 1000 rows, plus 4096 for a gap's filter steps, plus 1024 ahead.
  EXPECT_EQ(RunRecorder::window_for(long_scenario()), 6120u);
  // 10 s + 30 s of sensor delay + 50 × 0.1 s of jitter = 45 s: 4500 rows, plus 5120.
  EXPECT_EQ(RunRecorder::window_for(
                long_scenario("[links.sensor.impair]\ndelay_ms = 30000\njitter_ms = 100\n")),
            9620u);
  // A run shorter than the window is kept whole.
  const Scenario short_run = load_scenario_string(
      "duration_s = 10\n[plant]\nmodel = \"double_integrator\"\nTs = 0.01\n", "s.toml");
  EXPECT_EQ(RunRecorder::window_for(short_run), 1001u);
}

// A DoS is one gap, and the estimator reports its last 4095 bridged steps when the next
// sample arrives (Estimator::kMaxRecordedSteps): the oldest is 4095 samples late, from a
// signed sender, and must still count.
TEST(RecorderWindow, TheFilterStepsOfALongGapStillCount) {
  const Scenario s = long_scenario();
  const SystemDesign d = design_system(s);
  RunRecorder rec(s, d, nullptr, RunRecorder::window_for(s));
  const std::uint64_t N = s.samples(), gap_end = 8000;
  const auto step = [](std::uint64_t k, bool measured) {
    FilterStep f;
    f.header.k = k;
    f.measured = measured;
    f.x_prior = f.x_post = Vector::Zero(2);
    f.trace_P_prior = 1.0;
    return f;
  };
  for (std::uint64_t k = 0; k <= N; ++k) {
    rec.on_truth(truth(k));
    rec.on_estimate(estimate(k));  // the coverage check's count: not what is tested here
    if (k < gap_end - Estimator::kMaxRecordedSteps + 1 || k > gap_end) {
      rec.on_filter_step(step(k, true));
    } else if (k == gap_end) {
      for (std::uint64_t j = gap_end - Estimator::kMaxRecordedSteps + 1; j < gap_end; ++j)
        rec.on_filter_step(step(j, false));
      rec.on_filter_step(step(k, true));
    }
  }
  const auto r = rec.finish();
  EXPECT_EQ(r.refused.late, 0u);
  EXPECT_EQ(r.estimation.samples, N);  // every sample's step was scored
  EXPECT_TRUE(r.passed()) << fmt::format("{}", fmt::join(r.failures, "\n"));
}

TEST(RecorderWindow, AResidualLateWithinTheWindowStillCounts) {
  const Scenario s = long_scenario();
  // Residuals 3000 samples (30 s) behind the truth: inside 6120 − 1024 rows.
  const auto on_time = run(s, RunRecorder::window_for(s), 0);
  const auto late = run(s, RunRecorder::window_for(s), 3000);
  EXPECT_EQ(alarms(on_time), 100u);
  EXPECT_EQ(alarms(late), 100u);
  EXPECT_EQ(late.refused.late, 0u);
  EXPECT_TRUE(late.passed()) << fmt::format("{}", fmt::join(late.failures, "\n"));
}

// The attack the truth-only advance closes: with any message moving the window, one forged
// estimate at k = 9000 scored rows up to 2880 at once, and every residual after it for
// those rows was "late": 29 of 100 alarms vanished from the verdict.
TEST(RecorderWindow, AForgedIndexAheadOfTheTruthScoresNothingEarly) {
  const Scenario s = long_scenario();
  const std::size_t window = RunRecorder::window_for(s);
  const auto genuine = run(s, window, 5);
  const auto forged = run(s, window, 5, [](RunRecorder& rec, std::uint64_t k) {
    if (k != 10) return;
    rec.on_estimate(estimate(9000));
    SensorSample y;
    y.header.k = 9001;
    y.y = Vector::Zero(1);
    rec.on_received(y);
    ActuationSample u;
    u.header.k = 9002;
    u.u = Vector::Zero(1);
    rec.on_command(u);
  });
  EXPECT_EQ(forged.refused.ahead_of_truth, 3u);
  EXPECT_EQ(forged.refused.late, 0u);
  EXPECT_EQ(alarms(forged), alarms(genuine));
  EXPECT_EQ(alarms(forged), 100u);
  EXPECT_TRUE(forged.passed()) << fmt::format("{}", fmt::join(forged.failures, "\n"));
  nlohmann::json a = RunEvaluator::to_json(genuine), b = RunEvaluator::to_json(forged);
  a.erase("recorder_refused");
  b.erase("recorder_refused");
  EXPECT_EQ(a, b);
}

TEST(RecorderWindow, MessagesPastTheWindowAreRefusedAndCounted) {
  const Scenario s = long_scenario();
  const std::size_t window = RunRecorder::window_for(s);
  // A stale estimate from anyone is counted and changes nothing.
  const auto stale = run(s, window, 0, [](RunRecorder& rec, std::uint64_t k) {
    if (k == 8000) rec.on_estimate(estimate(10));
  });
  EXPECT_EQ(stale.refused.late, 1u);
  EXPECT_EQ(stale.refused.late_signed, 0u);
  EXPECT_TRUE(stale.passed()) << fmt::format("{}", fmt::join(stale.failures, "\n"));
  // Residuals later than the window keeps (5500 samples behind the truth): their alarms
  // were scored without them, so the run fails [expect] and says why.
  const auto late = run(s, window, 5500);
  EXPECT_GT(late.refused.late_signed, 0u);
  EXPECT_EQ(late.refused.late, late.refused.late_signed);
  EXPECT_FALSE(late.passed());
  bool said = false;
  for (const auto& f : late.failures)
    said = said || f.find("arrived after their sample was scored") != std::string::npos;
  EXPECT_TRUE(said) << fmt::format("{}", fmt::join(late.failures, "\n"));
  // Outside 0..N: counted apart.
  const auto outside = run(s, window, 0, [](RunRecorder& rec, std::uint64_t k) {
    if (k == 1) rec.on_estimate(estimate(1ull << 40));
  });
  EXPECT_EQ(outside.refused.outside_run, 1u);
  EXPECT_EQ(outside.refused.ahead_of_truth, 0u);
}

// The same through ncs sim: the shipped DoS experiment with its sensor link cut for
// 4500 samples, longer than the estimator reports steps for. The last 4095 bridged steps
// arrive 4095..1 samples late and are scored; none is refused.
TEST(RecorderWindow, ALongDosInNcsSimLosesNoFilterStep) {
  Scenario s = load_scenario_file(NCS_SOURCE_DIR "/scenarios/attacks/qt_pminus_dos.toml");
  s.duration_s = 6000.0;
  s.attack->duration_s = 4500.0;
  s.expect = {};
  SimulationOptions opt;
  opt.seed = 1;
  const auto r = simulate(s, design_system(s), opt);
  EXPECT_EQ(r.score.refused.late, 0u);
  EXPECT_EQ(r.score.refused.late_signed, 0u);
  // Every sample has a step but the gap's unreported ones (4500 − 4095 of them).
  const auto unrecorded = r.counters["estimator"]["unrecorded_steps"].get<std::uint64_t>();
  EXPECT_EQ(unrecorded, 4500u - (Estimator::kMaxRecordedSteps - 1));
  EXPECT_EQ(r.score.estimation.samples, r.score.samples - unrecorded);
}
