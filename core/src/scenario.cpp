#include "ncs/core/scenario.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include "ncs/core/attack_kinds.hpp"
#include "ncs/core/detector_kinds.hpp"
#include "ncs/core/table_reader.hpp"
#include "toml_text.hpp"

namespace ncs {

extern const char* const kDefaultScenarioText;  // generated from scenarios/cart_pole.toml

namespace {

constexpr std::uint64_t kMaxScenarioBytes = 1 << 20;  // scenarios are a few kB of TOML
constexpr double kMinTs = 1e-6, kMaxTs = 3600.0;      // [s]
// Default actuation timeout in sample periods: a lost command or two is bridged by holding
// the last one; silence beyond that is a dead controller or a cut link.
constexpr double kDefaultActuationTimeoutPeriods = 5.0;
constexpr std::uint64_t kDefaultMaxSamples = 1'000'000;  // 300 MB of CSV, a few h at 100 Hz
constexpr std::uint64_t kMaxMaxSamples = 1'000'000'000;
constexpr std::size_t kMaxNameLength = 100;
// attack.scale: far beyond any sweep, short of overflowing what it multiplies.
constexpr double kMaxAttackScale = 1e6;
// LCM refuses channels over 63 characters; an intercepted link's sender adds the suffix.
constexpr const char* kUpstreamSuffix = "_UPSTREAM";
constexpr std::size_t kMaxChannelLength = 63 - 9;
// The run protocol's own channels (transport/protocol.hpp; test_translators checks the list).
constexpr const char* kProtocolChannels[] = {"NCS_TRUTH", "NCS_RESIDUAL", "NCS_HEARTBEAT",
                                             "NCS_CONTROL", "NCS_ATTACK"};

bool valid_channel(const std::string& c) {
  return !c.empty() && c.size() <= kMaxChannelLength &&
         std::isalpha(static_cast<unsigned char>(c.front())) &&
         std::all_of(c.begin(), c.end(), [](char ch) {
           return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
         });
}

bool valid_run_name(const std::string& n) {
  return !n.empty() && n.size() <= kMaxNameLength && n.front() != '.' &&
         n.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") ==
             std::string::npos;
}

// A [plant] key that another model reads is a mismatch, not a typo: say whose it is.
void refuse_other_models_keys(TableReader& r, const Registry<ModelKind>& models,
                              const std::string& model) {
  const ModelKind& own = models.at(model);
  const auto owned = [&](const std::string& key) {
    return std::any_of(own.parameters.begin(), own.parameters.end(),
                       [&](const ParameterSpec& p) { return p.name == key; }) ||
           std::find(own.matrix_keys.begin(), own.matrix_keys.end(), key) != own.matrix_keys.end();
  };
  std::map<std::string, std::vector<std::string>> owners;  // key → the models that read it
  for (const auto& name : models.names()) {
    if (name == model) continue;
    const ModelKind& other = models.at(name);
    for (const auto& p : other.parameters)
      if (!owned(p.name)) owners[p.name].push_back('"' + name + '"');
    for (const auto& key : other.matrix_keys)
      if (!owned(key)) owners[key].push_back('"' + name + '"');
  }
  for (const auto& [key, names] : owners) {
    if (r.has(key))
      r.fail(r.find(key), key, fmt::format("only for model = {}", fmt::join(names, " or ")));
  }
}

void read_plant(TableReader& r, Scenario& s) {
  auto& p = s.plant;
  const auto& models = model_registry();
  if (models.empty()) throw std::logic_error("no plant model registered: link ncs::core");
  p.model = r.opt_kind("model", models).value_or("");
  if (p.model.empty()) r.fail(nullptr, "model", "required key is missing");
  p.Ts = r.positive("Ts");
  // A period below 1 us has no nanosecond clock to run on; above an hour it is no loop.
  if (!(p.Ts >= kMinTs && p.Ts <= kMaxTs))
    r.fail(r.find("Ts"), "Ts",
           fmt::format("must be in [{:g}, {:g}] s, got {}", kMinTs, kMaxTs, p.Ts));

  // Model parameters, validated against the model's own schema; keys beyond them (the
  // linear model's matrices) are the model's to read.
  const ModelKind& kind = models.at(p.model);
  for (const auto& spec : kind.parameters) {
    if (!spec.choices.empty()) {
      if (auto c = r.opt_string(spec.name, spec.choices)) p.params[spec.name] = *c;
    } else if (auto v = r.opt_vector(spec.name, static_cast<int>(spec.default_value.size()))) {
      for (Eigen::Index i = 0; i < v->size(); ++i) {
        if (spec.range.contains((*v)(i))) continue;
        r.fail(r.find(spec.name), spec.name,
               fmt::format("{}{} must be {}{}, got {}", spec.doc,
                           v->size() > 1 ? fmt::format(" [{}]", i) : "", spec.range.describe(),
                           spec.unit.empty() ? "" : " " + spec.unit, (*v)(i)));
      }
      p.params[spec.name] = *v;
    }
  }
  refuse_other_models_keys(r, models, p.model);
  if (kind.read_matrices) kind.read_matrices(r, p.Ts, p.linear);
  s.model = kind.make(p.params, kind.read_matrices ? &p.linear : nullptr);
  const int n = s.model->n(), m = s.model->m(), q = s.model->p();
  const auto op = s.model->operating_point();

  p.x0 = r.opt_vector("x0", n).value_or(op.x);
  p.W = r.opt_covariance("W", n).value_or(Matrix::Zero(n, n));
  p.V = r.opt_covariance("V", q).value_or(Matrix::Zero(q, q));
  const double inf = std::numeric_limits<double>::infinity();
  p.u_min = r.opt_vector("u_min", m).value_or(Vector::Constant(m, -inf));
  p.u_max = r.opt_vector("u_max", m).value_or(Vector::Constant(m, inf));
  for (int i = 0; i < m; ++i) {
    if (!(p.u_min(i) < p.u_max(i))) {
      r.fail(
          nullptr, "u_min",
          fmt::format("u_min[{}] = {} is not below u_max[{}] = {}", i, p.u_min(i), i, p.u_max(i)));
    }
  }
  // Safe by default: a plant whose commands stop for a few periods applies safe_u.
  p.actuation_timeout_s =
      r.opt_seconds("actuation_timeout_s").value_or(kDefaultActuationTimeoutPeriods * p.Ts);
  p.safe_u = r.opt_vector("safe_u", m).value_or(op.u);
  p.missing_command =
      r.opt_option<MissingCommand>("missing_command").value_or(MissingCommand::kHold);
  const bool linear_model = s.model->is_linear();
  p.integrator = r.opt_option<Integrator>("integrator")
                     .value_or(linear_model ? Integrator::kExact : Integrator::kRk4);
  if (s.model->discrete()) p.integrator = Integrator::kExact;  // nothing to integrate
  if (auto ss = r.opt_int("substeps")) {
    if (*ss < 1 || *ss > 10000) r.fail(r.find("substeps"), "substeps", "must be 1..10000");
    p.substeps = static_cast<int>(*ss);
  }
  std::string why;
  if (!s.model->in_valid_region(p.x0, &why))
    r.fail(nullptr, "x0", "outside the model's region: " + why);
}

PoleDomain read_domain(TableReader& r) {
  auto d = r.opt_string("poles_domain", {"s", "z"});
  return d && *d == "s" ? PoleDomain::kS : PoleDomain::kZ;
}

void read_controller(TableReader& r, Scenario& s) {
  auto& c = s.controller;
  const int n = s.model->n(), m = s.model->m(), q = s.model->p();
  c.kind = r.opt_option<ControllerKind>("kind").value_or(ControllerKind::kLqr);
  if (c.kind == ControllerKind::kLqr) {
    c.Q = r.matrix_or("Q", n, n, Matrix::Identity(n, n));
    c.R = r.matrix_or("R", m, m, Matrix::Identity(m, m));
  } else {
    auto poles = r.opt_poles("poles");
    if (!poles) r.fail(nullptr, "poles", "required for kind = \"place\"");
    if (static_cast<int>(poles->size()) != n) {
      r.fail(r.find("poles"), "poles", fmt::format("expected {} poles, got {}", n, poles->size()));
    }
    c.poles = *poles;
    c.Q = r.matrix_or("Q", n, n, Matrix::Identity(n, n));  // for the reported cost only
    c.R = r.matrix_or("R", m, m, Matrix::Identity(m, m));
  }
  c.poles_domain = read_domain(r);
  c.reference = r.opt_vector("reference", q).value_or(Vector());
  if (auto sigma = r.opt_double("watermark_sigma")) {
    if (!(*sigma >= 0.0) || !std::isfinite(*sigma)) {
      r.fail(r.find("watermark_sigma"), "watermark_sigma",
             fmt::format("must be >= 0 (input units), got {}", *sigma));
    }
    c.watermark_sigma = *sigma;
  }
  if (auto seed = r.opt_int("watermark_seed")) {
    if (*seed < 0) r.fail(r.find("watermark_seed"), "watermark_seed", "must be >= 0");
    c.watermark_seed = static_cast<std::uint64_t>(*seed);
    c.watermark_seed_given = true;
  } else {
    c.watermark_seed = derived_watermark_seed(s.seed);
  }
  c.on_alarm = r.opt_option<AlarmReaction>("on_alarm").value_or(AlarmReaction::kIgnore);
  if (auto hold = r.opt_seconds("alarm_hold_s")) c.alarm_hold_s = *hold;
}

void read_estimator(TableReader& r, Scenario& s) {
  auto& e = s.estimator;
  const int n = s.model->n(), q = s.model->p();
  e.kind = r.opt_option<EstimatorKind>("kind").value_or(EstimatorKind::kKalman);
  e.gain = r.opt_option<KalmanGain>("gain").value_or(KalmanGain::kTimeVarying);
  if (e.kind == EstimatorKind::kLuenberger) {
    auto poles = r.opt_poles("poles");
    if (!poles) r.fail(nullptr, "poles", "required for kind = \"luenberger\"");
    if (static_cast<int>(poles->size()) != n) {
      r.fail(r.find("poles"), "poles", fmt::format("expected {} poles, got {}", n, poles->size()));
    }
    e.poles = *poles;
    e.gain = KalmanGain::kSteady;
  }
  e.poles_domain = read_domain(r);
  e.W = r.opt_covariance("W", n).value_or(s.plant.W);
  e.V = r.opt_covariance("V", q).value_or(s.plant.V);
  e.input = r.opt_option<EstimatorInput>("input").value_or(EstimatorInput::kApplied);
  e.delay_known = r.opt_bool("delay_known").value_or(true);
  e.x0 = r.opt_vector("x0", n).value_or(s.model->operating_point().x);
  e.P0 = r.opt_covariance("P0", n).value_or(Matrix());
}

void read_monitor(TableReader& r, Scenario& s) {
  auto& mo = s.monitor;
  if (auto a = r.opt_double("alpha")) {
    if (!(*a > 0.0 && *a < 0.5))
      r.fail(r.find("alpha"), "alpha", fmt::format("must be in (0, 0.5), got {}", *a));
    mo.alpha = *a;
  }
  const auto& kinds = detector_registry();
  if (kinds.empty()) throw std::logic_error("no detector registered: link ncs::core");
  if (auto d = r.opt_kinds("detectors", kinds)) mo.detectors = *d;
  for (std::size_t i = 0; i < mo.detectors.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (mo.detectors[i] == mo.detectors[j]) {
        r.fail(r.find("detectors"), "detectors",
               fmt::format("'{}' is listed twice", mo.detectors[i]));
      }
    }
  }
  // Each detector reads its own keys (listed or not: a key of an unlisted one is no typo).
  for (const auto& name : kinds.names()) {
    if (const auto& read = kinds.at(name).read) read(r, s);
  }
}

void read_attack(TableReader& r, Scenario& s) {
  AttackConfig a;
  const int n = s.model->n(), m = s.model->m(), q = s.model->p();
  const auto& kinds = attack_registry();
  if (kinds.empty()) throw std::logic_error("no attack registered: link ncs::core");
  const auto kind_name = r.opt_kind("kind", kinds);
  if (!kind_name) r.fail(nullptr, "kind", "required: which attack to run");
  a.kind = *kind_name;
  const AttackKind& kind = kinds.at(a.kind);
  a.position =
      r.opt_option<AttackPosition>("position")
          .value_or(kind.actuator_default ? AttackPosition::kActuator : AttackPosition::kMitm);
  a.start_s = r.opt_seconds("start_s").value_or(0.0);
  if (!(a.start_s >= 0.0 && a.start_s < s.duration_s))
    r.fail(r.find("start_s"), "start_s",
           fmt::format("must be in [0, duration_s = {})", s.duration_s));
  a.duration_s = r.opt_seconds("duration_s").value_or(s.duration_s - a.start_s);
  if (!(a.duration_s > 0.0)) r.fail(r.find("duration_s"), "duration_s", "must be > 0");
  if (auto k = r.opt_table("knows")) {
    a.knows.model = k->opt_bool("model").value_or(true);
    a.knows.kalman_gain = k->opt_bool("kalman_gain").value_or(true);
    a.knows.detector = k->opt_string("detector", {"chi2", "cusum"}).value_or("");
    a.knows.threshold = k->opt_bool("threshold").value_or(true);
    a.knows.keys = k->opt_bool("keys").value_or(a.position == AttackPosition::kCompromisedSensor);
    k->finish();
  } else {
    a.knows.keys = a.position == AttackPosition::kCompromisedSensor;
  }
  // The signal keys every kind may carry; each kind's check says which it needs.
  const int bias_size = kind.input_bias ? m : q;
  a.bias = r.opt_vector("bias", bias_size).value_or(Vector::Zero(bias_size));
  a.ramp_in_s = r.opt_seconds("ramp_in_s").value_or(0.0);
  a.slope = r.opt_vector("slope", q).value_or(Vector::Zero(q));
  a.surge_s = r.opt_seconds("surge_s").value_or(0.0);
  a.record_s = r.opt_seconds("record_s").value_or(a.duration_s);
  a.direction = r.opt_vector("direction", n).value_or(Vector());
  a.margin = r.opt_double("margin").value_or(0.95);
  a.alarm_rate = r.opt_double("alarm_rate").value_or(1.2 * s.monitor.alpha);
  if (const auto* node = r.find("target_state")) {
    if (const auto* str = node->as_string(); str && str->get() == "worst") {
      a.target_state = -1;
    } else if (node->as_string()) {
      r.fail(node, "target_state", "a state index 0.." + std::to_string(n - 1) + " or \"worst\"");
    } else {
      a.target_state = *r.opt_int_in("target_state", 0, n - 1);
    }
  }
  a.magnitude = r.opt_double("magnitude").value_or(0.0);
  a.model_error = r.opt_double("model_error").value_or(0.0);
  a.link = r.opt_option<AttackedLink>("link").value_or(AttackedLink::kSensor);
  a.delay_s = r.opt_seconds("delay_ms", 1e-3).value_or(0.0);
  if (const auto* node = r.find("sweep")) {
    const Vector f = r.vector_of(node, "sweep", -1);
    if (f.size() == 0 || !(f.minCoeff() >= 0.0)) r.fail(node, "sweep", "needs factors >= 0");
    a.sweep.assign(f.data(), f.data() + f.size());
  }

  r.require(a.ramp_in_s >= 0.0 && a.surge_s >= 0.0 && a.delay_s >= 0.0, "ramp_in_s",
            "times must be >= 0");
  r.require(a.margin > 0.0 && a.margin < 1.0, "margin", "must be in (0, 1)");
  if (kind.check) kind.check(r, a, s);
  if (a.position == AttackPosition::kActuator && !kind.may_sit_on_actuator)
    r.fail(r.find("position"), "position", a.kind + " alters sensor values, not the actuator");
  // scale = f: the attack as the factor f of its sweep runs it (what `--set attack.scale`
  // varies in a campaign).
  if (const auto f = r.opt_double("scale")) {
    if (!(*f >= 0.0 && *f <= kMaxAttackScale))
      r.fail(r.find("scale"), "scale",
             fmt::format("must be in [0, {:g}], got {}", kMaxAttackScale, *f));
    a = a.scaled(*f);
    // The scaled attack meets its kind's rules too (a delay scaled to 0 is no delay).
    if (kind.check) kind.check(r, a, s);
  }
  s.attack = a;
}

void read_expect(TableReader& r, Scenario& s) {
  auto& x = s.expect;
  x.stable = r.opt_bool("stable");
  x.estimate_diverges = r.opt_bool("estimate_diverges");
  x.max_cost = r.opt_double("max_cost");
  const int n = s.model->n();
  if (const auto* node = r.find("max_rms_estimation_error")) {
    x.max_rms_estimation_error =
        node->is_number() ? Vector::Constant(n, r.number(node, "max_rms_estimation_error"))
                          : r.vector_of(node, "max_rms_estimation_error", n);
  }
  if (const auto k = r.opt_double("divergence_sigmas")) {
    r.require(*k > 0.0, "divergence_sigmas", "must be > 0 (standard deviations)");
    x.divergence_sigmas = *k;
  }
  x.divergence_bound = r.opt_vector("divergence_bound", n).value_or(Vector());
  r.require(x.divergence_bound.size() == 0 || x.divergence_bound.minCoeff() > 0.0,
            "divergence_bound", "every entry must be > 0 (model units)");
  x.max_false_alarm_rate = r.opt_double("max_false_alarm_rate");
  x.false_alarms_calibrated = r.opt_double("false_alarms_calibrated");
  const auto& detectors = s.monitor.detectors;
  x.detected = r.opt_strings("detected", detectors).value_or(std::vector<std::string>{});
  x.not_detected = r.opt_strings("not_detected", detectors).value_or(std::vector<std::string>{});
  x.within_alpha = r.opt_strings("within_alpha", detectors).value_or(std::vector<std::string>{});
  x.max_detection_delay_s = r.opt_seconds("max_detection_delay_s");
  x.min_state_deviation = r.opt_vector("min_state_deviation", n).value_or(Vector());
  x.max_state_deviation = r.opt_vector("max_state_deviation", n).value_or(Vector());
  const bool attack_keys = !x.detected.empty() || !x.not_detected.empty() ||
                           !x.within_alpha.empty() || x.max_detection_delay_s ||
                           x.min_state_deviation.size() > 0;
  if (attack_keys && !s.attack) {
    r.fail(nullptr, "detected",
           "detection expectations (detected, not_detected, within_alpha, "
           "max_detection_delay_s, min_state_deviation) need an [attack] table");
  }
  if (x.false_alarms_calibrated &&
      !(*x.false_alarms_calibrated > 0.5 && *x.false_alarms_calibrated < 1.0)) {
    r.fail(r.find("false_alarms_calibrated"), "false_alarms_calibrated",
           "is the confidence of the binomial interval, in (0.5, 1), e.g. 0.99");
  }
}

// [links.NAME] keys for transport = "can" (docs/can.md).
void read_can_link(TableReader& r, LinkConfig& link) {
  auto& can = link.can;
  can.iface = r.opt_string("iface").value_or(can.iface);
  if (can.iface.empty() || can.iface.size() >= 16 || can.iface.find('/') != std::string::npos)
    r.fail(r.find("iface"), "iface", fmt::format("'{}' is not an interface name", can.iface));
  can.fd = r.opt_bool("fd").value_or(can.fd);
  // Default blocks: actuation first (lowest id wins arbitration), FD blocks 0x80 higher so
  // one DBC describes both layouts.
  const std::uint32_t block = link.name == "actuation" ? 0x100
                              : link.name == "sensor"  ? 0x110
                                                       : 0x120;
  can.base_id = block + (can.fd ? 0x80u : 0u);
  if (auto id = r.opt_int("id")) {
    if (*id < 0 || *id > 0x7FF - 15)
      r.fail(r.find("id"), "id",
             fmt::format("{} is outside 0..{} (an 11-bit id block of 16 ids)", *id, 0x7FF - 15));
    can.base_id = static_cast<std::uint32_t>(*id);
  }
  can.data_id = can.base_id;
  if (auto data_id = r.opt_int("data_id")) {
    if (*data_id < 0 || *data_id > 0xFFFF - 15)
      r.fail(r.find("data_id"), "data_id",
             fmt::format("{} is outside 0..{}", *data_id, 0xFFFF - 15));
    can.data_id = static_cast<std::uint32_t>(*data_id);
  }
  can.protection = r.opt_option<CanProtection>("protection").value_or(CanProtection::kNone);
  can.key_file = r.opt_string("key_file").value_or("");
  if (can.protection == CanProtection::kSecoc && can.key_file.empty())
    r.fail(nullptr, "key_file", "required with protection = \"secoc\"");
  if (can.protection != CanProtection::kSecoc && !can.key_file.empty())
    r.fail(r.find("key_file"), "key_file", "only used with protection = \"secoc\"");
  if (auto scale = r.opt_double("scale")) {
    if (can.fd) r.fail(r.find("scale"), "scale", "CAN FD links carry float32, not scaled int16");
    if (!(*scale > 0.0) || !std::isfinite(*scale))
      r.fail(r.find("scale"), "scale", fmt::format("must be > 0, got {}", *scale));
    can.scale = *scale;
  }
}

// [links.NAME.dds] (docs/dds.md): topic, partition, domain and QoS of a DDS link.
void read_dds_link(TableReader& r, LinkConfig& link) {
  if (auto dds = r.opt_table("dds")) {
    auto& d = link.dds;
    d.topic = dds->opt_string("topic").value_or(d.topic);
    const auto name_ok = [](const std::string& n, bool allow_empty) {
      if (n.empty()) return allow_empty;
      if (n.size() > 200 || std::isdigit(static_cast<unsigned char>(n[0]))) return false;
      return std::all_of(n.begin(), n.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '/';
      });
    };
    if (!name_ok(d.topic, false))
      dds->fail(dds->find("topic"), "topic",
                fmt::format("'{}' is not a topic name (letters, digits, '_' and '/', not "
                            "starting with a digit)",
                            d.topic));
    d.partition = dds->opt_string("partition").value_or(d.partition);
    if (!name_ok(d.partition, true))
      dds->fail(
          dds->find("partition"), "partition",
          fmt::format("'{}' is not a partition name (letters, digits, '_' and '/')", d.partition));
    if (auto id = dds->opt_int("domain_id")) {
      if (*id < 0 || *id > 232)
        dds->fail(dds->find("domain_id"), "domain_id", fmt::format("{} is outside 0..232", *id));
      d.domain_id = static_cast<int>(*id);
    }
    d.reliability =
        dds->opt_string("reliability", {"best_effort", "reliable"}).value_or(d.reliability);
    if (auto depth = dds->opt_int("history_depth")) {
      if (*depth < 1 || *depth > 10000)
        dds->fail(dds->find("history_depth"), "history_depth",
                  fmt::format("{} is outside 1..10000", *depth));
      d.history_depth = static_cast<int>(*depth);
    }
    if (auto deadline = dds->opt_seconds("deadline_s")) d.deadline_s = *deadline;
    dds->finish();
  }
}

