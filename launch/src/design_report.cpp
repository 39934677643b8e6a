#include "ncs/launch/design_report.hpp"

#include <fmt/format.h>

#include <cmath>
#include <sstream>
#include <utility>

#include "json_text.hpp"
#include "ncs/attacker/attacker.hpp"
#include "ncs/attacker/stealthy_plan.hpp"
#include "ncs/estimator/detectors.hpp"

namespace ncs {

namespace {

nlohmann::json matrix_json(const Matrix& M) {
  nlohmann::json::array_t rows;
  rows.reserve(static_cast<std::size_t>(M.rows()));
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    nlohmann::json::array_t row;
    row.reserve(static_cast<std::size_t>(M.cols()));
    for (Eigen::Index j = 0; j < M.cols(); ++j) row.emplace_back(M(i, j));
    rows.emplace_back(std::move(row));
  }
  return rows;
}

nlohmann::json vector_json(const Vector& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

nlohmann::json complex_json(const ComplexVector& zs) {
  auto out = nlohmann::json::array();
  for (const auto z : zs) out.push_back({z.real(), z.imag()});
  return out;
}

nlohmann::json structure_json(const StructuralReport& s) {
  auto modes = nlohmann::json::array();
  for (const auto& m : s.modes) {
    modes.push_back({{"eigenvalue", {m.eigenvalue.real(), m.eigenvalue.imag()}},
                     {"stable", m.stable},
                     {"controllable", m.controllable},
                     {"observable", m.observable},
                     {"pbh_rank_controllable", m.rank_controllable},
                     {"pbh_rank_observable", m.rank_observable}});
  }
  return {{"rank_controllability", s.rank_controllability},
          {"rank_observability", s.rank_observability},
          {"controllable", s.controllable},
          {"observable", s.observable},
          {"stabilizable", s.stabilizable},
          {"detectable", s.detectable},
          {"modes", modes}};
}

std::string matrix_text(const Matrix& M, const std::string& indent = "    ") {
  std::string out;
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    out += indent + "[";
    for (Eigen::Index j = 0; j < M.cols(); ++j)
      out += fmt::format("{}{:12.6g}", j ? " " : "", M(i, j));
    out += " ]\n";
  }
  return out;
}

std::string complex_text(const ComplexVector& zs) {
  if (zs.empty()) return "(none)";
  std::string out;
  for (std::size_t i = 0; i < zs.size(); ++i) out += (i ? ", " : "") + format_complex(zs[i]);
  return out;
}

}  // namespace

nlohmann::json detector_thresholds(const Scenario& s) {
  const ResidualMonitor mon(s.monitor, s.model->p(), s.plant.Ts);
  nlohmann::json j = nlohmann::json::object();
  for (const auto& d : mon.detectors()) {
    auto& e = j[d->name()];
    e = {{"threshold", d->threshold()},
         {"alarm_when", d->alarms_below() ? "below" : "above"},
         {"alpha_calibrated", d->alpha_calibrated()},
         {"alarm_memory", d->alarm_memory()},
         {"alarm_dispersion", d->alarm_dispersion()}};
    if (d->alpha_calibrated()) e["alpha"] = s.monitor.alpha;
    if (const auto* c = dynamic_cast<const CusumDetector*>(d.get())) e["bias"] = c->bias();
    if (const auto* w = dynamic_cast<const WindowChiSquareDetector*>(d.get()))
      e["window"] = w->window();
    if (const auto* m = dynamic_cast<const MewmaDetector*>(d.get())) {
      const auto& c = m->calibration();
      e["lambda"] = c.lambda;
      e["calibration"] = {{"method", "monte_carlo"},
                          {"arl", c.arl},
                          {"arl_std_error", c.arl_std_error},
                          {"target_arl", 1.0 / c.alpha},
                          {"paths", c.paths},
                          {"path_length", c.path_length},
                          {"seed", c.seed},
                          {"source", c.source},
                          {"cache_file", c.cache_file},
                          {"cache_note", c.cache_note}};
    }
    if (const auto* w = dynamic_cast<const WatermarkDetector*>(d.get())) {
      e["window"] = w->alarm_memory();
      e["sigma"] = s.controller.watermark_sigma;
    }
  }
  return j;
}

std::optional<Complex> attacker_zero(const Scenario& s, const SystemDesign& d) {
  return Attacker(s, d).zero();
}

