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
#include "ncs/core/option_names.hpp"
#include "ncs/core/registry.hpp"

namespace ncs {

/// How the plant simulator steps its model.
enum class Integrator {
  kRk4,    ///< integrates f(x, u) with RK4 substeps
  kExact,  ///< steps the linearisation about the operating point exactly (ZOH), which
           ///< makes a nonlinear plant its linear model
};
template <>
struct OptionNames<Integrator> {
  static constexpr std::array values{std::pair{"rk4", Integrator::kRk4},
                                     std::pair{"exact", Integrator::kExact}};
};

/// What the actuator applies over a period whose own command never arrived.
enum class MissingCommand {
  kHold,  ///< keep the last command (a zero-order hold across losses)
  kZero,  ///< the operating point's input u⁰ (zero deviation), as Schenato et al. 2007 model
};
template <>
struct OptionNames<MissingCommand> {
  static constexpr std::array values{std::pair{"hold", MissingCommand::kHold},
                                     std::pair{"zero", MissingCommand::kZero}};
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
  /// Default: exact for linear and discrete models, rk4 otherwise.
  Integrator integrator = Integrator::kExact;
  int substeps = 4;  ///< RK4 steps per sample period (see test_plant)
  /// Apply safe_u when no actuation has arrived for this long [s] (0: never).
  double actuation_timeout_s = 0.0;
  Vector safe_u;  ///< absolute (default: the operating point's input)
  /// zero: at each sample instant the input returns to u⁰ (safe_u once timed out) and a
  /// command acts only over the period it was computed for.
  MissingCommand missing_command = MissingCommand::kHold;
};

enum class PoleDomain { kS, kZ };

enum class ControllerKind { kLqr, kPlace };
template <>
struct OptionNames<ControllerKind> {
  static constexpr std::array values{std::pair{"lqr", ControllerKind::kLqr},
                                     std::pair{"place", ControllerKind::kPlace}};
};

/// The controller's reaction to a monitor alarm.
enum class AlarmReaction {
  kIgnore,  ///< go on as if nothing happened
  kHold,    ///< keep the last command issued before the alarm
  kSafe,    ///< the plant's safe_u
};
template <>
struct OptionNames<AlarmReaction> {
  static constexpr std::array values{std::pair{"ignore", AlarmReaction::kIgnore},
                                     std::pair{"hold", AlarmReaction::kHold},
                                     std::pair{"safe", AlarmReaction::kSafe}};
};

struct ControllerConfig {
  ControllerKind kind = ControllerKind::kLqr;
  Matrix Q, R;          ///< discrete-loop weights (lqr)
  ComplexVector poles;  ///< requested eig(A − BK) (place)
  PoleDomain poles_domain = PoleDomain::kZ;
  Vector reference;  ///< output set-point, deviation from y⁰ (size p or empty)
  /// Physical watermark: σ of the private excitation e_k ~ N(0, σ² I) added to every
  /// command, absolute input units (0: off); e_k is a function of (watermark_seed, k).
  double watermark_sigma = 0.0;
  std::uint64_t watermark_seed = 0;  ///< private; default derived from the scenario seed
  /// The file gave watermark_seed; otherwise it follows the run's seed (each seed of a
  /// campaign has its own excitation, as it has its own noise). Code that sets
  /// watermark_seed itself sets this too, or use_run_seed() replaces it.
  bool watermark_seed_given = false;
  AlarmReaction on_alarm = AlarmReaction::kIgnore;
  double alarm_hold_s = 0.0;  ///< stay in the reaction this long after the last alarm [s]
};

enum class EstimatorKind { kKalman, kLuenberger };
template <>
struct OptionNames<EstimatorKind> {
  static constexpr std::array values{std::pair{"kalman", EstimatorKind::kKalman},
                                     std::pair{"luenberger", EstimatorKind::kLuenberger}};
};

/// The Kalman filter's gain: P_{k|k−1} propagated per sample, or the steady-state gain.
enum class KalmanGain { kTimeVarying, kSteady };
template <>
struct OptionNames<KalmanGain> {
  static constexpr std::array values{std::pair{"time_varying", KalmanGain::kTimeVarying},
                                     std::pair{"steady", KalmanGain::kSteady}};
};

/// Which input the estimator predicts with: the one the plant reports having applied
/// (TCP-like) or the one the controller commanded (UDP-like).
enum class EstimatorInput { kApplied, kCommanded };
template <>
struct OptionNames<EstimatorInput> {
  static constexpr std::array values{std::pair{"applied", EstimatorInput::kApplied},
                                     std::pair{"commanded", EstimatorInput::kCommanded}};
};

struct EstimatorConfig {
  EstimatorKind kind = EstimatorKind::kKalman;
  KalmanGain gain = KalmanGain::kTimeVarying;  ///< kalman only; luenberger is steady
  ComplexVector poles;                         ///< luenberger: requested eig(A − LC)
  PoleDomain poles_domain = PoleDomain::kZ;
  Matrix W, V;  ///< the filter's own noise model (default: the plant's)
  EstimatorInput input = EstimatorInput::kApplied;
  /// The links' constant delays (sensor + estimate + actuation) are known: the filter
  /// predicts with the delayed ZOH (Γ₀, Γ₁), else as if each command acted all period.
  bool delay_known = true;
  Vector x0;  ///< initial estimate, absolute (default: operating point)
  Matrix P0;  ///< covariance of the initial error (default: steady P)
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
  /// `stable` is false once the state's distance from the set-point, in standard deviations
  /// of the stationary closed-loop covariance, exceeds 2·d₀ + divergence_sigmas (d₀: the
  /// initial condition's distance; docs/design.md, "Stability verdict").
  double divergence_sigmas = 10.0;
  /// Per state, |x − x_target| past this is divergence instead (model units; empty: the
  /// covariance rule). Also applies inside an attack window, where the covariance rule does not.
  Vector divergence_bound;
  std::optional<double> max_false_alarm_rate;
  /// Every detector's false-alarm rate inside the two-sided binomial interval of α at
  /// this confidence (e.g. 0.99); unset: unchecked.
  std::optional<double> false_alarms_calibrated;