// What a link's transport reads from its [links.NAME] table; the link factory
// (transport/links/) opens the channels under the same names.
struct TransportOptions {
  std::vector<std::string> keys;  ///< its keys, refused on links of another transport
  void (*read)(TableReader&, LinkConfig&) = nullptr;
  bool ip = true;  ///< carried over IP, so it links processes on different [hosts]
};

// In the order the scenario reader names them.
const Registry<TransportOptions>& transports() {
  static const Registry<TransportOptions> registry = [] {
    Registry<TransportOptions> r("transport", Registry<TransportOptions>::Order::kAdded);
    r.add("lcm", {{}, nullptr, true});
    r.add("can", {{"iface", "id", "fd", "protection", "key_file", "data_id", "scale"},
                  read_can_link,
                  false});
    r.add("dds", {{"dds"}, read_dds_link, true});
    return r;
  }();
  return registry;
}

// [links.NAME] transport, channel and [links.NAME.impair] (times in ms, as netem users write them).
void read_link(TableReader& r, LinkConfig& link, double Ts) {
  const auto& kinds = transports();
  link.transport = r.opt_kind("transport", kinds).value_or(link.transport);
  link.channel = r.opt_string("channel").value_or(link.channel);
  if (!valid_channel(link.channel))
    r.fail(r.find("channel"), "channel",
           fmt::format("'{}' is not an LCM channel name (1..{} letters, digits and '_', starting "
                       "with a letter: LCM refuses names over 63 characters and a man in the "
                       "middle adds \"{}\")",
                       link.channel, kMaxChannelLength, kUpstreamSuffix));
  // Another transport's keys are refused, so that a typo'd transport is not silent.
  for (const auto& other : kinds.names()) {
    if (other == link.transport) continue;
    for (const auto& key : kinds.at(other).keys) {
      if (r.has(key))
        r.fail(r.find(key), key,
               fmt::format("only for transport = \"{}\" (this link is \"{}\")", other,
                           link.transport));
    }
  }
  if (const auto read = kinds.at(link.transport).read) read(r, link);
  auto& im = link.impair;
  im.late_after_s = Ts;
  auto imp = r.opt_table("impair");
  if (!imp) return;
  auto ms = [&](const char* key) { return imp->opt_seconds(key, 1e-3).value_or(0.0); };
  im.delay_s = ms("delay_ms");
  im.jitter_s = ms("jitter_ms");
  if (auto late = imp->opt_seconds("late_after_ms", 1e-3)) im.late_after_s = *late;
  const auto kind =
      imp->opt_string("jitter", {"uniform", "normal", "exponential"}).value_or("uniform");
  im.jitter = kind == "normal"        ? JitterDistribution::kNormal
              : kind == "exponential" ? JitterDistribution::kExponential
                                      : JitterDistribution::kUniform;
  im.loss = imp->opt_double("loss").value_or(0.0);
  if (auto b = imp->opt_table("burst")) {
    GilbertElliott ge;
    ge.p_good_bad = b->opt_double("p_good_bad").value_or(ge.p_good_bad);
    ge.p_bad_good = b->opt_double("p_bad_good").value_or(ge.p_bad_good);
    ge.loss_good = b->opt_double("loss_good").value_or(ge.loss_good);
    ge.loss_bad = b->opt_double("loss_bad").value_or(ge.loss_bad);
    b->finish();
    im.burst = ge;
  }
  im.duplicate = imp->opt_double("duplicate").value_or(0.0);
  im.reorder = imp->opt_double("reorder").value_or(0.0);
  im.rate_bps = imp->opt_double("rate_bps").value_or(0.0);
  try {
    im.validate();
  } catch (const std::invalid_argument& e) {
    // validate() names its field ("loss must be ...", "delay_s must be ..."): point at the
    // scenario key it came from, which is in ms where the field is in s.
    const std::string what = e.what();
    std::string field = what.substr(0, what.find(' '));
    if (field.size() > 2 && field.ends_with("_s"))
      field = field.substr(0, field.size() - 2) + "_ms";
    imp->fail(imp->has(field) ? imp->find(field) : nullptr, field, what.substr(what.find(' ') + 1));
  }
  imp->finish();
}

