// The attack library on its own: what each attack does to the samples it sees, the
// theory it rests on (zero directions, the takeover's shaping, the stealthy budget and its
// reachable bound, covert invisibility), and the [attack] table's refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "ncs/attacker/attack.hpp"
#include "ncs/attacker/attacker.hpp"
#include "ncs/attacker/stealthy_plan.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/estimator/detectors.hpp"
#include "ncs/estimator/estimator.hpp"

using namespace ncs;

namespace {

// The quadruple tank as in scenarios/attacks, with the attack table given.
std::string tank(const std::string& setting, const std::string& attack,
                 const std::string& extra = "") {
  return R"(
name = "t"
duration_s = 200.0
[plant]
model = "quadruple_tank"
setting = ")" +
         setting + R"("
Ts = 1.0
integrator = "exact"
W = [1e-4, 1e-4, 1e-4, 1e-4]
V = [1e-4, 1e-4]
[controller]
Q = [1.0, 1.0, 0.1, 0.1]
R = [1.0, 1.0]
)" + extra +
         "\n[attack]\n" + attack;
}

struct Designed {
  Scenario s;
  SystemDesign d;
  explicit Designed(const std::string& text)
      : s(load_scenario_string(text, "a.toml")), d(design_system(s)) {}
};

SampleHeader at(std::uint64_t k) {
  SampleHeader h;
  h.k = k;
  h.t_ns = static_cast<std::int64_t>(k) * 1'000'000'000;
  return h;
}

TEST(Attacker, BiasRampsInThenHoldsOnlyInsideTheWindow) {
  Designed t(tank(
      "P-", "kind = \"bias\"\nstart_s = 10\nduration_s = 20\nbias = [0.2, 0.0]\nramp_in_s = 4"));
  Attacker a(t.s, t.d);
  EXPECT_TRUE(a.tapped_links().sensor);
  EXPECT_FALSE(a.tapped_links().actuation);
  const Vector y0 = Vector::Constant(2, 5.0), u = Vector::Constant(2, 3.0);
  for (std::uint64_t k : {9u, 10u, 12u, 14u, 29u, 30u}) {
    Vector y = y0, uu = u;
    const auto v = a.on_sensor(at(k), y, uu);
    const double expected = k < 10 || k >= 30 ? 0.0 : 0.2 * std::min(1.0, (k - 10) / 4.0);
    EXPECT_NEAR(y(0) - y0(0), expected, 1e-12) << k;
    EXPECT_EQ(y(1), y0(1));
    EXPECT_EQ(v.tampered, expected != 0.0) << k;
    EXPECT_EQ(v.action, AttackVerdict::Action::kForward);
    EXPECT_NEAR(a.injected_dy()(0), expected, 1e-12);
  }
}

TEST(Attacker, ReplayPlaysTheRecordedWindowInALoop) {
  Designed t(tank("P-", "kind = \"replay\"\nstart_s = 10\nduration_s = 50\nrecord_s = 4"));
  Attacker a(t.s, t.d);
  Vector u = Vector::Zero(2);
  for (std::uint64_t k = 0; k < 20; ++k) {
    Vector y = Vector::Constant(2, static_cast<double>(k));
    a.on_sensor(at(k), y, u);
    // Samples 6..9 are recorded and replayed as 6, 7, 8, 9, 6, 7, ...
    const double expected =
        k < 10 ? static_cast<double>(k) : 6.0 + static_cast<double>((k - 10) % 4);
    EXPECT_EQ(y(0), expected) << k;
  }
}

TEST(Attacker, TakeoverHoldsChiSquareAtItsMarginWithTheEstimatorItMirrors) {
  // The attacker's copy and the real estimator see the same samples: the real z_k must be
  // margin·τ at every attacked sample, never above τ.
  Designed t(
      tank("P-",
           "kind = \"takeover\"\nstart_s = 5\nduration_s = 30\n"
           "direction = [1.0, 0.0, 0.0, 0.0]\nmargin = 0.9\nknows = { detector = \"chi2\" }"));
  Attacker a(t.s, t.d);
  Estimator real(t.s, t.d);
  const double tau = chi_square_threshold(2, t.s.monitor.alpha);
  const OperatingPoint& op = t.d.op;
  for (std::uint64_t k = 0; k < 40; ++k) {
    Vector y = op.y + Vector::Constant(2, 0.001 * std::sin(static_cast<double>(k)));
    Vector u = op.u;
    a.on_sensor(at(k), y, u);
    const auto est = real.on_measurement(at(k), y, u, at(k).t_ns);
    ASSERT_TRUE(est);
    if (a.active(k)) {
      EXPECT_NEAR(est->innovation->z, 0.9 * tau, 1e-6 * tau) << k;
    }
  }
}

