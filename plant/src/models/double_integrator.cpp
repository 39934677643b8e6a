#include <fmt/format.h>

#include "ncs/core/models.hpp"

namespace ncs {
namespace {

// Double integrator: position [m], velocity [m/s]; input force [N] on mass [kg].
class DoubleIntegrator final : public PlantModel {
 public:
  explicit DoubleIntegrator(const ParameterSet& ps)
      : mass_(parameter_scalar(ps, "double_integrator", "mass")) {}
  std::string kind() const override { return "double_integrator"; }
  int n() const override { return 2; }
  int m() const override { return 1; }
  int p() const override { return 1; }
  bool is_linear() const override { return true; }
  void dynamics(const Vector& x, const Vector& u, Vector& dx) const override {
    dx.resize(2);
    dx << x(1), u(0) / mass_;
  }
  void output(const Vector& x, const Vector&, Vector& y) const override {
    y.resize(1);
    y(0) = x(0);
  }
  OperatingPoint operating_point() const override {
    return {Vector::Zero(2), Vector::Zero(1), Vector::Zero(1)};
  }
  StateSpace linearize(const Vector&, const Vector&) const override {
    StateSpace ss;
    ss.A = Matrix::Zero(2, 2);
    ss.A(0, 1) = 1.0;
    ss.B = Matrix::Zero(2, 1);
    ss.B(1, 0) = 1.0 / mass_;
    ss.C = Matrix::Zero(1, 2);
    ss.C(0, 0) = 1.0;
    ss.D = Matrix::Zero(1, 1);
    return ss;
  }
  std::vector<std::string> state_names() const override {
    return {"position [m]", "velocity [m/s]"};
  }
  std::vector<std::string> input_names() const override { return {"F [N]"}; }
  std::vector<std::string> output_names() const override { return {"position [m]"}; }

 private:
  double mass_;
};

[[maybe_unused]] const bool kRegistered = model_registry().add(
    "double_integrator",
    {{numeric_parameter("mass", "kg", "moving mass", Vector::Constant(1, 1.0), positive_range())},
     [](const ParameterSet& ps, const LinearModelMatrices*) {
       return std::make_unique<DoubleIntegrator>(ps);
     },
     nullptr,
     {}});

}  // namespace
}  // namespace ncs