nlohmann::json attack_design_json(const Scenario& s, const SystemDesign& d) {
  if (!s.attack) return nullptr;
  const auto& a = *s.attack;
  const auto [first, last] = s.attack_window();
  nlohmann::json j = {{"kind", a.kind},
                      {"position", to_string(a.position)},
                      {"sensor_link", a.on_sensor_link()},
                      {"actuation_link", a.on_actuation_link()},
                      {"first_sample", first},
                      {"end_sample", last}};
  const Attacker attacker(s, d);
  if (const auto z = attacker.zero()) {
    j["zero"] = complex_json({*z});
    j["zero_magnitude"] = std::abs(*z);
    j["input_direction"] = vector_json(attacker.zero_input_direction());
    // |z| > 1: the state along the zero direction grows while the output stays at zero.
    j["grows"] = std::abs(*z) > 1.0;
  }
  if (a.kind == "stealthy") {
    const StealthyPlan plan = plan_stealthy_attack(s, d);
    auto bound = nlohmann::json::array();  // +inf (an unbounded reachable set) is null
    for (Eigen::Index i = 0; i < plan.bound.size(); ++i)
      bound.push_back(std::isfinite(plan.bound(i)) ? nlohmann::json(plan.bound(i))
                                                   : nlohmann::json());
    j["stealthy"] = {{"detector", plan.detector},
                     {"alarm_rate", plan.alarm_rate},
                     {"delta", plan.delta},
                     {"residual_covariance", matrix_json(plan.S)},
                     {"target_state", plan.target},
                     {"reachable_bound", bound},
                     {"bound_sample", plan.bound_sample}};
  }
  return j;
}

static void write_stationary(JsonText& j, const StationaryCovariance& c) {
  j.begin_object();
  j.field("arrival", c.arrival);
  j.field("command_arrival", c.command_arrival);
  j.field("missing_command", to_string(c.missing_command));
  j.field("mean_square_radius", c.mean_square_radius);
  j.field("mean_square_stable", c.exists);
  if (c.exists) {
    j.field("joint", c.joint);
  } else {
    j.field("joint", nullptr);
  }
  j.end_object();
}

std::string design_to_json(const Scenario& s, const SystemDesign& d) {
  JsonText j;
  j.begin_object();
  j.field("scenario", s.name);
  j.field("model", s.plant.model);
  j.field("n", d.discrete.n());
  j.field("m", d.discrete.m());
  j.field("p", d.discrete.p());
  j.field("Ts", s.plant.Ts);
  j.field("continuous", !d.model.discrete());
  j.key("operating_point").begin_object();
  j.field("x", d.op.x).field("u", d.op.u).field("y", d.op.y);
  j.end_object();
  if (!d.model.discrete()) j.field("A", d.model.A).field("B", d.model.B);
  j.field("Ad", d.discrete.A).field("Bd", d.discrete.B);
  j.field("C", d.discrete.C).field("D", d.discrete.D);
  j.field("controllable", d.structure.controllable);
  j.field("observable", d.structure.observable);
  j.field("stabilizable", d.structure.stabilizable);
  j.field("detectable", d.structure.detectable);
  j.field("structure", structure_json(d.structure));
  j.field("structure_continuous", structure_json(d.structure_continuous));
  j.field("invariant_zeros", d.invariant_zeros);
  j.field("invariant_zeros_discrete", d.invariant_zeros_discrete);
  j.field("controller", to_string(s.controller.kind));
  j.field("estimator", to_string(s.estimator.kind));
  j.field("K", d.K).field("L", d.observer.L).field("M", d.observer.M);
  j.field("P_prior", d.observer.P_prior);
  // The structure analysis already has them: eigenvalues(Ad), sorted, one mode each.
  ComplexVector open_loop;
  open_loop.reserve(d.structure.modes.size());
  for (const auto& mode : d.structure.modes) open_loop.push_back(mode.eigenvalue);
  const ComplexVector unstable = unstable_closed_loop_eigenvalues(d);
  j.field("eig_open_loop", open_loop);
  j.field("eig_controller", d.eig_controller);
  j.field("eig_observer", d.observer.eig);
  j.field("eig_closed_loop", d.separation.eig_joint);
  j.field("separation_error", d.separation.error);
  j.field("closed_loop_stable", unstable.empty());
  j.field("unstable_closed_loop_eigenvalues", unstable);
  j.key("stationary_covariance").begin_object();
  j.key("nominal");
  write_stationary(j, d.stationary_nominal);
  j.key("lossy");
  write_stationary(j, d.stationary_lossy);
  j.end_object();
  j.field("thresholds", detector_thresholds(s));
  j.field("attack", attack_design_json(s, d));
  j.end_object();
  return j.text();
}