void read_links(TableReader& r, Scenario& s) {
  std::vector<const LinkConfig*> can_links;
  for (LinkConfig* link : {&s.links.sensor, &s.links.estimate, &s.links.actuation}) {
    link->impair.late_after_s = s.plant.Ts;
    if (auto t = r.opt_table(link->name)) {
      read_link(*t, *link, s.plant.Ts);
      if (link->transport == "can") {
        auto& can = link->can;
        // A relative key file is relative to the scenario file, like an #include.
        if (!can.key_file.empty() && can.key_file.front() != '/') {
          const auto slash = s.source.rfind('/');
          if (slash != std::string::npos)
            can.key_file = s.source.substr(0, slash + 1) + can.key_file;
        }
        if (!can.key_file.empty() && !std::ifstream(can.key_file))
          t->fail(t->find("key_file"), "key_file", fmt::format("cannot read '{}'", can.key_file));
        for (const LinkConfig* other : can_links) {
          if (other->can.iface == can.iface && other->can.base_id < can.base_id + 16 &&
              can.base_id < other->can.base_id + 16) {
            t->fail(t->has("id") ? t->find("id") : nullptr, "id",
                    fmt::format("ids 0x{:03X}..0x{:03X} on {} overlap link {}'s 0x{:03X}..0x{:03X}",
                                can.base_id, can.base_id + 15, can.iface, other->name,
                                other->can.base_id, other->can.base_id + 15));
          }
        }
        can_links.push_back(link);
      }
      t->finish();
    }
  }
  // Every listener tells the links apart by channel (the launcher hears CAN and DDS links
  // mirrored onto LCM under it), so a channel names one link and nothing else.
  std::vector<const LinkConfig*> done;
  for (const LinkConfig* link : {&s.links.sensor, &s.links.estimate, &s.links.actuation}) {
    const auto refuse = [&](const std::string& why) {
      auto t = r.opt_table(link->name);
      if (!t) r.fail(nullptr, link->name + ".channel", why);
      t->fail(t->has("channel") ? t->find("channel") : nullptr, "channel", why);
    };
    const auto clash = [&](const std::string& other) {
      return other == link->channel || other + kUpstreamSuffix == link->channel ||
             link->channel + kUpstreamSuffix == other;
    };
    for (const char* reserved : kProtocolChannels)
      if (clash(reserved))
        refuse(fmt::format("'{}' is taken by the run protocol's {}", link->channel, reserved));
    for (const LinkConfig* other : done)
      if (clash(other->channel))
        refuse(fmt::format("'{}' collides with link {}'s channel '{}'", link->channel, other->name,
                           other->channel));
    done.push_back(link);
  }
}

