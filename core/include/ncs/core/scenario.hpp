// A scenario: one TOML file describing plant, controller, estimator, monitor and the
// expectations a run must meet. Loading validates everything before anything runs.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ncs/core/impaired_link.hpp"
#include "ncs/core/models.hpp"

namespace ncs {

/// Bad scenario input: the message starts with "FILE:LINE: key.path: ".
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PlantConfig {
  std::string model;
  double Ts = 0.0;  ///< sample period [s]
  Vector x0;        ///< initial state, absolute (default: the operating point)
  ParameterSet params;
  LinearModelMatrices linear;  ///< for model = "linear"
  Matrix W;                    ///< discrete process-noise covariance at Ts (n×n)
  Matrix V;                    ///< measurement-noise covariance (p×p)
  Vector u_min, u_max;         ///< absolute input limits (±inf where not given)
  /// "rk4" integrates f(x, u); "exact" steps the linearisation about the operating point
  /// exactly (ZOH), which makes a nonlinear plant its linear model. Default: exact for
  /// linear models, rk4 otherwise.
  std::string integrator;
  int substeps = 4;  ///< RK4 steps per sample period (see test_plant)
  /// Apply safe_u when no actuation has arrived for this long [s] (0: never).
  double actuation_timeout_s = 0.0;
  Vector safe_u;  ///< absolute (default: the operating point's input)
};

enum class PoleDomain { kS, kZ };

struct ControllerConfig {
  std::string kind = "lqr";  ///< "lqr" | "place"
  Matrix Q, R;               ///< discrete-loop weights (lqr)
  ComplexVector poles;       ///< requested eig(A − BK) (place)
  PoleDomain poles_domain = PoleDomain::kZ;
  Vector reference;  ///< output set-point, deviation from y⁰ (size p or empty)
  /// Physical watermark: σ of the private excitation e_k ~ N(0, σ² I) added to every
  /// command, absolute input units (0: off); e_k is a function of (watermark_seed, k).
  double watermark_sigma = 0.0;
  std::uint64_t watermark_seed = 0;  ///< private; default derived from the scenario seed
  /// Reaction to a monitor alarm: "ignore", "hold" (keep the last command issued before
  /// the alarm) or "safe" (the plant's safe_u).
  std::string on_alarm = "ignore";
  double alarm_hold_s = 0.0;  ///< stay in the reaction this long after the last alarm [s]
};

struct EstimatorConfig {
  std::string kind = "kalman";        ///< "kalman" | "luenberger"
  std::string gain = "time_varying";  ///< kalman: "time_varying" | "steady"
  ComplexVector poles;                ///< luenberger: requested eig(A − LC)
  PoleDomain poles_domain = PoleDomain::kZ;
  Matrix W, V;                    ///< the filter's own noise model (default: the plant's)
  std::string input = "applied";  ///< "applied" (TCP-like) | "commanded" (UDP-like)
  Vector x0;                      ///< initial estimate, absolute (default: operating point)
  Matrix P0;                      ///< covariance of the initial error (default: steady P)
};

struct MonitorConfig {
  double alpha = 0.01;  ///< target false-alarm probability per sample
  std::vector<std::string> detectors{"chi2", "cusum"};
  std::optional<double> cusum_bias;  ///< reference b subtracted from z_k
  int window = 10;                   ///< window_chi2: samples summed
  int watermark_window = 0;          ///< watermark: samples correlated (0: `window`)
  double mewma_lambda = 0.2;         ///< mewma: EWMA weight of the newest sample, (0, 1]
  int max_missing = 5;               ///< sequence: longest tolerated run of lost/stale samples
  double max_interarrival_s = 0.0;   ///< arrival: longest tolerated gap [s] (0: 5·Ts)
};

/// Checked after a run; any failure makes `ncs sim`/`ncs run` exit non-zero.
struct ExpectConfig {
  std::optional<bool> stable;
  std::optional<bool> estimate_diverges;  ///< the estimation error runs away (e.g. too much loss)
  std::optional<double> max_cost;
  Vector max_rms_estimation_error;  ///< per state (empty: unchecked)
  std::optional<double> max_false_alarm_rate;
  /// Every detector's false-alarm rate inside the two-sided binomial interval of α at
  /// this confidence (e.g. 0.99); unset: unchecked.
  std::optional<double> false_alarms_calibrated;
};

/// `[links.NAME.dds]` keys for transport = "dds" (docs/dds.md).
struct DdsLinkConfig {
  std::string topic;      ///< DDS topic name (default ncs_<name>)
  std::string partition;  ///< DDS partition ("": the default partition)
  int domain_id = 0;      ///< 0..232 (the range of the RTPS port mapping)
  /// "best_effort", "reliable", or "" for the link's default: best_effort for sensor,
  /// estimate and actuation (a late sample is worthless), reliable for alarms and events.
  std::string reliability;
  int history_depth = 1;    ///< KEEP_LAST depth, >= 1
  double deadline_s = 0.0;  ///< DEADLINE period [s], offered and requested; 0: none
};

/// One named link of the loop and how it is impaired at its sender.
struct LinkConfig {
  std::string name;  ///< "sensor", "estimate" or "actuation"
  std::string transport = "lcm";
  std::string channel;      ///< LCM channel (default NCS_<NAME>)
  ImpairmentConfig impair;  ///< late_after_s defaults to Ts
  DdsLinkConfig dds;        ///< transport = "dds" only
};

/// A link with its default name, LCM channel and DDS topic.
inline LinkConfig default_link(const std::string& name, const std::string& channel) {
  LinkConfig l;
  l.name = name;
  l.channel = channel;
  l.dds.topic = "ncs_" + name;
  return l;
}

struct LinksConfig {
  LinkConfig sensor = default_link("sensor", "NCS_SENSOR");
  LinkConfig estimate = default_link("estimate", "NCS_ESTIMATE");
  LinkConfig actuation = default_link("actuation", "NCS_ACTUATION");
};

struct Scenario {
  std::string source;  ///< file path or "<built-in default>"
  std::string name;
  std::uint64_t seed = 1;
  double duration_s = 10.0;
  PlantConfig plant;
  ControllerConfig controller;
  EstimatorConfig estimator;
  MonitorConfig monitor;
  LinksConfig links;
  ExpectConfig expect;

  std::shared_ptr<const PlantModel> model;  ///< built and validated while loading

  std::uint64_t samples() const;
};

Scenario load_scenario_file(const std::string& path);
Scenario load_scenario_string(const std::string& toml_text, const std::string& source_name);
/// The built-in default (the cart-pole scenario shipped in scenarios/cart_pole.toml).
Scenario default_scenario();
const std::string& default_scenario_text();

}  // namespace ncs