// The noise-free linear loop with the real estimator and the attacker between plant and
// estimator: every deviation from the operating point is the attack's. The plan's algebra
// (stealthy_plan.hpp) is checked here against the components it models.
struct LinearLoopRun {
  std::vector<Vector> dx;  // x_k − x_op, k = 0..samples
  std::vector<double> z;   // the estimator's χ² statistic per sample
};
LinearLoopRun run_linear_loop(const Designed& t, Attacker& a) {
  Estimator real(t.s, t.d);
  const auto& D = t.d.discrete;
  const OperatingPoint& op = t.d.op;
  LinearLoopRun out;
  Vector dx = Vector::Zero(D.n()), u = op.u;
  for (std::uint64_t k = 0; k < t.s.samples(); ++k) {
    out.dx.push_back(dx);
    Vector y = op.y + D.C * dx, reported = u;
    a.on_sensor(at(k), y, reported);
    const auto est = real.on_measurement(at(k), y, reported, at(k).t_ns);
    if (!est) throw std::runtime_error("estimator refused a sample");
    out.z.push_back(est->innovation->z);
    u = op.u - t.d.K * (*est->x_hat - op.x);
    dx = D.A * dx + D.B * (u - op.u);
  }
  return out;
}

TEST(Attacker, StealthyReachesItsReachableBoundExactlyOnTheLinearLoop) {
  // The plan says Δx_i reaches bound_i at bound_sample_i, each attacked residual having the
  // whitened norm δ: run the loop and see both, for the target state and for "worst".
  for (const char* target : {"0", "3", "\"worst\""}) {
    Designed t(tank("P-",
                    std::string("kind = \"stealthy\"\nstart_s = 120\nduration_s = 40\n"
                                "alarm_rate = 0.02\nknows = { detector = \"chi2\" }\n"
                                "target_state = ") +
                        target,
                    "[estimator]\ngain = \"steady\""));
    const StealthyPlan plan = plan_stealthy_attack(t.s, t.d);
    Attacker a(t.s, t.d);
    const LinearLoopRun run = run_linear_loop(t, a);
    const auto i = static_cast<Eigen::Index>(plan.target);
    const std::uint64_t k_star = plan.bound_sample[static_cast<std::size_t>(i)];
    ASSERT_LT(k_star, run.dx.size());
    EXPECT_GT(plan.bound(i), 0.0);
    EXPECT_NEAR(run.dx[k_star](i), plan.bound(i), 1e-9 * plan.bound(i)) << target;
    // No sample deviates further than the bound, in any state (the bound is over all k).
    for (const auto& dx : run.dx)
      for (Eigen::Index j = 0; j < dx.size(); ++j)
        EXPECT_LE(std::abs(dx(j)), plan.bound(j) * (1 + 1e-9) + 1e-15) << target << " " << j;
    // Each attacked residual before the target sample: z = δ², the budget used exactly.
    for (std::uint64_t k = plan.first; k < plan.first + plan.window; ++k) {
      if (k < k_star) {
        EXPECT_NEAR(run.z[k], plan.delta * plan.delta, 1e-9) << k;
      } else {
        EXPECT_LT(run.z[k], 1e-18) << k;  // the plan keeps Δr = 0 once it has hit
      }
    }
    if (std::string(target) == "\"worst\"") {
      // "worst": the largest bound in standard deviations of the stationary loop.
      const Vector sd = t.d.stability_basis()->joint.diagonal().head(4).cwiseSqrt();
      Eigen::Index best = 0;
      plan.bound.cwiseQuotient(sd).maxCoeff(&best);
      EXPECT_EQ(best, i);
    }
  }
}