// [hosts] (docs/dds.md): the host each process runs on. Every process needs one, so that the
// launcher can build the hosts and a user can start the processes by hand on real ones.
void read_hosts(TableReader& r, Scenario& s) {
  std::vector<std::string> processes = {"plant", "estimator", "controller"};
  if (s.attack) processes.push_back("attacker");
  if (r.has("attacker") && !s.attack)
    r.fail(r.find("attacker"), "attacker", "only with an [attack] table (no attacker runs)");
  const auto name_ok = [](const std::string& n) {
    return !n.empty() && n.size() <= 32 &&
           n.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-") == std::string::npos;
  };
  for (const auto& process : processes) {
    const auto host = r.opt_string(process);
    if (!host)
      r.fail(nullptr, process,
             fmt::format("required: every process needs a host ({})", fmt::join(processes, ", ")));
    if (!name_ok(*host))
      r.fail(r.find(process), process,
             fmt::format("'{}' is not a host name (1..32 lower-case letters, digits, _ and -)",
                         *host));
    s.hosts[process] = *host;
  }
  // The host namespaces carry IP only: a CAN interface stays in the launcher's namespace.
  std::vector<std::string> ip;
  for (const auto& name : transports().names())
    if (transports().at(name).ip) ip.push_back(name);
  for (const LinkConfig* link : {&s.links.sensor, &s.links.estimate, &s.links.actuation}) {
    if (!transports().at(link->transport).ip)
      r.fail(nullptr, "",
             fmt::format("link {} uses transport = \"{}\"; [hosts] needs {} links", link->name,
                         link->transport, fmt::join(ip, " or ")));
  }
}

