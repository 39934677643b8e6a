// zero_dynamics: an actuator injection along the plant's invariant zero farthest out,
// a_j = magnitude · Re(z^j u₀): from a matching state it leaves the output untouched.
#include <Eigen/SVD>
#include <cmath>

#include "ncs/attacker/attack.hpp"
#include "ncs/core/table_reader.hpp"

namespace ncs {
namespace {

// The null vector [x; u] of the Rosenbrock matrix [zI − A, −B; C, D] at an invariant zero z:
// an input u·z^k from the state x·z^k leaves the output at zero.
Eigen::VectorXcd zero_direction(const StateSpace& d, Complex z) {
  const int n = d.n(), m = d.m(), p = d.p();
  Eigen::MatrixXcd R(n + p, n + m);
  R.topLeftCorner(n, n) = z * Eigen::MatrixXcd::Identity(n, n) - d.A.cast<Complex>();
  R.topRightCorner(n, m) = -d.B.cast<Complex>();
  R.bottomLeftCorner(p, n) = d.C.cast<Complex>();
  R.bottomRightCorner(p, m) = d.D.cast<Complex>();
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(R, Eigen::ComputeFullV);
  return svd.matrixV().col(n + m - 1);
}

class ZeroDynamics final : public Attack {
 public:
  explicit ZeroDynamics(const AttackContext& c) : magnitude_(c.config.magnitude) {
    const SystemDesign& d = c.design;
    if (d.invariant_zeros_discrete.empty())
      throw DesignError("zero_dynamics: the discrete plant has no invariant zeros");
    // The zero farthest out: on a non-minimum-phase plant it grows, and the state follows it.
    zero_ = d.invariant_zeros_discrete.front();
    for (const Complex& z : d.invariant_zeros_discrete)
      if (std::abs(z) > std::abs(zero_)) zero_ = z;
    const Eigen::VectorXcd v = zero_direction(d.discrete, zero_);
    Eigen::VectorXcd u = v.tail(d.discrete.m());
    const double scale = u.cwiseAbs().maxCoeff();
    if (!(scale > 1e-12))
      throw DesignError("zero_dynamics: the zero's input direction is zero (a state-only zero)");
    u /= scale;
    // Rotate so the largest entry is real: the real trajectory Re(z^k u) then starts at u.
    Eigen::Index i;
    u.cwiseAbs().maxCoeff(&i);
    u *= std::conj(u(i)) / std::abs(u(i));
    u_re_ = u.real();
    u_im_ = u.imag();
  }
  AttackVerdict on_actuation(const AttackStep& step, Vector& du) override {
    // a_j = magnitude · Re(z^j u₀), j samples into the attack.
    const Complex zj = std::pow(zero_, static_cast<double>(step.k - step.first));
    du = magnitude_ * (zj.real() * u_re_ - zj.imag() * u_im_);
    return {};
  }
  std::optional<Complex> zero() const override { return zero_; }
  const Vector& zero_input_direction() const override { return u_re_; }

 private:
  double magnitude_;
  Complex zero_;
  Vector u_re_;  // real part of the input direction, |·|∞ = 1
  Vector u_im_;
};

[[maybe_unused]] const bool kRegistered = attack_registry().add("zero_dynamics", [] {
  AttackKind k;
  k.links = AttackLinks::kActuation;
  k.actuator_default = true;
  k.may_sit_on_actuator = true;
  k.check = [](TableReader& r, const AttackConfig& a, const Scenario&) {
    r.require(a.knows.model, "knows", "zero_dynamics needs knows.model");
    r.require(a.position == AttackPosition::kActuator || a.position == AttackPosition::kInject,
              "position",
              "zero_dynamics acts on the actuation link: position \"actuator\" or \"inject\"");
    r.require(a.magnitude > 0.0, "magnitude", "zero_dynamics needs magnitude > 0");
  };
  k.scale = [](AttackConfig& a, double f) { a.magnitude *= f; };
  k.make = [](const AttackContext& c) -> std::unique_ptr<Attack> {
    return std::make_unique<ZeroDynamics>(c);
  };
  return k;
}());

}  // namespace
}  // namespace ncs