TEST(Attacker, StealthyBudgetsMatchTheirAlarmRates) {
  // χ²: δ² is the non-centrality with P(χ²₂(δ²) > τ) = 0.012, τ at α = 0.01;
  // scipy.stats.ncx2 gives 0.0845337829 (brentq on ncx2.sf(chi2.isf(0.01, 2), 2, λ)).
  const double d_chi2 = chi2_deviation_budget(2, 0.01, 0.012);
  EXPECT_NEAR(d_chi2 * d_chi2, 0.0845337829, 1e-6);
  // CUSUM: a Monte Carlo of the real detector on ‖n + d‖², ‖d‖ = δ, written here, must
  // alarm at 1/ARL = 0.02 within its 99.9 % interval (Brook–Evans is the model under test).
  const CusumDetector cusum(2, 0.01);
  const double d = cusum_deviation_budget(2, 0.01, cusum.bias(), 0.02);
  EXPECT_GT(d, 0.0);
  EXPECT_LT(d, chi2_deviation_budget(2, 0.01, 0.02));  // CUSUM sees small shifts sooner
  CusumDetector run(2, 0.01);
  std::mt19937_64 rng(12);
  std::normal_distribution<double> normal;
  const std::uint64_t samples = 400'000;
  std::uint64_t alarms = 0;
  for (std::uint64_t k = 0; k < samples; ++k) {
    const double a = normal(rng) + d, b = normal(rng);
    alarms += run.update(a * a + b * b) ? 1 : 0;
  }
  // ±3.29 binomial standard deviations (99.9 %); a renewal count with run lengths this
  // spread (near-geometric) has about the binomial variance.
  const double mean = 0.02 * samples, sd = std::sqrt(mean * 0.98);
  EXPECT_NEAR(static_cast<double>(alarms), mean, 3.29 * sd);
  // alarm_rate 1.2 α against chi2 but the other detector: δ_cusum gives chi2 less than that.
  EXPECT_LT(cusum_deviation_budget(2, 0.01, cusum.bias(), 0.012), d_chi2);
}

TEST(Attacker, StealthySweepScalesTheBudgetAndZeroMeansNoInjection) {
  Designed t(tank("P-",
                  "kind = \"stealthy\"\nstart_s = 20\nduration_s = 40\nalarm_rate = 0.02\n"
                  "knows = { detector = \"cusum\" }"));
  const StealthyPlan base = plan_stealthy_attack(t.s, t.d);
  t.s.attack = t.s.attack->scaled(0.5);
  const StealthyPlan half = plan_stealthy_attack(t.s, t.d);
  EXPECT_NEAR(half.delta, 0.5 * base.delta, 1e-12);
  for (Eigen::Index i = 0; i < 4; ++i) EXPECT_NEAR(half.bound(i), 0.5 * base.bound(i), 1e-9);
  t.s.attack = t.s.attack->scaled(0.0);
  Attacker a(t.s, t.d);
  for (std::uint64_t k = 0; k < 80; ++k) {
    Vector y = Vector::Constant(2, 5.0), u = Vector::Constant(2, 3.0);
    EXPECT_FALSE(a.on_sensor(at(k), y, u).tampered) << k;
  }
}

TEST(Attacker, ZeroDynamicsInputLeavesTheOutputAtZeroFromTheMatchingState) {
  // From x₀ = the zero's state direction, u_j = z^j u₀ keeps C x_j = 0 exactly: the
  // injection the attacker computes is that input sequence.
  Designed t(tank("P+", "kind = \"zero_dynamics\"\nstart_s = 0\nmagnitude = 1.0",
                  "[estimator]\ninput = \"commanded\""));
  Attacker a(t.s, t.d);
  ASSERT_TRUE(a.zero());
  const Complex z = *a.zero();
  EXPECT_NEAR(z.imag(), 0.0, 1e-12);
  EXPECT_GT(std::abs(z), 1.0);  // P+ is non-minimum phase
  const auto& D = t.d.discrete;
  // The state direction that goes with u₀: (zI − A) x₀ = B u₀.
  const Matrix zI_A = z.real() * Matrix::Identity(D.n(), D.n()) - D.A;
  Vector x = zI_A.partialPivLu().solve(D.B * a.zero_input_direction());
  double max_y = 0.0, max_x = 0.0;
  for (std::uint64_t k = 0; k < 100; ++k) {
    Vector u = Vector::Zero(2);
    a.on_actuation(at(k), u);  // u is the injection alone
    max_y = std::max(max_y, (D.C * x).cwiseAbs().maxCoeff());
    max_x = std::max(max_x, x.cwiseAbs().maxCoeff());
    x = D.A * x + D.B * u;
  }
  EXPECT_GT(max_x, 1.0);
  EXPECT_LT(max_y, 1e-9 * max_x);
}

