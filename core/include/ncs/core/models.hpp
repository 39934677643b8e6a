// Plant models: continuous (possibly nonlinear) dynamics with their linearisation. The
// models themselves live in plant/ (one file each) and register in model_registry().
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "ncs/core/registry.hpp"
#include "ncs/core/state_space.hpp"

namespace ncs {

/// An equilibrium (x⁰, u⁰) with y⁰ = h(x⁰, u⁰); components work in deviations from it.
struct OperatingPoint {
  Vector x, u, y;
};

/// The interval every element of a numeric parameter must lie in, so that a model is
/// physical (a mass > 0, a valve split in (0, 1)); the scenario reader refuses the rest.
struct ParameterRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;  ///< the bound itself is excluded
  bool contains(double v) const {
    return (min_open ? v > min : v >= min) && (max_open ? v < max : v <= max);
  }
  /// "> 0", ">= 0", "in (0, 1)", or "" for any number.
  std::string describe() const;
};
inline ParameterRange positive_range() { return {0.0, ParameterRange{}.max, true, false}; }
inline ParameterRange non_negative_range() { return {0.0, ParameterRange{}.max, false, false}; }

/// One model parameter: numeric (a fixed-length vector; length 1 is a scalar) or a choice.
struct ParameterSpec {
  std::string name;
  std::string unit;
  std::string doc;
  Vector default_value;              ///< numeric parameters
  std::vector<std::string> choices;  ///< non-empty: a string parameter, first is default
  ParameterRange range;              ///< numeric parameters: every element's interval
};

using ParameterValue = std::variant<Vector, std::string>;
using ParameterSet = std::map<std::string, ParameterValue>;

/// Continuous-time plant ẋ = f(x, u), y = h(x, u) — or, for `linear` with discrete = true,
/// x⁺ = Ax + Bu. Units are the model's and are listed by state_names() etc.
class PlantModel {
 public:
  virtual ~PlantModel() = default;

  virtual std::string kind() const = 0;
  virtual int n() const = 0;
  virtual int m() const = 0;
  virtual int p() const = 0;
  virtual bool discrete() const { return false; }
  virtual bool is_linear() const { return false; }

  /// ẋ = f(x, u); for a discrete model, the next state.
  virtual void dynamics(const Vector& x, const Vector& u, Vector& out) const = 0;
  /// y = h(x, u) (noise-free).
  virtual void output(const Vector& x, const Vector& u, Vector& y) const = 0;

  virtual OperatingPoint operating_point() const = 0;
  /// Jacobians of (f, h) at (x, u): continuous (Ts = 0) unless discrete().
  virtual StateSpace linearize(const Vector& x, const Vector& u) const = 0;
  StateSpace linearization() const {
    const auto op = operating_point();
    return linearize(op.x, op.u);
  }

  /// False once x leaves the region where the model means anything (pole fallen over,
  /// a tank empty or overflowing). `why` says which bound.
  virtual bool in_valid_region(const Vector& x, std::string* why = nullptr) const;
  /// Physical constraints the integrator keeps (tank levels ≥ 0).
  virtual void project_state(Vector& /*x*/) const {}

  virtual std::vector<std::string> state_names() const = 0;  ///< with units, "theta [rad]"
  virtual std::vector<std::string> input_names() const = 0;
  virtual std::vector<std::string> output_names() const = 0;
};

/// Numerical Jacobians by central differences (step ~ cbrt(ε)·max(1,|x_i|)); used to
/// check the analytic linearisations.
StateSpace numerical_linearization(const PlantModel& model, const Vector& x, const Vector& u);

/// Model parameters for `linear`: the matrices come separately.
struct LinearModelMatrices {
  Matrix A, B, C, D;
  bool discrete = false;
  double Ts = 0.0;  ///< sample period of a discrete model [s]
};

class TableReader;

/// What a plant model registers: its parameters and how to build it.
struct ModelKind {
  std::vector<ParameterSpec> parameters;  ///< read and validated by the scenario reader
  /// Builds the model from validated parameters (missing ones take the default);
  /// `linear` is non-null only for models that read matrices (see read_matrices).
  std::function<std::unique_ptr<PlantModel>(const ParameterSet&, const LinearModelMatrices*)> make;
  /// Reads [plant] keys beyond the parameters (linear: A, B, C, D, discrete) at sample
  /// period Ts; null for models that have none.
  std::function<void(TableReader&, double Ts, LinearModelMatrices&)> read_matrices;
  /// The keys read_matrices reads; on another model they are refused as belonging here.
  std::vector<std::string> matrix_keys;
};

/// Every plant model by kind name; plant/ fills it (each model file registers itself).
Registry<ModelKind>& model_registry();

/// The parameters each model kind accepts, with defaults and units.
const std::vector<ParameterSpec>& model_parameters(const std::string& kind);
/// Kinds known to make_model.
std::vector<std::string> model_kinds();

/// Builds a model; `params` must already be validated against model_parameters(kind)
/// (missing ones take the default). Throws std::invalid_argument for an unknown kind.
std::unique_ptr<PlantModel> make_model(const std::string& kind, const ParameterSet& params,
                                       const LinearModelMatrices* linear = nullptr);

/// Helpers for a model's constructor: the parameter's value or the spec's default.
ParameterSpec numeric_parameter(std::string name, std::string unit, std::string doc,
                                Vector default_value, ParameterRange range = {});
Vector parameter_vector(const ParameterSet& ps, const std::string& kind, const std::string& name);
double parameter_scalar(const ParameterSet& ps, const std::string& kind, const std::string& name);
std::string parameter_choice(const ParameterSet& ps, const std::string& kind,
                             const std::string& name);

}  // namespace ncs
