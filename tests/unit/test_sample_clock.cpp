// A sample index ahead of the receiver's own clock is refused and counted at every node,
// and the genuine samples after it go on as if it never came (issue: one forged k = 2^62
// made the next 611 genuine commands stale; k = 2^40 made the estimator bridge 10^12 steps).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "ncs/controller/controller_node_core.hpp"
#include "ncs/core/sample_clock.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/estimator/estimator_node_core.hpp"
#include "ncs/plant/plant_node_core.hpp"

namespace ncs {
namespace {

std::int64_t counter(const CounterList& counters, const std::string& name) {
  const auto it = std::find_if(counters.begin(), counters.end(),
                               [&](const auto& c) { return c.first == name; });
  EXPECT_NE(it, counters.end()) << name;
  return it == counters.end() ? -1 : it->second;
}

struct Recorder final : PlantNodeCore::Outputs,
                        EstimatorNodeCore::Outputs,
                        ControllerNodeCore::Outputs {
  std::vector<SensorSample> sensor;
  std::vector<EstimateSample> estimates;
  std::vector<ActuationSample> commands;
  void send_sensor(const SensorSample& s, std::int64_t) override { sensor.push_back(s); }
  void publish_truth(const TruthSample&, std::int64_t) override {}
  void send_estimate(const EstimateSample& e, std::int64_t) override { estimates.push_back(e); }
  void publish_residual(const ResidualReport&, std::int64_t) override {}
  void send_command(const ActuationSample& u, std::int64_t) override { commands.push_back(u); }
};

constexpr std::uint64_t kForged = std::uint64_t{1} << 62;

TEST(SampleClock, OnlyIndicesAheadOfTheClockBeyondTheSlackAreFromTheFuture) {
  const std::int64_t Ts = 10'000'000;
  EXPECT_FALSE(from_the_future(0, 0, Ts));
  EXPECT_FALSE(from_the_future(1, 0, Ts));  // the slack: one period of scheduling
  EXPECT_TRUE(from_the_future(2, 0, Ts));
  EXPECT_FALSE(from_the_future(6, 5 * Ts + 1, Ts));
  EXPECT_TRUE(from_the_future(7, 5 * Ts + 1, Ts));
  EXPECT_TRUE(from_the_future(kForged, 5 * Ts, Ts));
  EXPECT_FALSE(from_the_future(3, 5 * Ts, Ts));  // late samples are the links' business
}

TEST(SampleClock, TheEstimatorRefusesAFutureSampleAndGoesOnWithTheGenuineOnes) {
  const Scenario s = default_scenario();
  const SystemDesign d = design_system(s);
  Recorder out;
  PlantNodeCore plant(s, 1, out);
  EstimatorNodeCore estimator(s, d, out);
  const std::int64_t Ts = plant.simulator().period_ns();
  for (int k = 0; k < 20; ++k) plant.take_sample();
  for (int k = 0; k < 10; ++k) estimator.on_sensor(out.sensor[static_cast<std::size_t>(k)], k * Ts);
  ASSERT_EQ(out.estimates.size(), 10u);
  SensorSample forged = out.sensor[10];
  forged.header.k = std::uint64_t{1} << 40;
  estimator.on_sensor(forged, 10 * Ts);  // returns at once: no 10^12 bridged steps
  EXPECT_EQ(out.estimates.size(), 10u);
  EXPECT_EQ(counter(estimator.counters(), "samples_future"), 1);
  for (int k = 10; k < 20; ++k)
    estimator.on_sensor(out.sensor[static_cast<std::size_t>(k)], k * Ts);
  ASSERT_EQ(out.estimates.size(), 20u);
  EXPECT_EQ(out.estimates.back().header.k, 19u);
  EXPECT_EQ(counter(estimator.counters(), "stale"), 0);
  EXPECT_EQ(counter(estimator.counters(), "accepted"), 20);
  ActuationSample command{out.sensor[0].header, Vector::Zero(s.model->m())};
  command.header.k = kForged;
  estimator.on_command(command, 20 * Ts);
  EXPECT_EQ(counter(estimator.counters(), "commands_future"), 1);
}

TEST(SampleClock, ThePlantRefusesAFutureCommandAndAppliesTheNextGenuineOne) {
  const Scenario s = default_scenario();
  Recorder out;
  PlantNodeCore plant(s, 1, out);
  const std::int64_t Ts = plant.simulator().period_ns();
  for (int k = 0; k < 5; ++k) plant.take_sample();
  ActuationSample forged{out.sensor[4].header, Vector::Constant(s.model->m(), 1.0)};
  forged.header.k = kForged;
  plant.on_actuation(forged, 4 * Ts + 1);
  EXPECT_EQ(counter(plant.counters(), "commands_future"), 1);
  EXPECT_EQ(counter(plant.counters(), "commands_applied"), 0);
  const ActuationSample genuine{out.sensor[4].header, Vector::Constant(s.model->m(), 0.5)};
  plant.on_actuation(genuine, 4 * Ts + 2);
  EXPECT_EQ(counter(plant.counters(), "commands_applied"), 1);
  EXPECT_EQ(counter(plant.counters(), "commands_stale"), 0);
}

TEST(SampleClock, TheControllerRefusesAFutureEstimateAndAnswersTheNextGenuineOne) {
  const Scenario s = default_scenario();
  const SystemDesign d = design_system(s);
  Recorder out;
  ControllerNodeCore controller(s, d, out);
  const std::int64_t Ts = period_ns_of(s.plant.Ts);
  EstimateSample e{{5, 5 * Ts, 0}, d.op.x};
  EstimateSample forged = e;
  forged.header.k = std::uint64_t{1} << 40;
  controller.on_estimate(forged, 5 * Ts);
  EXPECT_TRUE(out.commands.empty());
  EXPECT_EQ(counter(controller.counters(), "estimates_future"), 1);
  controller.on_estimate(e, 5 * Ts + 1);
  ASSERT_EQ(out.commands.size(), 1u);
  EXPECT_EQ(out.commands[0].header.k, 5u);
}

}  // namespace
}  // namespace ncs