// [dds] (docs/dds.md): settings for every DDS link of the scenario.
void read_dds(TableReader& r, Scenario& s) {
  s.dds.security = r.opt_bool("security").value_or(false);
  const bool any_dds = s.links.sensor.transport == "dds" || s.links.estimate.transport == "dds" ||
                       s.links.actuation.transport == "dds";
  if (s.dds.security && !any_dds)
    r.fail(r.find("security"), "security",
           "no link uses transport = \"dds\", so there is nothing to secure");
}

Scenario parse(const toml::table& root, const std::string& source) {
  Scenario s;
  s.source = source;
  TableReader top(root, "", source);
  s.name = top.opt_string("name").value_or("unnamed");
  // The name is the run directory's (runs/<name>): one path component, nothing else.
  if (!valid_run_name(s.name))
    top.fail(top.find("name"), "name",
             fmt::format("'{}' is not a run name (1..{} letters, digits, '_', '-' and '.', not "
                         "starting with '.')",
                         s.name, kMaxNameLength));
  if (auto seed = top.opt_int("seed")) {
    if (*seed < 0) top.fail(top.find("seed"), "seed", "must be >= 0");
    s.seed = static_cast<std::uint64_t>(*seed);
  }
  s.duration_s = top.positive("duration_s", 10.0);
  if (s.duration_s > TableReader::kMaxSeconds)
    top.fail(top.find("duration_s"), "duration_s",
             fmt::format("must be <= {:g} s, got {}", TableReader::kMaxSeconds, s.duration_s));
  std::uint64_t max_samples = kDefaultMaxSamples;
  if (auto cap = top.opt_int("max_samples")) {
    if (*cap < 1 || *cap > static_cast<std::int64_t>(kMaxMaxSamples))
      top.fail(top.find("max_samples"), "max_samples",
               fmt::format("must be 1..{}, got {}", kMaxMaxSamples, *cap));
    max_samples = static_cast<std::uint64_t>(*cap);
  }

  auto plant = top.opt_table("plant");
  if (!plant) top.fail(nullptr, "plant", "a [plant] table is required");
  read_plant(*plant, s);
  plant->finish();
  if (s.duration_s < s.plant.Ts)
    top.fail(top.find("duration_s"), "duration_s", "shorter than one sample period");
  // Checked before anything runs: every sample is a row of timeseries.csv and, in ncs run,
  // a row held in memory until the end.
  if (const double n = s.duration_s / s.plant.Ts; n > static_cast<double>(max_samples))
    top.fail(top.find("duration_s"), "duration_s",
             fmt::format("duration_s / Ts = {:.4g} samples, above the cap of {} (raise it with "
                         "max_samples = N at the top of the scenario, up to {})",
                         n, max_samples, kMaxMaxSamples));

  struct Section {
    const char* key;
    void (*read)(TableReader&, Scenario&);
  };
  for (const Section sec :
       {Section{"controller", read_controller}, Section{"estimator", read_estimator},
        Section{"monitor", read_monitor}, Section{"links", read_links}}) {
    if (auto t = top.opt_table(sec.key)) {
      sec.read(*t, s);
      t->finish();
    } else {
      toml::table empty;
      TableReader e(empty, sec.key, source);
      sec.read(e, s);
    }
  }
  // [attack] is optional; [expect] comes last because its keys refer to the attack.
  if (auto t = top.opt_table("attack")) {
    read_attack(*t, s);
    t->finish();
  }
  if (auto t = top.opt_table("hosts")) {
    read_hosts(*t, s);
    t->finish();
  }
  if (auto t = top.opt_table("dds")) {
    read_dds(*t, s);
    t->finish();
  }
  if (auto t = top.opt_table("expect")) {
    read_expect(*t, s);
    t->finish();
  } else {
    toml::table empty;
    TableReader e(empty, "expect", source);
    read_expect(e, s);
  }
  top.finish();
  return s;
}

}  // namespace