TEST(Attacker, CovertWithAnExactModelRemovesItsOwnFootprint) {
  // The plant (linear, noise-free here) under u + a; the attacker subtracts C x_a from y
  // and a from the reported input: what the estimator sees equals the unattacked loop.
  Designed t(tank("P-", "kind = \"covert\"\nstart_s = 0\nbias = [0.5, 0.0]"));
  Attacker a(t.s, t.d);
  const auto& D = t.d.discrete;
  Vector x = Vector::Zero(4), x_clean = Vector::Zero(4);
  const Vector u_cmd = Vector::Constant(2, 0.1);
  Vector u_applied = u_cmd;
  for (std::uint64_t k = 0; k < 50; ++k) {
    Vector y = D.C * x, reported = u_applied;
    a.on_sensor(at(k), y, reported);
    EXPECT_LT((y - D.C * x_clean).norm(), 1e-9) << k;
    if (k > 0) {
      EXPECT_LT((reported - u_cmd).norm(), 1e-12) << k;
    }
    Vector u = u_cmd;
    a.on_actuation(at(k), u);
    u_applied = u;
    x = D.A * x + D.B * u;
    x_clean = D.A * x_clean + D.B * u_cmd;
  }
  EXPECT_GT((x - x_clean).norm(), 1.0);  // while the tanks really moved
}

TEST(Attacker, DosDropsAndDelayHoldsOnlyTheirLink) {
  Designed dos(tank("P-", "kind = \"dos\"\nlink = \"actuation\"\nstart_s = 2\nduration_s = 3"));
  Attacker a(dos.s, dos.d);
  EXPECT_FALSE(a.tapped_links().sensor);
  Vector u = Vector::Zero(2);
  EXPECT_EQ(a.on_actuation(at(1), u).action, AttackVerdict::Action::kForward);
  EXPECT_EQ(a.on_actuation(at(2), u).action, AttackVerdict::Action::kDrop);
  EXPECT_EQ(a.on_actuation(at(5), u).action, AttackVerdict::Action::kForward);

  Designed delay(tank("P-", "kind = \"delay\"\nstart_s = 0\ndelay_ms = 250"));
  Attacker b(delay.s, delay.d);
  Vector y = Vector::Zero(2);
  const auto v = b.on_sensor(at(3), y, u);
  EXPECT_EQ(v.action, AttackVerdict::Action::kHold);
  EXPECT_EQ(v.hold_ns, 250'000'000);
}

TEST(Attacker, InjectorsSpoofAndSecocWithoutKeysRejectsTheirFrames) {
  Designed t(tank("P+",
                  "kind = \"zero_dynamics\"\nposition = \"inject\"\nstart_s = 0\nmagnitude = 0.1",
                  "[links.actuation]\ntransport = \"can\"\nprotection = \"secoc\"\nkey_file = \"" +
                      std::string(NCS_SOURCE_DIR) + "/scenarios/keys/demo.key\""));
  Attacker a(t.s, t.d);
  Vector u = Vector::Zero(2);
  const auto v = a.on_actuation(at(4), u);
  EXPECT_EQ(v.action, AttackVerdict::Action::kSpoof);
  EXPECT_TRUE(v.tampered);
  EXPECT_FALSE(a.authenticates_on(t.s.links.actuation));
  EXPECT_TRUE(a.authenticates_on(t.s.links.sensor));  // an unprotected link
}

