#include "ncs/core/models.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace ncs {

bool PlantModel::in_valid_region(const Vector& x, std::string* why) const {
  if (!x.allFinite()) {
    if (why) *why = "state is not finite";
    return false;
  }
  return true;
}

StateSpace numerical_linearization(const PlantModel& model, const Vector& x, const Vector& u) {
  const int n = model.n(), m = model.m(), p = model.p();
  StateSpace ss;
  ss.A.resize(n, n);
  ss.B.resize(n, m);
  ss.C.resize(p, n);
  ss.D.resize(p, m);
  const double base = std::cbrt(std::numeric_limits<double>::epsilon());
  Vector fp(n), fm(n), yp(p), ym(p);
  for (int j = 0; j < n + m; ++j) {
    Vector xp = x, xm = x, up = u, um = u;
    const double ref = j < n ? x(j) : u(j - n);
    const double h = base * std::max(1.0, std::abs(ref));
    if (j < n) {
      xp(j) += h, xm(j) -= h;
    } else {
      up(j - n) += h, um(j - n) -= h;
    }
    model.dynamics(xp, up, fp);
    model.dynamics(xm, um, fm);
    model.output(xp, up, yp);
    model.output(xm, um, ym);
    const Vector df = (fp - fm) / (2 * h), dy = (yp - ym) / (2 * h);
    if (j < n) {
      ss.A.col(j) = df, ss.C.col(j) = dy;
    } else {
      ss.B.col(j - n) = df, ss.D.col(j - n) = dy;
    }
  }
  return ss;
}

