// Delay-aware discretisation (issue 12, item 5): the delayed ZOH, what the plant reports
// about the inputs that acted over a period, the filter's model under a known delay, and
// the χ² monitor's calibration on a continuous plant with a fast mode, over many seeds.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <boost/math/distributions/binomial.hpp>
#include <cmath>
#include <cstdio>

#include "ncs/core/system_design.hpp"
#include "ncs/launch/simulation.hpp"
#include "ncs/plant/plant_simulator.hpp"

using namespace ncs;

namespace {

StateSpace fast_mode_plant() {
  StateSpace s;
  s.A = Matrix{{0.0, 1.0}, {0.0, -20.0}};
  s.B = Matrix{{0.0}, {20.0}};
  s.C = Matrix{{1.0, 0.0}};
  s.D = Matrix::Zero(1, 1);
  return s;
}

// The plant of issue 12 (a position with a 50 ms velocity mode, Ts = 50 ms) in an LQR loop,
// χ² at α = 1 %, the sensor link delayed by `sensor_ms`. `discrete` gives the same plant as
// its ZOH discretisation, on which a fraction of a period changes nothing.
std::string fast_mode_scenario(double sensor_ms, bool delay_known, std::uint64_t seed,
                               double duration_s, bool discrete = false,
                               const char* input = "applied", const char* plant_noise = "") {
  std::string matrices = "A = [[0.0, 1.0], [0.0, -20.0]]\nB = [[0.0], [20.0]]\n";
  if (discrete) {
    const auto d = discretize_zoh(fast_mode_plant(), 0.05);
    matrices = fmt::format(
        "discrete = true\nA = [[{:.17g}, {:.17g}], [{:.17g}, {:.17g}]]\n"
        "B = [[{:.17g}], [{:.17g}]]\n",
        d.A(0, 0), d.A(0, 1), d.A(1, 0), d.A(1, 1), d.B(0, 0), d.B(1, 0));
  }
  // Velocity noise that the loop answers with large command steps, a precise position
  // sensor: the model error Γ₁ (u_{k−1} − u_k) then shows in the residual.
  const std::string noise = *plant_noise ? plant_noise : "W = [1e-8, 1e-2]\nV = [1e-8]\n";
  return fmt::format(R"(name = "fast_mode_delay"
seed = {}
duration_s = {}
[plant]
model = "linear"
Ts = 0.05
{}C = [[1.0, 0.0]]
{}
[controller]
kind = "lqr"
Q = [1.0, 0.01]
R = [0.001]
[estimator]
kind = "kalman"
input = "{}"
delay_known = {}
W = [1e-8, 1e-2]
V = [1e-8]
[monitor]
alpha = 0.01
detectors = ["chi2"]
[links.sensor.impair]
delay_ms = {}
)",
                     seed, duration_s, matrices, noise, input, delay_known ? "true" : "false",
                     sensor_ms);
}

struct Pooled {
  std::uint64_t alarms = 0, monitored = 0;
  double rate() const { return static_cast<double>(alarms) / static_cast<double>(monitored); }
};

Pooled chi2_false_alarms(double sensor_ms, bool delay_known, bool discrete = false,
                         const char* input = "applied") {
  // 20 seeds of 10,000 samples: 200,000 χ² tests, each independent under the right model.
  Pooled p;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Scenario s = load_scenario_string(
        fast_mode_scenario(sensor_ms, delay_known, seed, 500.0, discrete, input), "fast.toml");
    const auto r = simulate(s, design_system(s), {seed, nullptr});
    EXPECT_TRUE(r.score.stable) << r.score.unstable_reason;
    EXPECT_EQ(r.score.detectors.size(), 1u);
    p.alarms += r.score.detectors.at(0).alarms;
    p.monitored += r.score.detectors.at(0).monitored;
  }
  return p;
}

// The two-sided 99 % interval of the alarm count of a calibrated detector, Binomial(n, α).
std::pair<double, double> binomial_99(std::uint64_t n, double alpha) {
  const boost::math::binomial_distribution<> b(static_cast<double>(n), alpha);
  return {boost::math::quantile(b, 0.005),
          boost::math::quantile(boost::math::complement(b, 0.005))};
}

}  // namespace

