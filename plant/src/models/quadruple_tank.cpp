#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ncs/core/models.hpp"

namespace ncs {
namespace {

Vector v(std::initializer_list<double> xs) {
  Vector out(static_cast<Eigen::Index>(xs.size()));
  Eigen::Index i = 0;
  for (double x : xs) out(i++) = x;
  return out;
}

// Johansson's quadruple tank (IEEE TCST 8(3), 2000). State: levels h1..h4 [cm]; inputs:
// pump voltages v1, v2 [V]; outputs kc·(h1, h2) [V]. The operating point is the exact
// equilibrium for v⁰ (the published h⁰ are measured values and sit slightly off it).
class QuadrupleTank final : public PlantModel {
 public:
  explicit QuadrupleTank(const ParameterSet& ps) {
    const std::string k = "quadruple_tank";
    const bool plus = parameter_choice(ps, k, "setting") == "P+";
    area_ = parameter_vector(ps, k, "area");
    outlet_ = parameter_vector(ps, k, "outlet");
    kc_ = parameter_scalar(ps, k, "kc");
    g_ = parameter_scalar(ps, k, "g");
    h_max_ = parameter_scalar(ps, k, "h_max");
    // Setting-dependent defaults; explicit keys override them.
    pump_gain_ = ps.count("pump_gain") ? parameter_vector(ps, k, "pump_gain")
                                       : (plus ? v({3.14, 3.29}) : v({3.33, 3.35}));
    gamma_ = ps.count("gamma") ? parameter_vector(ps, k, "gamma")
                               : (plus ? v({0.43, 0.34}) : v({0.70, 0.60}));
    v0_ =
        ps.count("v0") ? parameter_vector(ps, k, "v0") : (plus ? v({3.15, 3.15}) : v({3.00, 3.00}));
  }
  std::string kind() const override { return "quadruple_tank"; }
  int n() const override { return 4; }
  int m() const override { return 2; }
  int p() const override { return 2; }

  void dynamics(const Vector& x, const Vector& u, Vector& dx) const override {
    dx.resize(4);
    auto q = [&](int i) { return outlet_(i) * std::sqrt(2 * g_ * std::max(x(i), 0.0)); };
    const double g1 = gamma_(0), g2 = gamma_(1), k1 = pump_gain_(0), k2 = pump_gain_(1);
    dx(0) = (-q(0) + q(2) + g1 * k1 * u(0)) / area_(0);
    dx(1) = (-q(1) + q(3) + g2 * k2 * u(1)) / area_(1);
    dx(2) = (-q(2) + (1 - g2) * k2 * u(1)) / area_(2);
    dx(3) = (-q(3) + (1 - g1) * k1 * u(0)) / area_(3);
  }
  void output(const Vector& x, const Vector&, Vector& y) const override {
    y.resize(2);
    y << kc_ * x(0), kc_ * x(1);
  }
  OperatingPoint operating_point() const override {
    const double g1 = gamma_(0), g2 = gamma_(1), k1 = pump_gain_(0), k2 = pump_gain_(1);
    // Steady state: each outflow a_i √(2 g h_i) equals the tank's inflow.
    Vector flow(4);
    flow(2) = (1 - g2) * k2 * v0_(1);
    flow(3) = (1 - g1) * k1 * v0_(0);
    flow(0) = g1 * k1 * v0_(0) + flow(2);
    flow(1) = g2 * k2 * v0_(1) + flow(3);
    OperatingPoint op;
    op.x.resize(4);
    for (int i = 0; i < 4; ++i) {
      const double s = flow(i) / outlet_(i);
      op.x(i) = s * s / (2 * g_);
    }
    op.u = v0_;
    output(op.x, op.u, op.y);
    return op;
  }
  StateSpace linearize(const Vector& x, const Vector&) const override {
    Vector T(4);
    for (int i = 0; i < 4; ++i) T(i) = area_(i) / outlet_(i) * std::sqrt(2 * x(i) / g_);
    const double g1 = gamma_(0), g2 = gamma_(1), k1 = pump_gain_(0), k2 = pump_gain_(1);
    StateSpace ss;
    ss.A = Matrix::Zero(4, 4);
    ss.A(0, 0) = -1 / T(0);
    ss.A(0, 2) = area_(2) / (area_(0) * T(2));
    ss.A(1, 1) = -1 / T(1);
    ss.A(1, 3) = area_(3) / (area_(1) * T(3));
    ss.A(2, 2) = -1 / T(2);
    ss.A(3, 3) = -1 / T(3);
    ss.B = Matrix::Zero(4, 2);
    ss.B(0, 0) = g1 * k1 / area_(0);
    ss.B(1, 1) = g2 * k2 / area_(1);
    ss.B(2, 1) = (1 - g2) * k2 / area_(2);
    ss.B(3, 0) = (1 - g1) * k1 / area_(3);
    ss.C = Matrix::Zero(2, 4);
    ss.C(0, 0) = kc_;
    ss.C(1, 1) = kc_;
    ss.D = Matrix::Zero(2, 2);
    return ss;
  }
  bool in_valid_region(const Vector& x, std::string* why) const override {
    if (!PlantModel::in_valid_region(x, why)) return false;
    for (int i = 0; i < 4; ++i) {
      if (x(i) <= 0.0 || x(i) >= h_max_) {
        if (why)
          *why = fmt::format("tank {} {}: h = {:.3g} cm", i + 1,
                             x(i) <= 0.0 ? "ran empty" : "overflowed", x(i));
        return false;
      }
    }
    return true;
  }
  void project_state(Vector& x) const override {
    for (int i = 0; i < 4; ++i) x(i) = std::clamp(x(i), 0.0, h_max_);
  }
  std::vector<std::string> state_names() const override {
    return {"h1 [cm]", "h2 [cm]", "h3 [cm]", "h4 [cm]"};
  }
  std::vector<std::string> input_names() const override { return {"v1 [V]", "v2 [V]"}; }
  std::vector<std::string> output_names() const override { return {"y1 [V]", "y2 [V]"}; }

 private:
  Vector area_, outlet_, pump_gain_, gamma_, v0_;
  double kc_, g_, h_max_;
};

[[maybe_unused]] const bool kRegistered = model_registry().add(
    "quadruple_tank",
    {{{"setting", "", "P- (minimum phase) or P+ (non-minimum phase)", Vector(), {"P-", "P+"}, {}},
      numeric_parameter("area", "cm^2", "tank cross-sections A1..A4", v({28, 32, 28, 32}),
                        positive_range()),
      numeric_parameter("outlet", "cm^2", "outlet cross-sections a1..a4",
                        v({0.071, 0.057, 0.071, 0.057}), positive_range()),
      numeric_parameter("kc", "V/cm", "level sensor gain", v({0.5}), positive_range()),
      numeric_parameter("g", "cm/s^2", "gravity", v({981}), positive_range()),
      numeric_parameter("h_max", "cm", "tank height", v({20}), positive_range()),
      numeric_parameter("pump_gain", "cm^3/(V s)", "k1, k2 (default from the setting)",
                        v({3.33, 3.35}), positive_range()),
      numeric_parameter("gamma", "", "valve splits gamma1, gamma2 (default from the setting)",
                        v({0.70, 0.60}), {0.0, 1.0, true, true}),
      numeric_parameter("v0", "V", "operating pump voltages (default from the setting)",
                        v({3.0, 3.0}), positive_range())},
     [](const ParameterSet& ps, const LinearModelMatrices*) {
       return std::make_unique<QuadrupleTank>(ps);
     },
     nullptr,
     {}});

}  // namespace
}  // namespace ncs