Registry<DetectorKind>& detector_registry() {
  static Registry<DetectorKind> registry("detector");
  return registry;
}

std::uint64_t Scenario::samples() const {
  return static_cast<std::uint64_t>(std::floor(duration_s / plant.Ts + 1e-9));
}

Registry<AttackKind>& attack_registry() {
  static Registry<AttackKind> registry("attack");
  return registry;
}

AttackConfig AttackConfig::scaled(double f) const {
  AttackConfig a = *this;
  if (const auto& scale = attack_registry().at(kind).scale) {
    scale(a, f);
  } else {
    a.bias *= f;
  }
  return a;
}

bool AttackConfig::on_sensor_link() const {
  switch (attack_registry().at(kind).links) {
    case AttackLinks::kSensor:
    case AttackLinks::kSensorAndActuation:
      return position != AttackPosition::kActuator;
    case AttackLinks::kActuation:
      return false;
    case AttackLinks::kChosen:
      return link == AttackedLink::kSensor;
  }
  return false;
}

bool AttackConfig::on_actuation_link() const {
  switch (attack_registry().at(kind).links) {
    case AttackLinks::kSensor:
      return false;
    case AttackLinks::kActuation:
    case AttackLinks::kSensorAndActuation:
      return true;
    case AttackLinks::kChosen:
      return link == AttackedLink::kActuation;
  }
  return false;
}

