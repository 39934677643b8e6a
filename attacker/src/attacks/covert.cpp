// covert: an actuator injection (bias on u) hidden from the estimator by taking the
// attacker's model of its effect out of y and the injection out of the reported input.
#include <vector>

#include "ncs/attacker/attack.hpp"
#include "ncs/core/table_reader.hpp"

namespace ncs {
namespace {

constexpr std::size_t kHistory = 64;

class Covert final : public Attack {
 public:
  explicit Covert(const AttackContext& c)
      : A_(c.design.discrete.A),
        B_((1.0 + c.config.model_error) * c.design.discrete.B),
        C_(c.design.discrete.C),
        injection_(c.config.bias),
        x_(Vector::Zero(c.design.discrete.n())),
        history_(kHistory, Vector::Zero(c.design.discrete.m())),
        history_k_(kHistory, ~0ull) {}

  AttackVerdict on_sensor(const AttackStep& step, Vector& y, Vector& u_applied) override {
    // The estimator must see the loop as if the injection never happened: take its effect
    // out of y, and the injection out of the input the plant reports.
    if (step.k > 0) {
      const std::uint64_t j = step.k - 1;
      const Vector a =
          history_k_[j % kHistory] == j ? history_[j % kHistory] : Vector::Zero(B_.cols()).eval();
      x_ = A_ * x_ + B_ * a;
      u_applied -= a;
    }
    y -= C_ * x_;
    AttackVerdict v;
    v.tampered = step.k > 0 && step.on;  // even when the correction happens to be zero
    return v;
  }
  AttackVerdict on_actuation(const AttackStep& step, Vector& du) override {
    du = injection_;
    history_[step.k % kHistory] = du;
    history_k_[step.k % kHistory] = step.k;
    return {};
  }

 private:
  Matrix A_, B_, C_;  // the attacker's model of the plant (B with its model error)
  Vector injection_;
  Vector x_;                     // what the injection has done to the state so far
  std::vector<Vector> history_;  // a_k by k mod size
  std::vector<std::uint64_t> history_k_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("covert", [] {
  AttackKind k;
  k.links = AttackLinks::kSensorAndActuation;
  k.input_bias = true;
  k.check = [](TableReader& r, const AttackConfig& a, const Scenario&) {
    r.require(a.knows.model, "knows", "covert needs knows.model");
    r.require(a.position == AttackPosition::kMitm, "position",
              "covert needs the mitm position on both sensor and actuation links");
  };
  // The question a covert sweep asks is how good the model must be, and the exact-model
  // base has no size to scale: the factors are the relative model errors themselves.
  k.scale = [](AttackConfig& a, double f) { a.model_error = f; };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<Covert>(c);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