TEST(DelayedZoh, NoFractionIsPlainZohAndWholePeriodsCountInNanoseconds) {
  const StateSpace c = fast_mode_plant();
  const auto plain = discretize_zoh(c, 0.05);
  const auto z = discretize_zoh_delayed(c, 0.05, 0.1);  // exactly two periods
  EXPECT_EQ(z.whole_periods, 2);
  EXPECT_EQ(z.fraction_s, 0.0);
  EXPECT_LT((z.Phi - plain.A).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((z.Gamma0 - plain.B).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(z.Gamma1.cwiseAbs().maxCoeff(), 0.0);
  const auto f = discretize_zoh_delayed(c, 0.05, 0.015);
  EXPECT_EQ(f.whole_periods, 0);
  EXPECT_NEAR(f.fraction_s, 0.015, 1e-15);
  EXPECT_LT((f.Gamma0 + f.Gamma1 - plain.B).cwiseAbs().maxCoeff(), 1e-14);
  // The fast mode forgets the input before the switch: its share of the velocity's step
  // is (1 − e^{−20τ}) e^{−20(Ts−τ)} / (1 − e^{−20 Ts}) = 0.204, not the time share 0.3
  // that a time-averaged input would give it.
  const double share = (1 - std::exp(-0.3)) * std::exp(-0.7) / (1 - std::exp(-1.0));
  EXPECT_NEAR(f.Gamma1(1, 0) / plain.B(1, 0), share, 1e-12);
  EXPECT_EQ(f.augmented().n(), 3);                                       // x and u_{k−1}
  EXPECT_EQ(discretize_zoh_delayed(c, 0.05, 0.065).augmented().n(), 4);  // and u_{k−2}
}

TEST(DelayedZoh, RefusesBadArgumentsByName) {
  const StateSpace c = fast_mode_plant();
  EXPECT_THROW(discretize_zoh_delayed(c, 0.05, -1e-3), std::invalid_argument);
  EXPECT_THROW(discretize_zoh_delayed(c, 0.05, std::nan("")), std::invalid_argument);
  EXPECT_THROW(discretize_zoh_delayed(c, 0.0, 0.01), std::invalid_argument);
  StateSpace d = discretize_zoh(c, 0.05);
  EXPECT_THROW(discretize_zoh_delayed(d, 0.1, 0.01), std::invalid_argument);  // other Ts
  try {
    discretize_zoh_delayed(c, 0.05, -1e-3);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("delay"), std::string::npos) << e.what();
  }
  // A delay the estimator cannot follow is refused by the design, naming the key.
  const Scenario s =
      load_scenario_string(fast_mode_scenario(1000.0 * 0.05 * 200, true, 1, 20.0), "far.toml");
  try {
    design_system(s);
    ADD_FAILURE() << "a 200-period known delay was accepted";
  } catch (const DesignError& e) {
    EXPECT_NE(std::string(e.what()).find("delay_known"), std::string::npos) << e.what();
  }
}

TEST(DelayedZoh, PlantReportsBothInputsOfAPeriodAndTheSwitch) {
  const Scenario s = load_scenario_string(fast_mode_scenario(0.0, true, 1, 1.0), "p.toml");
  PlantSimulator p(s.model, s.plant, 1);
  p.advance_to(0);
  p.sample();
  p.apply(Vector::Constant(1, 2.0));
  p.advance_to(p.period_ns());
  p.sample();
  const std::int64_t switch_at = p.period_ns() + 15'000'000;
  p.advance_to(switch_at);
  p.apply(Vector::Constant(1, 6.0));
  p.advance_to(2 * p.period_ns());
  const Measurement& m = p.sample();
  EXPECT_EQ(m.u_start(0), 2.0);
  EXPECT_EQ(m.u_end(0), 6.0);
  EXPECT_EQ(m.switch_ns, switch_at);
  EXPECT_NEAR(m.u_applied(0), 0.3 * 2.0 + 0.7 * 6.0, 1e-12);  // the truth's time average
  // A period without a command: both ends the same, no switch inside it.
  p.advance_to(3 * p.period_ns());
  const Measurement& q = p.sample();
  EXPECT_EQ(q.u_start(0), 6.0);
  EXPECT_EQ(q.u_end(0), 6.0);
  EXPECT_EQ(q.switch_ns, 2 * p.period_ns());
}

// Without noise the filter's prediction is the plant's next state exactly when its model
// is: with the known delay of 15 ms (a fraction), 65 ms (a period and a fraction) and in
// both input modes the prediction error stays at rounding; the delay-unaware model errs.
TEST(DelayedZoh, NoiseFreeFilterPredictsExactlyWithTheKnownDelay) {
  const char* silent = "W = [0.0, 0.0]\nV = [0.0]\n";
  for (const double ms : {15.0, 65.0}) {
    for (const char* input : {"applied", "commanded"}) {
      for (const MissingCommand rule : {MissingCommand::kHold, MissingCommand::kZero}) {
      double err[2];
      for (const bool known : {true, false}) {
        Scenario s = load_scenario_string(
            fast_mode_scenario(ms, known, 1, 5.0, false, input, silent), "quiet.toml");
        // zero: u⁰ from each sample until its command lands, so Γ₁ weighs u⁰, not the last.
        s.plant.missing_command = rule;
        Vector x0(2);
        x0 << 0.05, 0.0;  // a transient to drive the commands, known to the filter
        s.plant.x0 = x0;
        s.estimator.x0 = x0;
        const auto r = simulate(s, design_system(s), {1, nullptr});
        const auto& e = r.score.estimation.all.rms_prediction_error;
        ASSERT_EQ(e.size(), 2);
        err[known ? 0 : 1] = e.cwiseAbs().maxCoeff();
      }
      EXPECT_LT(err[0], 1e-12) << ms << " ms, " << input << ", " << to_string(rule)
                               << ": known delay";
      EXPECT_GT(err[1], 1e-5) << ms << " ms, " << input << ", " << to_string(rule)
                              << ": unaware";
      }
    }
  }
}

// The claim of issue 12, item 5: with the delay known, χ² false alarms sit inside the 99 %
// binomial interval of α at 15 and 25 ms sensor delay; treating each command as acting
// over the whole period puts them above it at 25 ms. The discrete plant is the control.
TEST(DelayedZoh, ChiSquareStaysCalibratedUnderSensorDelay) {
  const double alpha = 0.01;
  for (const double ms : {15.0, 25.0}) {
    const Pooled known = chi2_false_alarms(ms, true);
    const Pooled unaware = chi2_false_alarms(ms, false);
    const Pooled discrete = chi2_false_alarms(ms, false, true);
    const auto [lo, hi] = binomial_99(known.monitored, alpha);
    std::printf(
        "sensor delay %.0f ms, %llu samples: known %.4f %%, unaware %.4f %%, discrete plant "
        "%.4f %%; 99 %% interval of alpha [%.4f, %.4f] %%\n",
        ms, static_cast<unsigned long long>(known.monitored), 100 * known.rate(),
        100 * unaware.rate(), 100 * discrete.rate(),
        100 * lo / static_cast<double>(known.monitored),
        100 * hi / static_cast<double>(known.monitored));
    EXPECT_GE(static_cast<double>(known.alarms), lo) << ms << " ms";
    EXPECT_LE(static_cast<double>(known.alarms), hi) << ms << " ms";
    // Unaware, the plant reports the period's time average (no known delay to split the
    // period at), which errs less than a value at t_k would; at 15 ms its excess is within
    // the interval, at 25 ms above it.
    if (ms > 20.0) {
      EXPECT_GT(static_cast<double>(unaware.alarms),
                binomial_99(unaware.monitored, alpha).second)
          << ms << " ms: the delay-unaware model should be miscalibrated";
    }
    const auto [dlo, dhi] = binomial_99(discrete.monitored, alpha);
    EXPECT_GE(static_cast<double>(discrete.alarms), dlo) << ms << " ms, discrete";
    EXPECT_LE(static_cast<double>(discrete.alarms), dhi) << ms << " ms, discrete";
  }
}

// The design checks the loop that the known delay makes: x⁺ = 1.5 x + u with the pole placed
// at 0.1 (K = 1.4) is stable without delay, but one period of actuation delay makes it
// x⁺ = 1.5 x − 1.4 x_{k−1}, whose roots of z² − 1.5 z + 1.4 have |z| = √1.4 (their product).
TEST(DelayedZoh, DesignChecksTheLoopTheKnownDelayMakes) {
  const auto scenario = [](double actuation_ms, bool known) {
    return load_scenario_string(fmt::format(R"(name = "delayed_loop"
duration_s = 1.0
[plant]
model = "linear"
discrete = true
Ts = 0.1
A = [[1.5]]
B = [[1.0]]
C = [[1.0]]
W = [1e-4]
V = [1e-4]
[controller]
kind = "place"
poles = [0.1]
[estimator]
delay_known = {}
[links.actuation.impair]
delay_ms = {}
)",
                                            known ? "true" : "false", actuation_ms),
                                "loop.toml");
  };
  const SystemDesign none = design_system(scenario(0.0, true));
  EXPECT_TRUE(none.eig_controller_delayed.empty());
  EXPECT_TRUE(unstable_closed_loop_eigenvalues(none).empty());
  const SystemDesign one = design_system(scenario(100.0, true));
  ASSERT_EQ(one.eig_controller_delayed.size(), 2u);
  for (const auto z : one.eig_controller_delayed) EXPECT_NEAR(std::abs(z), std::sqrt(1.4), 1e-12);
  EXPECT_EQ(unstable_closed_loop_eigenvalues(one).size(), 2u);
  // A fraction of a period changes nothing for a discrete plant, and an unknown delay is
  // not the design's to check.
  EXPECT_TRUE(design_system(scenario(40.0, true)).eig_controller_delayed.empty());
  EXPECT_TRUE(unstable_closed_loop_eigenvalues(design_system(scenario(100.0, false))).empty());
}