std::pair<std::uint64_t, std::uint64_t> Scenario::attack_window() const {
  if (!attack) return {0, 0};
  const auto first = static_cast<std::uint64_t>(std::ceil(attack->start_s / plant.Ts - 1e-9));
  const auto last = static_cast<std::uint64_t>(
      std::ceil((attack->start_s + attack->duration_s) / plant.Ts - 1e-9));
  return {first, std::min(last, samples())};
}

namespace {

toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return detail::read_toml(text, source);
  } catch (const detail::TomlTextError& e) {
    throw ScenarioError(fmt::format("{}:{}: TOML syntax error: {}", source, e.line, e.what()));
  }
}

std::vector<std::string> key_parts(const std::string& key, const std::string& origin) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (true) {
    const std::size_t dot = key.find('.', begin);
    parts.push_back(key.substr(begin, dot == std::string::npos ? dot : dot - begin));
    // Bare TOML keys only: a dotted path never needs quoting in a scenario.
    if (!detail::is_bare_key(parts.back()))
      throw ScenarioError(fmt::format(
          "{}: '{}' is not a scenario key (dotted bare keys, e.g. links.sensor.impair.loss)",
          origin, key));
    if (dot == std::string::npos) return parts;
    begin = dot + 1;
  }
}

// "v = TEXT" parsed as a document of exactly that one key: a value cannot smuggle in a
// second key or table (a newline is refused before TOML sees it).
toml::table parse_value_document(const std::string& prefix, const std::string& value,
                                 const std::string& suffix, const std::string& origin) {
  if (value.find_first_of("\n\r") != std::string::npos)
    throw ScenarioError(fmt::format("{}: a value is one line of TOML", origin));
  toml::table doc;
  try {
    doc = detail::read_toml("v = " + prefix + value + suffix, origin);
  } catch (const detail::TomlTextError& e) {
    throw ScenarioError(fmt::format("{}: '{}' is not a TOML value: {}", origin, value, e.what()));
  }
  if (doc.size() != 1 || !doc.contains("v"))
    throw ScenarioError(fmt::format("{}: '{}' is not one TOML value", origin, value));
  return doc;
}

