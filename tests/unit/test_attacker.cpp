// The attack library on its own: what each attack does to the samples it sees, the
// theory it rests on (zero directions, the stealthy budget, covert invisibility), and
// the [attack] table's refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "ncs/attacker/attack.hpp"
#include "ncs/attacker/attacker.hpp"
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

TEST(Attacker, StealthyHoldsChiSquareAtItsMarginWithTheEstimatorItMirrors) {
  // The attacker's copy and the real estimator see the same samples: the real z_k must be
  // margin·τ at every attacked sample, never above τ.
  Designed t(
      tank("P-",
           "kind = \"stealthy\"\nstart_s = 5\nduration_s = 30\n"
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
      "kind = \"stealthy\"\ndirection = [1, 0, 0, 0]\nknows = { kalman_gain = false, detector = "
      "\"chi2\" }",
      "knows.kalman_gain");
  refused("kind = \"stealthy\"\ndirection = [1, 0, 0, 0]", "knows.detector");
  refused("kind = \"stealthy\"\nknows = { detector = \"chi2\" }", "direction");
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
                                             "stealthy", "surge", "zero_dynamics"}));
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