namespace {

// The scenario's value, or the schema's default (already validated by the loader).
ParameterValue parameter(const ParameterSet& ps, const std::string& kind, const std::string& name) {
  if (auto it = ps.find(name); it != ps.end()) return it->second;
  for (const auto& spec : model_parameters(kind)) {
    if (spec.name != name) continue;
    if (spec.choices.empty()) return spec.default_value;
    return spec.choices.front();
  }
  throw std::logic_error("no parameter " + name + " for " + kind);
}

Vector vec(const ParameterSet& ps, const std::string& kind, const std::string& name) {
  return std::get<Vector>(parameter(ps, kind, name));
}
double scalar(const ParameterSet& ps, const std::string& kind, const std::string& name) {
  return vec(ps, kind, name)(0);
}
std::string choice(const ParameterSet& ps, const std::string& kind, const std::string& name) {
  return std::get<std::string>(parameter(ps, kind, name));
}

Vector v(std::initializer_list<double> xs) {
  Vector out(static_cast<Eigen::Index>(xs.size()));
  Eigen::Index i = 0;
  for (double x : xs) out(i++) = x;
  return out;
}

// ---------------------------------------------------------------------------------------
// Cart-pole: a cart on a rail with a pole hinged on it, θ = 0 upright (the classic CTMS
// parameters). State (x [m], ẋ [m/s], θ [rad], θ̇ [rad/s]), input F [N], output (x, θ).
class CartPole final : public PlantModel {
 public:
  explicit CartPole(const ParameterSet& ps)
      : M_(scalar(ps, "cart_pole", "M")),
        m_(scalar(ps, "cart_pole", "m")),
        l_(scalar(ps, "cart_pole", "l")),
        I_(scalar(ps, "cart_pole", "I")),
        b_(scalar(ps, "cart_pole", "b")),
        g_(scalar(ps, "cart_pole", "g")) {}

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

// ---------------------------------------------------------------------------------------
// DC motor with position measured (CTMS parameters). State (θ [rad], ω [rad/s], i [A]),
// input armature voltage [V], output θ.
class DcMotor final : public PlantModel {
 public:
  explicit DcMotor(const ParameterSet& ps)
      : J_(scalar(ps, "dc_motor", "J")),
        b_(scalar(ps, "dc_motor", "b")),
        K_(scalar(ps, "dc_motor", "K")),
        R_(scalar(ps, "dc_motor", "R")),
        L_(scalar(ps, "dc_motor", "L")) {}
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

// ---------------------------------------------------------------------------------------
// Johansson's quadruple tank (IEEE TCST 8(3), 2000). State: levels h1..h4 [cm]; inputs:
// pump voltages v1, v2 [V]; outputs kc·(h1, h2) [V]. The operating point is the exact
// equilibrium for v⁰ (the published h⁰ are measured values and sit slightly off it).
class QuadrupleTank final : public PlantModel {
 public:
  explicit QuadrupleTank(const ParameterSet& ps) {
    const std::string k = "quadruple_tank";
    const bool plus = choice(ps, k, "setting") == "P+";
    area_ = vec(ps, k, "area");
    outlet_ = vec(ps, k, "outlet");
    kc_ = scalar(ps, k, "kc");
    g_ = scalar(ps, k, "g");
    h_max_ = scalar(ps, k, "h_max");
    // Setting-dependent defaults; explicit keys override them.
    pump_gain_ = ps.count("pump_gain") ? vec(ps, k, "pump_gain")
                                       : (plus ? v({3.14, 3.29}) : v({3.33, 3.35}));
    gamma_ = ps.count("gamma") ? vec(ps, k, "gamma") : (plus ? v({0.43, 0.34}) : v({0.70, 0.60}));
    v0_ = ps.count("v0") ? vec(ps, k, "v0") : (plus ? v({3.15, 3.15}) : v({3.00, 3.00}));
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

// ---------------------------------------------------------------------------------------
// Double integrator: position [m], velocity [m/s]; input force [N] on mass [kg].
class DoubleIntegrator final : public PlantModel {
 public:
  explicit DoubleIntegrator(const ParameterSet& ps)
      : mass_(scalar(ps, "double_integrator", "mass")) {}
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

// ---------------------------------------------------------------------------------------
// A, B, C, D straight from the scenario, continuous or discrete; units are the user's.
class LinearModel final : public PlantModel {
 public:
  explicit LinearModel(const LinearModelMatrices& lm) : lm_(lm) {
    StateSpace ss{lm.A, lm.B, lm.C, lm.D, lm.discrete ? lm.Ts : 0.0};
    ss.validate("plant");
  }
  std::string kind() const override { return "linear"; }
  int n() const override { return static_cast<int>(lm_.A.rows()); }
  int m() const override { return static_cast<int>(lm_.B.cols()); }
  int p() const override { return static_cast<int>(lm_.C.rows()); }
  bool discrete() const override { return lm_.discrete; }
  bool is_linear() const override { return true; }
  void dynamics(const Vector& x, const Vector& u, Vector& out) const override {
    out.noalias() = lm_.A * x;
    out.noalias() += lm_.B * u;
  }
  void output(const Vector& x, const Vector& u, Vector& y) const override {
    y.noalias() = lm_.C * x;
    y.noalias() += lm_.D * u;
  }
  OperatingPoint operating_point() const override {
    return {Vector::Zero(n()), Vector::Zero(m()), Vector::Zero(p())};
  }
  StateSpace linearize(const Vector&, const Vector&) const override {
    return {lm_.A, lm_.B, lm_.C, lm_.D, lm_.discrete ? lm_.Ts : 0.0};
  }
  std::vector<std::string> state_names() const override { return names("x", n()); }
  std::vector<std::string> input_names() const override { return names("u", m()); }
  std::vector<std::string> output_names() const override { return names("y", p()); }

 private:
  static std::vector<std::string> names(const char* s, int k) {
    std::vector<std::string> out;
    for (int i = 0; i < k; ++i) out.push_back(fmt::format("{}{}", s, i + 1));
    return out;
  }
  LinearModelMatrices lm_;
};

ParameterSpec num(std::string name, std::string unit, std::string doc, Vector def) {
  return {std::move(name), std::move(unit), std::move(doc), std::move(def), {}};
}

}  // namespace

const std::vector<ParameterSpec>& model_parameters(const std::string& kind) {
  static const std::map<std::string, std::vector<ParameterSpec>> specs = {
      {"cart_pole",
       {num("M", "kg", "cart mass", v({0.5})), num("m", "kg", "pole mass", v({0.2})),
        num("l", "m", "hinge to pole centre of mass", v({0.3})),
        num("I", "kg m^2", "pole inertia about its centre of mass", v({0.006})),
        num("b", "N s/m", "cart friction", v({0.1})), num("g", "m/s^2", "gravity", v({9.81}))}},
      {"dc_motor",
       {num("J", "kg m^2", "rotor inertia", v({0.01})),
        num("b", "N m s", "viscous friction", v({0.1})),
        num("K", "N m/A", "torque (= back-EMF) constant", v({0.01})),
        num("R", "ohm", "armature resistance", v({1.0})),
        num("L", "H", "armature inductance", v({0.5}))}},
      {"quadruple_tank",
       {{"setting", "", "P- (minimum phase) or P+ (non-minimum phase)", Vector(), {"P-", "P+"}},
        num("area", "cm^2", "tank cross-sections A1..A4", v({28, 32, 28, 32})),
        num("outlet", "cm^2", "outlet cross-sections a1..a4", v({0.071, 0.057, 0.071, 0.057})),
        num("kc", "V/cm", "level sensor gain", v({0.5})),
        num("g", "cm/s^2", "gravity", v({981})),
        num("h_max", "cm", "tank height", v({20})),
        num("pump_gain", "cm^3/(V s)", "k1, k2 (default from the setting)", v({3.33, 3.35})),
        num("gamma", "", "valve splits gamma1, gamma2 (default from the setting)", v({0.70, 0.60})),
        num("v0", "V", "operating pump voltages (default from the setting)", v({3.0, 3.0}))}},
      {"double_integrator", {num("mass", "kg", "moving mass", v({1.0}))}},
      {"linear", {}},
  };
  auto it = specs.find(kind);
  if (it == specs.end()) throw std::invalid_argument("unknown plant model '" + kind + "'");
  return it->second;
}

std::vector<std::string> model_kinds() {
  return {"cart_pole", "dc_motor", "quadruple_tank", "double_integrator", "linear"};
}

std::unique_ptr<PlantModel> make_model(const std::string& kind, const ParameterSet& params,
                                       const LinearModelMatrices* linear) {
  if (kind == "cart_pole") return std::make_unique<CartPole>(params);
  if (kind == "dc_motor") return std::make_unique<DcMotor>(params);
  if (kind == "quadruple_tank") return std::make_unique<QuadrupleTank>(params);
  if (kind == "double_integrator") return std::make_unique<DoubleIntegrator>(params);
  if (kind == "linear") {
    if (!linear) throw std::invalid_argument("model 'linear' needs A, B, C (and D)");
    return std::make_unique<LinearModel>(*linear);
  }
  throw std::invalid_argument(
      fmt::format("unknown plant model '{}' (known: cart_pole, "
                  "dc_motor, quadruple_tank, double_integrator, linear)",
                  kind));
}

}  // namespace ncs
