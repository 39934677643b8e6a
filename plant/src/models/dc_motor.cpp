#include <fmt/format.h>

#include "ncs/core/models.hpp"

namespace ncs {
namespace {

// DC motor with position measured (CTMS parameters). State (θ [rad], ω [rad/s], i [A]),
// input armature voltage [V], output θ.
class DcMotor final : public PlantModel {
 public:
  explicit DcMotor(const ParameterSet& ps)
      : J_(parameter_scalar(ps, "dc_motor", "J")),
        b_(parameter_scalar(ps, "dc_motor", "b")),
        K_(parameter_scalar(ps, "dc_motor", "K")),
        R_(parameter_scalar(ps, "dc_motor", "R")),
        L_(parameter_scalar(ps, "dc_motor", "L")) {}
  std::string kind() const override { return "dc_motor"; }
  int n() const override { return 3; }
  int m() const override { return 1; }
  int p() const override { return 1; }
  bool is_linear() const override { return true; }
  void dynamics(const Vector& x, const Vector& u, Vector& dx) const override {
    dx.resize(3);
    dx(0) = x(1);
    dx(1) = (-b_ * x(1) + K_ * x(2)) / J_;
    dx(2) = (-K_ * x(1) - R_ * x(2) + u(0)) / L_;
  }
  void output(const Vector& x, const Vector&, Vector& y) const override {
    y.resize(1);
    y(0) = x(0);
  }
  OperatingPoint operating_point() const override {
    return {Vector::Zero(3), Vector::Zero(1), Vector::Zero(1)};
  }
  StateSpace linearize(const Vector&, const Vector&) const override {
    StateSpace ss;
    ss.A.resize(3, 3);
    ss.A << 0, 1, 0, 0, -b_ / J_, K_ / J_, 0, -K_ / L_, -R_ / L_;
    ss.B = Matrix::Zero(3, 1);
    ss.B(2, 0) = 1.0 / L_;
    ss.C = Matrix::Zero(1, 3);
    ss.C(0, 0) = 1.0;
    ss.D = Matrix::Zero(1, 1);
    return ss;
  }
  std::vector<std::string> state_names() const override {
    return {"theta [rad]", "omega [rad/s]", "i [A]"};
  }
  std::vector<std::string> input_names() const override { return {"V [V]"}; }
  std::vector<std::string> output_names() const override { return {"theta [rad]"}; }

 private:
  double J_, b_, K_, R_, L_;
};

[[maybe_unused]] const bool kRegistered = model_registry().add(
    "dc_motor", {{numeric_parameter("J", "kg m^2", "rotor inertia", Vector::Constant(1, 0.01),
                                    positive_range()),
                  numeric_parameter("b", "N m s", "viscous friction", Vector::Constant(1, 0.1),
                                    non_negative_range()),
                  numeric_parameter("K", "N m/A", "torque (= back-EMF) constant",
                                    Vector::Constant(1, 0.01), positive_range()),
                  numeric_parameter("R", "ohm", "armature resistance", Vector::Constant(1, 1.0),
                                    positive_range()),
                  numeric_parameter("L", "H", "armature inductance", Vector::Constant(1, 0.5),
                                    positive_range())},
                 [](const ParameterSet& ps, const LinearModelMatrices*) {
                   return std::make_unique<DcMotor>(ps);
                 },
                 nullptr,
                 {}});

}  // namespace
}  // namespace ncs