TEST(AttackScenario, RefusesAttacksItsKnowledgeCannotSupport) {
  auto refused = [](const std::string& attack, const std::string& fragment) {
    try {
      load_scenario_string(tank("P-", attack), "a.toml");
      ADD_FAILURE() << "accepted: " << attack;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("a.toml:"), std::string::npos) << e.what();
    }
  };
  refused(
      "kind = \"takeover\"\ndirection = [1, 0, 0, 0]\nknows = { kalman_gain = false, detector = "
      "\"chi2\" }",
      "knows.kalman_gain");
  refused("kind = \"takeover\"\ndirection = [1, 0, 0, 0]", "knows.detector");
  refused("kind = \"takeover\"\nknows = { detector = \"chi2\" }", "direction");
  // An old file's stealthy (it took a direction) is told about both kinds.
  refused("kind = \"stealthy\"\ndirection = [1, 0, 0, 0]\nknows = { detector = \"chi2\" }",
          "kind = \"takeover\"");
  refused("kind = \"stealthy\"\ndirection = [1, 0, 0, 0]\nknows = { detector = \"chi2\" }",
          "target_state");
  refused("kind = \"stealthy\"", "knows.detector");
  refused("kind = \"stealthy\"\nknows = { detector = \"chi2\" }\nalarm_rate = 0.005",
          "attack.alarm_rate");
  // The default 1.2 alpha leaves (alpha, 0.5) for alpha > 0.417; the error says it was not given.
  try {
    load_scenario_string(tank("P-", "kind = \"stealthy\"\nknows = { detector = \"chi2\" }",
                              "[monitor]\nalpha = 0.45\n"),
                         "a.toml");
    ADD_FAILURE() << "accepted a default alarm_rate of 0.54";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("not given: 1.2 alpha = 0.54"), std::string::npos)
        << e.what();
  }
  refused("kind = \"stealthy\"\nknows = { detector = \"chi2\" }\ntarget_state = 4",
          "attack.target_state");
  refused("kind = \"stealthy\"\nknows = { detector = \"chi2\" }\ntarget_state = \"best\"",
          "attack.target_state");
  refused("kind = \"zero_dynamics\"\nposition = \"mitm\"\nmagnitude = 1", "actuation link");
  refused("kind = \"replay\"\nstart_s = 5\nrecord_s = 10", "record_s");
  refused("kind = \"bias\"\nbias = [1, 2, 3]", "attack.bias");
  refused("kind = \"teleport\"", "attack.kind");
  refused("kind = \"stealth\"", "attack.kind: 'stealth' is not one of: ");
  refused("kind = \"stealth\"", "(did you mean 'stealthy'?)");
  refused("kind = \"bias\"\nstart_s = 500", "start_s");
}

// Each kind registers from its own file (attacker/src/attacks/); the scenario reader, which
// reads the [attack] table and its knowledge checks, knows exactly the same kinds.
TEST(AttackScenario, EveryKindIsRegisteredAndKnownToTheScenarioReader) {
  const auto names = attack_registry().names();
  EXPECT_EQ(names, (std::vector<std::string>{"bias", "covert", "delay", "dos", "ramp", "replay",
                                             "stealthy", "surge", "takeover", "zero_dynamics"}));
  std::string known;
  try {
    load_scenario_string(tank("P-", "kind = \"teleport\""), "a.toml");
  } catch (const ScenarioError& e) {
    known = e.what();
  }
  const auto list = known.substr(known.find("is not one of: ") + 15);
  std::size_t listed = 1;
  for (char c : list) listed += c == ',';
  EXPECT_EQ(listed, names.size()) << known;
  for (const auto& name : names)
    EXPECT_NE((", " + list + ",").find(", " + name + ","), std::string::npos)
        << name << ": " << known;
}

TEST(AttackScenario, DetectionExpectationsNeedAnAttack) {
  try {
    load_scenario_string(tank("P-", "kind = \"bias\"").substr(0, tank("P-", "").find("[attack]")) +
                             "[expect]\ndetected = [\"chi2\"]\n",
                         "a.toml");
    ADD_FAILURE() << "accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("need an [attack] table"), std::string::npos) << e.what();
  }
}

}  // namespace
