#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "ncs/core/models.hpp"

namespace ncs {
namespace {

// Cart-pole: a cart on a rail with a pole hinged on it, θ = 0 upright (the classic CTMS
// parameters). State (x [m], ẋ [m/s], θ [rad], θ̇ [rad/s]), input F [N], output (x, θ).
class CartPole final : public PlantModel {
 public:
  explicit CartPole(const ParameterSet& ps)
      : M_(parameter_scalar(ps, "cart_pole", "M")),
        m_(parameter_scalar(ps, "cart_pole", "m")),
        l_(parameter_scalar(ps, "cart_pole", "l")),
        I_(parameter_scalar(ps, "cart_pole", "I")),
        b_(parameter_scalar(ps, "cart_pole", "b")),
        g_(parameter_scalar(ps, "cart_pole", "g")) {}

  std::string kind() const override { return "cart_pole"; }
  int n() const override { return 4; }
  int m() const override { return 1; }
  int p() const override { return 2; }

  void dynamics(const Vector& x, const Vector& u, Vector& dx) const override {
    const double th = x(2), om = x(3), s = std::sin(th), c = std::cos(th);
    const double ml = m_ * l_;
    // [M+m, ml cosθ; ml cosθ, I+ml²] [ẍ; θ̈] = [F − bẋ + ml θ̇² sinθ; m g l sinθ]
    const double a11 = M_ + m_, a12 = ml * c, a22 = I_ + m_ * l_ * l_;
    const double r1 = u(0) - b_ * x(1) + ml * om * om * s, r2 = ml * g_ * s;
    const double det = a11 * a22 - a12 * a12;
    dx.resize(4);
    dx(0) = x(1);
    dx(1) = (a22 * r1 - a12 * r2) / det;
    dx(2) = om;
    dx(3) = (a11 * r2 - a12 * r1) / det;
  }
  void output(const Vector& x, const Vector&, Vector& y) const override {
    y.resize(2);
    y << x(0), x(2);
  }
  OperatingPoint operating_point() const override {
    return {Vector::Zero(4), Vector::Zero(1), Vector::Zero(2)};
  }
  StateSpace linearize(const Vector& x, const Vector& u) const override {
    if (x.cwiseAbs().maxCoeff() != 0.0 || u(0) != 0.0) return numerical_linearization(*this, x, u);
    const double a = M_ + m_, c = m_ * l_, J = I_ + m_ * l_ * l_, det = a * J - c * c;
    StateSpace ss;
    ss.A = Matrix::Zero(4, 4);
    ss.A(0, 1) = 1.0;
    ss.A(1, 1) = -J * b_ / det;
    ss.A(1, 2) = -c * c * g_ / det;
    ss.A(2, 3) = 1.0;
    ss.A(3, 1) = c * b_ / det;
    ss.A(3, 2) = a * c * g_ / det;
    ss.B = Matrix::Zero(4, 1);
    ss.B(1, 0) = J / det;
    ss.B(3, 0) = -c / det;
    ss.C = Matrix::Zero(2, 4);
    ss.C(0, 0) = 1.0;
    ss.C(1, 2) = 1.0;
    ss.D = Matrix::Zero(2, 1);
    return ss;
  }
  bool in_valid_region(const Vector& x, std::string* why) const override {
    if (!PlantModel::in_valid_region(x, why)) return false;
    if (std::abs(x(2)) >= std::numbers::pi / 2) {
      if (why) *why = fmt::format("the pole fell: |theta| = {:.3g} rad >= pi/2", std::abs(x(2)));
      return false;
    }
    return true;
  }
  std::vector<std::string> state_names() const override {
    return {"x [m]", "xdot [m/s]", "theta [rad]", "thetadot [rad/s]"};
  }
  std::vector<std::string> input_names() const override { return {"F [N]"}; }
  std::vector<std::string> output_names() const override { return {"x [m]", "theta [rad]"}; }

 private:
  double M_, m_, l_, I_, b_, g_;
};

[[maybe_unused]] const bool kRegistered = model_registry().add(
    "cart_pole",
    {{numeric_parameter("M", "kg", "cart mass", Vector::Constant(1, 0.5), positive_range()),
      numeric_parameter("m", "kg", "pole mass", Vector::Constant(1, 0.2), positive_range()),
      numeric_parameter("l", "m", "hinge to pole centre of mass", Vector::Constant(1, 0.3),
                        positive_range()),
      numeric_parameter("I", "kg m^2", "pole inertia about its centre of mass",
                        Vector::Constant(1, 0.006), non_negative_range()),
      numeric_parameter("b", "N s/m", "cart friction", Vector::Constant(1, 0.1),
                        non_negative_range()),
      numeric_parameter("g", "m/s^2", "gravity", Vector::Constant(1, 9.81), positive_range())},
     [](const ParameterSet& ps, const LinearModelMatrices*) {
       return std::make_unique<CartPole>(ps);
     },
     nullptr,
     {}});

}  // namespace
}  // namespace ncs