void apply_override(toml::table& root, const ScenarioOverride& o) {
  const std::string origin = "--set " + o.text();
  const auto parts = key_parts(o.key, origin);
  toml::table doc = parse_value_document("", o.value, "", origin);
  toml::table* table = &root;
  std::string path;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    path += (i ? "." : "") + parts[i];
    toml::node* next = table->get(parts[i]);
    if (next == nullptr) {
      next =
          &table->insert_or_assign(toml::key(parts[i], doc.source()), toml::table{}).first->second;
    }
    table = next->as_table();
    if (table == nullptr)
      throw ScenarioError(fmt::format("{}: {} is a value, not a table", origin, path));
  }
  table->insert_or_assign(toml::key(parts.back(), doc.source()), std::move(*doc.get("v")));
}

}  // namespace

std::uint64_t derived_watermark_seed(std::uint64_t seed) { return seed ^ 0x5761746572ull; }

void use_run_seed(Scenario& s, std::uint64_t seed) {
  if (!s.controller.watermark_seed_given)
    s.controller.watermark_seed = derived_watermark_seed(seed);
}

ScenarioOverride parse_override(const std::string& text) {
  const std::size_t eq = text.find('=');
  const std::string origin = "--set " + text;
  if (eq == std::string::npos || eq + 1 == text.size())
    throw ScenarioError(fmt::format("{}: expected KEY=VALUE", origin));
  ScenarioOverride o{text.substr(0, eq), text.substr(eq + 1)};
  key_parts(o.key, origin);
  parse_value_document("", o.value, "", origin);
  return o;
}

std::vector<ScenarioOverride> parse_override_list(const std::string& text) {
  const ScenarioOverride whole = [&] {
    const std::size_t eq = text.find('=');
    if (eq == std::string::npos || eq + 1 == text.size())
      throw ScenarioError(fmt::format("--set {}: expected KEY=V1,V2,...", text));
    return ScenarioOverride{text.substr(0, eq), text.substr(eq + 1)};
  }();
  const std::string origin = "--set " + text;
  key_parts(whole.key, origin);
  // The values as the elements of one array; each keeps the text it was written as.
  const toml::table doc = parse_value_document("[", whole.value, "]", origin);
  const std::string line = "v = [" + whole.value + "]";
  std::vector<ScenarioOverride> out;
  // toml++ counts columns in code points; the text is sliced in bytes.
  const auto byte_offset = [&](std::size_t column) {
    std::size_t point = 1;
    for (std::size_t i = 0; i < line.size(); ++i) {
      if ((static_cast<unsigned char>(line[i]) & 0xC0) == 0x80) continue;  // continuation
      if (point == column) return i;
      ++point;
    }
    return line.size();  // the column one past the last code point
  };
  for (const auto& e : *doc.get("v")->as_array()) {
    const auto b = e.source().begin.column, end = e.source().end.column;
    if (b < 1 || end <= b)
      throw std::logic_error("toml++ gave an element without its source columns");
    const std::size_t from = byte_offset(b), to = byte_offset(end);
    if (to > line.size() || to <= from)
      throw std::logic_error("toml++ gave an element outside its line");
    out.push_back({whole.key, line.substr(from, to - from)});
  }
  if (out.empty()) throw ScenarioError(fmt::format("{}: no values", origin));
  return out;
}

std::string apply_overrides(const std::string& text, const std::string& source,
                            const std::vector<ScenarioOverride>& overrides) {
  toml::table root = parse_toml(text, source);
  for (const auto& o : overrides) apply_override(root, o);
  return detail::write_toml(root);
}

Scenario load_scenario_string(const std::string& text, const std::string& source,
                              const std::vector<ScenarioOverride>& overrides) {
  toml::table root = parse_toml(text, source);
  for (const auto& o : overrides) apply_override(root, o);
  try {
    return parse(root, source);
  } catch (const std::invalid_argument& e) {
    // Model construction errors (e.g. an inconsistent linear model) carry no line.
    throw ScenarioError(fmt::format("{}: {}", source, e.what()));
  }
}

Scenario load_scenario_file(const std::string& path,
                            const std::vector<ScenarioOverride>& overrides) {
  return load_scenario_string(read_scenario_text(path), path, overrides);
}

std::string read_scenario_text(const std::string& path) {
  // A regular file under the cap, opened without blocking (a FIFO would wait for a writer
  // forever) and read no further than the cap (a device never ends).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0)
    throw ScenarioError(
        fmt::format("{}: cannot open scenario file: {}", path, std::strerror(errno)));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0)
    throw ScenarioError(
        fmt::format("{}: cannot stat scenario file: {}", path, std::strerror(errno)));
  if (!S_ISREG(st.st_mode)) {
    const char* what = S_ISDIR(st.st_mode)    ? "a directory"
                       : S_ISFIFO(st.st_mode) ? "a FIFO"
                       : S_ISCHR(st.st_mode)  ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file";
    throw ScenarioError(fmt::format("{}: a scenario is a regular file, this is {}", path, what));
  }
  if (static_cast<std::uint64_t>(st.st_size) > kMaxScenarioBytes)
    throw ScenarioError(fmt::format("{}: {} bytes, above the scenario size cap of {} bytes", path,
                                    st.st_size, kMaxScenarioBytes));
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      throw ScenarioError(
          fmt::format("{}: reading the scenario failed: {}", path, std::strerror(errno)));
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > kMaxScenarioBytes)  // it grew while being read
      throw ScenarioError(fmt::format("{}: longer than the scenario size cap of {} bytes", path,
                                      kMaxScenarioBytes));
  }
  return text;
}

const std::string& default_scenario_text() {
  static const std::string text = kDefaultScenarioText;
  return text;
}

const char* const kDefaultScenarioSource = "<built-in default: cart_pole>";

Scenario default_scenario(const std::vector<ScenarioOverride>& overrides) {
  return load_scenario_string(default_scenario_text(), kDefaultScenarioSource, overrides);
}

}  // namespace ncs