std::string design_to_text(const Scenario& s, const SystemDesign& d) {
  std::ostringstream o;
  const auto sn = s.model->state_names(), in = s.model->input_names(), on = s.model->output_names();
  o << fmt::format("scenario {}  ({})\nplant {}: n = {}, m = {}, p = {}, Ts = {} s\n", s.name,
                   s.source, s.plant.model, d.discrete.n(), d.discrete.m(), d.discrete.p(),
                   s.plant.Ts);
  o << fmt::format("  states  {}\n  inputs  {}\n  outputs {}\n", fmt::join(sn, ", "),
                   fmt::join(in, ", "), fmt::join(on, ", "));
  o << fmt::format("operating point x0 = [{:.6g}], u0 = [{:.6g}]\n", fmt::join(d.op.x, ", "),
                   fmt::join(d.op.u, ", "));
  if (!d.model.discrete()) {
    o << "\ncontinuous model (linearised):\n  A =\n"
      << matrix_text(d.model.A) << "  B =\n"
      << matrix_text(d.model.B);
  }
  o << fmt::format("\ndiscrete model (ZOH, Ts = {} s):\n  Ad =\n", s.plant.Ts)
    << matrix_text(d.discrete.A) << "  Bd =\n"
    << matrix_text(d.discrete.B) << "  C =\n"
    << matrix_text(d.discrete.C);
  auto structure = [&](const StructuralReport& r, const char* domain) {
    o << fmt::format(
        "\nstructure ({}): rank ctrb = {}/{}, rank obsv = {}/{} -> {}controllable, "
        "{}observable, {}stabilisable, {}detectable\n",
        domain, r.rank_controllability, r.n, r.rank_observability, r.n,
        r.controllable ? "" : "NOT ", r.observable ? "" : "NOT ", r.stabilizable ? "" : "NOT ",
        r.detectable ? "" : "NOT ");
    o << "  PBH per eigenvalue:   eigenvalue        stable  ctrl(rank)  obsv(rank)\n";
    for (const auto& m : r.modes) {
      o << fmt::format("  {:>30}  {:>6}  {:>4} ({})    {:>4} ({})\n", format_complex(m.eigenvalue),
                       m.stable ? "yes" : "NO", m.controllable ? "yes" : "NO", m.rank_controllable,
                       m.observable ? "yes" : "NO", m.rank_observable);
    }
  };
  if (!d.model.discrete()) structure(d.structure_continuous, "continuous");
  structure(d.structure, "discrete");
  o << "\ninvariant zeros (" << (d.model.discrete() ? "z" : "s")
    << "): " << complex_text(d.invariant_zeros) << "\n";
  if (!d.model.discrete())
    o << "invariant zeros (z): " << complex_text(d.invariant_zeros_discrete) << "\n";
  o << fmt::format("\ncontroller ({}): u = -K x\n  K =\n", to_string(s.controller.kind))
    << matrix_text(d.K);
  o << "  eig(A - BK) = " << complex_text(d.eig_controller) << "\n";
  o << fmt::format("\nestimator ({}{}):\n", to_string(s.estimator.kind),
                   s.estimator.kind == EstimatorKind::kKalman
                       ? fmt::format(", {} gain", to_string(s.estimator.gain))
                       : "");
  o << "  predictor gain L (x^[k+1|k] = A x^ + B u + L r):\n" << matrix_text(d.observer.L);
  o << "  filter gain M    (x^[k|k] = x^[k|k-1] + M r, L = A M):\n" << matrix_text(d.observer.M);
  o << "  eig(A - LC) = " << complex_text(d.observer.eig) << "\n";
  o << "\njoint closed loop in (x, e): eig = " << complex_text(d.separation.eig_joint) << "\n";
  o << fmt::format("separation check: max |eig(joint) - eig(A-BK) u eig(A-LC)| = {:.3g}\n",
                   d.separation.error);
  const auto unstable = unstable_closed_loop_eigenvalues(d);
  if (!unstable.empty())
    o << "  UNSTABLE: eigenvalues on or outside the unit circle: " << complex_text(unstable)
      << "\n";
  const auto stationary = [&](const StationaryCovariance& c, const char* what) {
    o << fmt::format(
        "stationary covariance, {} (arrival {:.4g}, commands {:.4g}, {} without one): "
        "mean-square radius {:.6g}",
        what, c.arrival, c.command_arrival, c.missing_command, c.mean_square_radius);
    if (c.exists) {
      const Vector sd = c.joint.diagonal().head(d.discrete.n()).cwiseSqrt();
      o << fmt::format(", state sd [{:.4g}]\n", fmt::join(sd, ", "));
    } else {
      o << " >= 1: not mean-square stable, no stationary covariance\n";
    }
  };
  stationary(d.stationary_nominal, "every sample");
  if (d.stationary_lossy.arrival < 1.0 || d.stationary_lossy.command_arrival < 1.0)
    stationary(d.stationary_lossy, "the links' losses");
  o << fmt::format("\nmonitor (alpha = {}):\n", s.monitor.alpha);
  const auto thresholds = detector_thresholds(s);
  for (const auto& [name, t] : thresholds.items()) {
    o << fmt::format("  {:11} threshold {:.6g}{}", name, t["threshold"].get<double>(),
                     t["alarm_when"] == "below" ? " (alarm below)" : "");
    if (t.contains("bias")) o << fmt::format("  (bias {:.6g})", t["bias"].get<double>());
    if (t.contains("window")) o << fmt::format("  (window {})", t["window"].get<int>());
    if (!t["alpha_calibrated"].get<bool>()) o << "  (fixed limit, not from alpha)";
    if (t["alarm_dispersion"].get<double>() > 1.0) {
      o << fmt::format("  (alarms cluster: count variance x{:.3g})",
                       t["alarm_dispersion"].get<double>());
    }
    if (t.contains("calibration")) {
      const auto& c = t["calibration"];
      o << fmt::format(
          "\n              lambda {:.6g}; Monte Carlo: ARL {:.1f} +- {:.1f} (target {:.1f})"
          " from {} paths, {}",
          t["lambda"].get<double>(), c["arl"].get<double>(), c["arl_std_error"].get<double>(),
          c["target_arl"].get<double>(), c["paths"].get<int>(),
          c["source"].get<std::string>() == "disk" ? "loaded from the cache" : "computed");
      if (!c["cache_file"].get<std::string>().empty())
        o << fmt::format("\n              cache {}", c["cache_file"].get<std::string>());
      if (!c["cache_note"].get<std::string>().empty())
        o << fmt::format("\n              note: {}", c["cache_note"].get<std::string>());
    }
    o << "\n";
  }
  const auto attack = attack_design_json(s, d);
  if (!attack.is_null()) {
    o << fmt::format("\nattack {} ({}) on samples [{}, {})\n", attack["kind"].get<std::string>(),
                     attack["position"].get<std::string>(),
                     attack["first_sample"].get<std::uint64_t>(),
                     attack["end_sample"].get<std::uint64_t>());
    if (attack.contains("zero")) {
      const auto z = *attacker_zero(s, d);
      o << fmt::format(
          "  along the invariant zero z = {:.6g}{:+.6g}i (|z| = {:.6g}: {}), input direction "
          "[{:.4g}]\n",
          z.real(), z.imag(), std::abs(z), std::abs(z) > 1.0 ? "grows with no output" : "decays",
          fmt::join(Attacker(s, d).zero_input_direction(), ", "));
    }
    if (attack.contains("stealthy")) {
      const StealthyPlan plan = plan_stealthy_attack(s, d);
      o << fmt::format(
          "  additive injection y + a_k against {}: per-sample alarm rate {:.4g}, residual "
          "budget ||S^-1/2 dr|| <= delta = {:.4g}\n"
          "  reachable bound per state (max |dx_i| over every admissible sequence, any sample "
          "from the attack start on; aims at {}):\n",
          plan.detector, plan.alarm_rate, plan.delta, sn[static_cast<std::size_t>(plan.target)]);
      for (Eigen::Index i = 0; i < plan.bound.size(); ++i) {
        o << fmt::format("    {:12} {:.6g}  at sample {}\n", sn[static_cast<std::size_t>(i)],
                         plan.bound(i), plan.bound_sample[static_cast<std::size_t>(i)]);
      }
    }
  }
  return o.str();
}

}  // namespace ncs
