// Scenario validation: every kind of bad input is refused with its key path and line.
#include <gtest/gtest.h>

#include "ncs/core/scenario.hpp"

using namespace ncs;

namespace {

const char* kGood = R"(
name = "t"
duration_s = 1.0
[plant]
model = "double_integrator"
Ts = 0.1
W = [1e-4, 1e-4]
V = [1e-2]
[controller]
kind = "lqr"
Q = [[1.0, 0.0], [0.0, 1.0]]
R = [1.0]
)";

// Runs the loader and returns the error text (empty when it loaded).
std::string error_of(const std::string& text) {
  try {
    load_scenario_string(text, "s.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

// kGood with one fragment replaced.
std::string good_with(const std::string& from, const std::string& to) {
  std::string t = kGood;
  t.replace(t.find(from), from.size(), to);
  return t;
}

void expect_error(const std::string& text, const std::string& prefix, const std::string& fragment) {
  const auto e = error_of(text);
  ASSERT_FALSE(e.empty()) << "accepted:\n" << text;
  EXPECT_EQ(e.rfind(prefix, 0), 0u) << e;
  EXPECT_NE(e.find(fragment), std::string::npos) << e;
}

}  // namespace

TEST(Scenario, GoodScenarioLoads) {
  const auto s = load_scenario_string(kGood, "s.toml");
  EXPECT_EQ(s.plant.model, "double_integrator");
  EXPECT_EQ(s.samples(), 10u);
  EXPECT_EQ(s.controller.Q.rows(), 2);
  EXPECT_TRUE(s.plant.W.isApprox(1e-4 * Matrix::Identity(2, 2)));  // a vector is the diagonal
  EXPECT_TRUE(s.estimator.V.isApprox(s.plant.V));                  // defaults to the plant's
}

TEST(Scenario, UnknownKeyNamesPathAndLine) {
  std::string t = kGood;
  t += "Rr = 3\n";  // lands in [controller], line 13
  expect_error(t, "s.toml:13:", "unknown key 'controller.Rr'");
  expect_error("colour = 1\n[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n",
               "s.toml:1:", "unknown key 'colour'");
}

TEST(Scenario, WrongTypeNamesPathAndLine) {
  expect_error(good_with("Ts = 0.1", "Ts = \"fast\""),
               "s.toml:6:", "plant.Ts: expected a number, got a string");
  expect_error(good_with("kind = \"lqr\"", "kind = \"pid\""),
               "s.toml:10:", "controller.kind: 'pid' is not one of: lqr, place");
}

TEST(Scenario, WrongMatrixSizeNamesPathAndLine) {
  expect_error(good_with("Q = [[1.0, 0.0], [0.0, 1.0]]", "Q = [[1.0, 0.0, 0.0]]"),
               "s.toml:11:", "controller.Q: expected a 2x2 matrix, got 1x3");
  expect_error(good_with("V = [1e-2]", "V = [1e-2, 1e-2]"),
               "s.toml:8:", "plant.V: expected a 1x1 matrix");
}

TEST(Scenario, BadValuesAreRefused) {
  expect_error(good_with("W = [1e-4, 1e-4]", "W = [[1.0, 2.0], [2.0, 1.0]]"),
               "s.toml:7:", "positive semi-definite");
  expect_error(good_with("Ts = 0.1", "Ts = -0.1"), "s.toml:6:", "plant.Ts: must be > 0");
  expect_error("[plant]\nmodel = \"warp_drive\"\nTs = 0.1\n",
               "s.toml:2:", "plant.model: 'warp_drive' is not one of");
  expect_error("name = \"x\"\n", "s.toml:", "a [plant] table is required");
  expect_error("[plant\nmodel = 1\n", "s.toml:1:", "TOML syntax error");
}

TEST(Scenario, ModelParametersAreValidated) {
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nM = [1.0, 2.0]\n",
               "s.toml:4:", "plant.M: expected 1 numbers, got 2");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nlength = 1.0\n",
               "s.toml:4:", "unknown key 'plant.length'");
  expect_error("[plant]\nmodel = \"cart_pole\"\nTs = 0.01\nx0 = [0, 0, 2.0, 0]\n",
               "s.toml:", "the pole fell");
  expect_error("[plant]\nmodel = \"quadruple_tank\"\nsetting = \"P0\"\nTs = 1\n",
               "s.toml:3:", "plant.setting: 'P0' is not one of: P-, P+");
}

TEST(Scenario, LinearModelNeedsConsistentMatrices) {
  expect_error(
      "[plant]\nmodel = \"linear\"\nTs = 0.1\nA = [[1.0, 0.0], [0.0, 1.0]]\nB = [[1.0]]\nC = "
      "[[1.0, 0.0]]\n",
      "s.toml:5:", "plant.B: expected a matrix with 2 rows, got 1x1");
  const auto s = load_scenario_string(
      "[plant]\nmodel = \"linear\"\ndiscrete = true\nTs = 0.1\nA = [[1.1, 0.1], [0.0, 0.9]]\n"
      "B = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n",
      "s.toml");
  EXPECT_TRUE(s.model->discrete());
}

TEST(Scenario, DefaultScenarioLoads) {
  const auto s = default_scenario();
  EXPECT_EQ(s.plant.model, "cart_pole");
  EXPECT_EQ(s.name, "cart_pole");
}

TEST(Scenario, LinksAreValidated) {
  const std::string base = "[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n";
  expect_error(base + "[links.sensor.impair]\nloss = 1.5\n",
               "s.toml:5:", "links.sensor.impair.loss: must be in [0, 1], got 1.5");
  expect_error(base + "[links.sensor.impair]\nlost = 0.1\n",
               "s.toml:5:", "unknown key 'links.sensor.impair.lost'");
  expect_error(base + "[links.sensor]\ntransport = \"pigeon\"\n",
               "s.toml:5:", "links.sensor.transport: 'pigeon' is not one of: lcm");
  expect_error(base + "[links.radio]\nchannel = \"X\"\n", "s.toml:4:", "unknown key 'links.radio'");
  const auto s = load_scenario_string(
      base +
          "[links.actuation.impair]\ndelay_ms = 20\njitter = \"normal\"\njitter_ms = 2\n"
          "burst = { p_good_bad = 0.01, p_bad_good = 0.5 }\n",
      "s.toml");
  EXPECT_DOUBLE_EQ(s.links.actuation.impair.delay_s, 0.02);
  EXPECT_EQ(s.links.actuation.impair.jitter, JitterDistribution::kNormal);
  ASSERT_TRUE(s.links.actuation.impair.burst.has_value());
  EXPECT_DOUBLE_EQ(s.links.actuation.impair.burst->p_bad_good, 0.5);
  EXPECT_DOUBLE_EQ(s.links.sensor.impair.late_after_s, 0.1);  // defaults to Ts
  EXPECT_EQ(s.links.sensor.channel, "NCS_SENSOR");
}