  // With an [attack]: alarms inside the attack window count as detections, alarms outside
  // it as false alarms (and only those are checked against the keys above).
  std::vector<std::string> detected;  ///< each must alarm inside the attack window
  /// Each must stay silent inside the window: its statistic never crosses its threshold.
  std::vector<std::string> not_detected;
  /// Each may alarm inside the window no more often than α allows: at most the upper end of
  /// the binomial interval at `false_alarms_calibrated` (0.99 if unset) — the honest
  /// verdict for an attack no residual can see.
  std::vector<std::string> within_alpha;
  std::optional<double> max_detection_delay_s;  ///< for every detector in `detected`
  /// Largest |x_i − x_target_i| from the attack start on, per state, lower and upper bounds
  /// (empty: unchecked); states in model units.
  Vector min_state_deviation, max_state_deviation;
};

/// One named link of the loop and how it is impaired at its sender.
/// How a CAN link protects its frames (docs/can.md).
enum class CanProtection {
  kNone,   ///< no protection field content
  kE2e,    ///< AUTOSAR E2E profile 1 style: alive counter + CRC-8 (SAE J1850) with data id
  kSecoc,  ///< AUTOSAR SecOC style: 8-bit truncated freshness + 24-bit truncated AES-128-CMAC
};
template <>
struct OptionNames<CanProtection> {
  static constexpr std::array values{std::pair{"none", CanProtection::kNone},
                                     std::pair{"e2e", CanProtection::kE2e},
                                     std::pair{"secoc", CanProtection::kSecoc}};
};

/// `[links.NAME]` keys for transport = "can" (layout in msgs/ncs.dbc).
struct CanLinkConfig {
  std::string iface = "vcan0";  ///< SocketCAN interface
  bool fd = false;              ///< CAN FD frames (float32 signals) instead of classic (int16)
  std::uint32_t base_id = 0;    ///< first 11-bit id of the link's block of 16 ids
  std::uint32_t data_id = 0;    ///< E2E/SecOC data id of the first frame (default: base_id)
  CanProtection protection = CanProtection::kNone;
  std::string key_file;  ///< secoc: 128-bit key as 32 hex digits (resolved path)
  double scale = 1e-3;   ///< classic frames: value of one int16 step [signal units]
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

struct LinkConfig {
  std::string name;  ///< "sensor", "estimate" or "actuation"
  std::string transport = "lcm";
  std::string channel;      ///< LCM channel (default NCS_<NAME>)
  ImpairmentConfig impair;  ///< late_after_s defaults to Ts
  CanLinkConfig can;        ///< transport = "can" only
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

/// Where the attacker sits.
enum class AttackPosition {
  kMitm,               ///< gateway on the sensor link (covert: sensor and actuation links)
  kInject,             ///< spoofed samples beside the genuine ones
  kCompromisedSensor,  ///< a gateway that holds the link keys
  kActuator,           ///< on the actuation link
};
template <>
struct OptionNames<AttackPosition> {
  static constexpr std::array values{
      std::pair{"mitm", AttackPosition::kMitm}, std::pair{"inject", AttackPosition::kInject},
      std::pair{"compromised_sensor", AttackPosition::kCompromisedSensor},
      std::pair{"actuator", AttackPosition::kActuator}};
};

/// The loop link an attack of chosen link (dos, delay) acts on.
enum class AttackedLink { kSensor, kActuation };
template <>
struct OptionNames<AttackedLink> {
  static constexpr std::array values{std::pair{"sensor", AttackedLink::kSensor},
                                     std::pair{"actuation", AttackedLink::kActuation}};
};

/// An attack by the ncs-attacker process (or its copy in `ncs sim`), from start_s for
/// duration_s. Signals are in the units of the signal they alter.
struct AttackConfig {
  /// "bias" | "ramp" | "surge" | "replay" | "takeover" | "stealthy" | "zero_dynamics" |
  /// "covert" | "dos" | "delay"
  std::string kind;
  AttackPosition position = AttackPosition::kMitm;
  double start_s = 0.0;     ///< [s]
  double duration_s = 0.0;  ///< [s]; 0: until the end of the run
  struct Knowledge {
    bool model = true;        ///< (A, B, C) of the linearisation
    bool kalman_gain = true;  ///< the estimator's gain and noise model
    std::string detector;     ///< the detector it tunes against ("" : none)
    bool threshold = true;    ///< that detector's threshold
    bool keys = false;        ///< authentication keys of the links it touches
  } knows;
  Vector bias;            ///< bias, surge: offset added to y (p); covert: to u (m)
  double ramp_in_s = 0;   ///< bias: reach the full offset linearly over this time [s]
  Vector slope;           ///< ramp: dy/dt (p) [units/s]
  double surge_s = 0.0;   ///< surge: full offset this long, then held under the threshold
  double record_s = 0.0;  ///< replay: length of the window recorded before start_s [s]
  Vector direction;       ///< takeover, surge: state direction to push x̂ along (n)
  double margin = 0.95;   ///< takeover, surge: fraction of the known threshold used
  /// stealthy: the per-sample alarm probability the attacker allows the detector it knows
  /// (> α; default 1.2·α); its residual budget δ follows from it.
  double alarm_rate = 0.0;
  double budget_factor = 1.0;  ///< stealthy: sweep factor on δ (1 outside a sweep)
  int target_state = -1;       ///< stealthy: the state whose deviation it maximises (−1: worst)
  double magnitude = 0.0;      ///< zero_dynamics: |actuator injection| at start_s
  double model_error = 0.0;    ///< covert: relative error of the attacker's B matrix
  AttackedLink link = AttackedLink::kSensor;  ///< dos, delay
  double delay_s = 0.0;                       ///< delay: added hold time [s]
  /// `ncs experiments`: rerun with the attack's size scaled by each factor — bias (bias,
  /// surge), slope (ramp), magnitude (zero_dynamics), delay (delay), margin (takeover), δ
  /// (stealthy);
  /// for covert each factor is the model error itself — and report each run; plain runs
  /// ignore it.
  std::vector<double> sweep;

