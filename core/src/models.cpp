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

Registry<ModelKind>& model_registry() {
  static Registry<ModelKind> registry("plant model");
  return registry;
}

const std::vector<ParameterSpec>& model_parameters(const std::string& kind) {
  return model_registry().at(kind).parameters;
}

std::vector<std::string> model_kinds() { return model_registry().names(); }

std::unique_ptr<PlantModel> make_model(const std::string& kind, const ParameterSet& params,
                                       const LinearModelMatrices* linear) {
  return model_registry().at(kind).make(params, linear);
}

ParameterSpec numeric_parameter(std::string name, std::string unit, std::string doc,
                                Vector default_value, ParameterRange range) {
  return {std::move(name), std::move(unit), std::move(doc), std::move(default_value), {}, range};
}

std::string ParameterRange::describe() const {
  const bool low = std::isfinite(min), high = std::isfinite(max);
  if (low && high)
    return fmt::format("in {}{:g}, {:g}{}", min_open ? '(' : '[', min, max, max_open ? ')' : ']');
  if (low) return fmt::format("{} {:g}", min_open ? ">" : ">=", min);
  if (high) return fmt::format("{} {:g}", max_open ? "<" : "<=", max);
  return "";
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

}  // namespace

Vector parameter_vector(const ParameterSet& ps, const std::string& kind, const std::string& name) {
  return std::get<Vector>(parameter(ps, kind, name));
}
double parameter_scalar(const ParameterSet& ps, const std::string& kind, const std::string& name) {
  return parameter_vector(ps, kind, name)(0);
}
std::string parameter_choice(const ParameterSet& ps, const std::string& kind,
                             const std::string& name) {
  return std::get<std::string>(parameter(ps, kind, name));
}

}  // namespace ncs
