// Plant simulation: RK4 accuracy at the default sub-step count, exact ZOH, saturation.
#include <gtest/gtest.h>

#include "ncs/plant/plant_simulator.hpp"

using namespace ncs;

namespace {

// Open-loop trajectory of the cart-pole under a fixed input sequence (noise-free).
Matrix trajectory(int substeps, Integrator integrator) {
  Scenario s = default_scenario();
  s.plant.W.setZero();
  s.plant.V.setZero();
  s.plant.substeps = substeps;
  s.plant.integrator = integrator;
  s.plant.x0 << 0.0, 0.0, 0.05, 0.0;
  PlantSimulator p(s.model, s.plant, 1);
  Matrix X(4, 50);
  for (int k = 0; k < 50; ++k) {
    p.advance_to(k * p.period_ns());
    p.sample();
    X.col(k) = p.state();
    p.apply(Vector::Constant(1, std::sin(0.3 * k)));
  }
  return X;
}

}  // namespace

TEST(Plant, Rk4AtDefaultSubstepsMatchesAFineReference) {
  // 4 sub-steps of 2.5 ms on the cart-pole (fastest mode ~5.6 rad/s) against 256.
  const Matrix coarse = trajectory(PlantConfig{}.substeps, Integrator::kRk4);
  const Matrix fine = trajectory(256, Integrator::kRk4);
  EXPECT_LT((coarse - fine).cwiseAbs().maxCoeff(), 1e-7);
  // And the nonlinear plant really differs from its linearisation at 0.05 rad and beyond.
  const Matrix linear = trajectory(1, Integrator::kExact);
  EXPECT_GT((coarse - linear).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(Plant, ExactZohAgreesWithRk4OnALinearModel) {
  Scenario s = load_scenario_string(
      "[plant]\nmodel = \"double_integrator\"\nTs = 0.1\nx0 = [1.0, -0.5]\n", "di.toml");
  PlantConfig rk = s.plant, ex = s.plant;
  rk.integrator = Integrator::kRk4;
  rk.substeps = 50;
  ex.integrator = Integrator::kExact;
  PlantSimulator a(s.model, rk, 1), b(s.model, ex, 1);
  for (int k = 0; k < 20; ++k) {
    // Change the input mid-interval too: both must integrate piecewise.
    for (auto* p : {&a, &b}) {
      p->advance_to(k * p->period_ns());
      p->sample();
      p->apply(Vector::Constant(1, 0.1 * k));
      p->advance_to(k * p->period_ns() + p->period_ns() / 3);
      p->apply(Vector::Constant(1, -0.05 * k));
    }
    EXPECT_LT((a.state() - b.state()).norm(), 1e-9) << k;
  }
}

TEST(Plant, SaturatesAndFlagsTheAppliedInput) {
  Scenario s = default_scenario();
  PlantSimulator p(s.model, s.plant, 1);
  EXPECT_TRUE(p.apply(Vector::Constant(1, 100.0)));
  EXPECT_EQ(p.applied_input()(0), 20.0);
  p.advance_to(0);
  EXPECT_EQ(p.sample().header.flags & kFlagSaturated, kFlagSaturated);
  EXPECT_FALSE(p.apply(Vector::Constant(1, 3.0)));
  EXPECT_EQ(p.applied_input()(0), 3.0);
  // A NaN command is refused: the previous input is held, and flagged.
  EXPECT_TRUE(p.apply(Vector::Constant(1, std::nan(""))));
  EXPECT_EQ(p.applied_input()(0), 3.0);
}

TEST(Plant, ReportsTheTimeAveragedAppliedInput) {
  Scenario s = default_scenario();
  PlantSimulator p(s.model, s.plant, 1);
  p.advance_to(0);
  p.sample();
  p.apply(Vector::Constant(1, 2.0));
  p.advance_to(p.period_ns() / 4);
  p.apply(Vector::Constant(1, 6.0));
  p.advance_to(p.period_ns());
  EXPECT_NEAR(p.sample().u_applied(0), 0.25 * 2.0 + 0.75 * 6.0, 1e-12);
}

TEST(Plant, MissingCommandRuleDecidesAPeriodWithoutItsCommand) {
  // Command 0 arrives, command 1 is lost: period 1 gets the held command (hold) or u⁰
  // (zero), and the plant reports what it applied; command 2 acts again under both rules.
  for (const auto rule : {MissingCommand::kHold, MissingCommand::kZero}) {
    Scenario s = default_scenario();
    s.plant.missing_command = rule;
    s.plant.actuation_timeout_s = 0.0;
    const double u0 = s.model->operating_point().u(0);
    PlantSimulator p(s.model, s.plant, 1);
    p.advance_to(0);
    p.sample();
    ASSERT_TRUE(p.apply_command(0, Vector::Constant(1, 2.0)));
    p.advance_to(p.period_ns());
    EXPECT_NEAR(p.sample().u_applied(0), 2.0, 1e-12);
    EXPECT_EQ(p.applied_input()(0), rule == MissingCommand::kHold ? 2.0 : u0);
    p.advance_to(2 * p.period_ns());
    EXPECT_NEAR(p.sample().u_applied(0), rule == MissingCommand::kHold ? 2.0 : u0, 1e-12);
    ASSERT_TRUE(p.apply_command(2, Vector::Constant(1, -1.0)));
    p.advance_to(3 * p.period_ns());
    EXPECT_NEAR(p.sample().u_applied(0), -1.0, 1e-12);
  }
}