  /// The same attack with its size scaled by `factor` (see sweep).
  AttackConfig scaled(double factor) const;

  /// The links the attacker intercepts or spoofs on.
  bool on_sensor_link() const;
  bool on_actuation_link() const;
  /// inject: genuine samples still flow; otherwise the attacker is the only way through.
  bool spoofs() const { return position == AttackPosition::kInject; }
};

/// `[dds]`: settings for every DDS link of a scenario (docs/dds.md).
struct DdsConfig {
  /// DDS Security: `ncs run` creates a throw-away CA and an identity per process; a
  /// participant without a certificate from that CA cannot join or inject.
  bool security = false;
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
  std::optional<AttackConfig> attack;
  /// `[hosts]`: process ("plant", "estimator", "controller", "attacker") → host name; empty:
  /// every process on the launcher's host.
  std::map<std::string, std::string> hosts;
  DdsConfig dds;

  std::shared_ptr<const PlantModel> model;  ///< built and validated while loading

  std::uint64_t samples() const;
  /// The attack window in samples, [first, last) (empty without an attack).
  std::pair<std::uint64_t, std::uint64_t> attack_window() const;
};

/// One `--set KEY=VALUE`: a scenario key by its dotted path (e.g. `links.sensor.impair.loss`,
/// `attack.scale`) and the TOML text of its value (`0.1`, `[0.02, 0.0]`, `"cusum"`).
struct ScenarioOverride {
  std::string key;
  std::string value;
  std::string text() const { return key + "=" + value; }
};
/// Parses "KEY=VALUE"; throws ScenarioError naming what is wrong (the key's syntax, a value
/// that is not one TOML value).
ScenarioOverride parse_override(const std::string& text);
/// Parses "KEY=V1,V2,...": one override per value, split as TOML splits an array's elements
/// (so `attack.bias=[0.01, 0],[0.02, 0]` gives two), each value's text as written.
std::vector<ScenarioOverride> parse_override_list(const std::string& text);
/// The scenario's TOML text with the overrides applied, in order (tables are created where
/// the path needs them), as toml++ writes it; what `ncs run` hands its processes. Each
/// override's value keeps its origin, so a refusal names `--set KEY=VALUE`.
std::string apply_overrides(const std::string& toml_text, const std::string& source_name,
                            const std::vector<ScenarioOverride>& overrides);

/// The watermark seed of a run of seed `seed` when the scenario does not fix one (the
/// excitation is private to the loop: the attacker's model does not read it).
std::uint64_t derived_watermark_seed(std::uint64_t seed);

/// Makes `scenario` the scenario of a run of seed `seed`: the watermark follows the run's
/// seed unless the file fixed it. `ncs sim`, campaigns and each process's --seed use it.
void use_run_seed(Scenario& scenario, std::uint64_t seed);

Scenario load_scenario_file(const std::string& path,
                            const std::vector<ScenarioOverride>& overrides = {});
/// The text of a scenario file: a regular file of at most 1 MiB (a directory, a device or
/// a FIFO is refused, without blocking); throws ScenarioError naming the path.
std::string read_scenario_text(const std::string& path);
Scenario load_scenario_string(const std::string& toml_text, const std::string& source_name,
                              const std::vector<ScenarioOverride>& overrides = {});
/// The built-in default (the cart-pole scenario shipped in scenarios/cart_pole.toml).
Scenario default_scenario(const std::vector<ScenarioOverride>& overrides = {});
/// The source name of the built-in default in messages.
extern const char* const kDefaultScenarioSource;
const std::string& default_scenario_text();

}  // namespace ncs
