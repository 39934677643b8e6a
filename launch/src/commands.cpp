#include "ncs/launch/commands.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>

#include "ncs/core/sample_clock.hpp"
#include "ncs/core/slicot.hpp"
#include "ncs/launch/design_report.hpp"
#include "ncs/launch/run.hpp"
#include "ncs/launch/run_directory.hpp"
#include "ncs/launch/seed_sweep.hpp"
#include "ncs/launch/simulation.hpp"
#include "ncs/launch/vcan.hpp"
#include "ncs/launch/version.hpp"
#include "ncs/transport/run_clock.hpp"

namespace ncs {

namespace {

struct Prepared {
  std::string text;  ///< the scenario file as read (the default's text), before --set
  std::vector<ScenarioOverride> overrides;  ///< --set, applied to `scenario`
  Scenario scenario;
  SystemDesign design;
};

// An unstable nominal loop is worth running (to watch it diverge) but never by accident.
void warn_if_unstable(const SystemDesign& d, const char* command, std::ostream& err) {
  const auto unstable = unstable_closed_loop_eigenvalues(d);
  if (unstable.empty()) return;
  std::vector<std::string> text;
  for (const auto z : unstable)
    text.push_back(fmt::format("{:.6g}{:+.6g}i (|z| = {:.6g})", z.real(), z.imag(), std::abs(z)));
  fmt::print(err,
             "ncs {}: warning: the closed loop is unstable: eigenvalue{} on or outside the unit "
             "circle: {}\n",
             command, unstable.size() > 1 ? "s" : "", fmt::join(text, ", "));
}

// Loads and designs; a refusal is printed as "ncs <command>: ..." and gives nothing, so no
// command starts on input it would reject.
std::optional<Prepared> prepare(const std::string& path, const std::vector<std::string>& set,
                                const char* command, std::ostream& err) {
  try {
    Prepared p;
    for (const auto& text : set) p.overrides.push_back(parse_override(text));
    p.text = path.empty() ? default_scenario_text() : read_scenario_text(path);
    p.scenario = path.empty() ? default_scenario(p.overrides)
                              : load_scenario_string(p.text, path, p.overrides);
    p.design = design_system(p.scenario);
    warn_if_unstable(p.design, command, err);
    return p;
  } catch (const ScenarioError& e) {
    fmt::print(err, "ncs {}: {}\n", command, e.what());
  } catch (const DesignError& e) {
    fmt::print(err, "ncs {}: design refused: {}\n", command, e.what());
  } catch (const NumericalError& e) {
    fmt::print(err, "ncs {}: numerical failure: {}\n", command, e.what());
  }
  return std::nullopt;
}

// The summary.json keys both modes share, then the mode's own; written in one place.
nlohmann::json summary_json(const Scenario& s, const std::vector<std::string>& set,
                            std::uint64_t seed, const char* mode, const RunEvaluator::Result& score,
                            const nlohmann::json& links, const nlohmann::json& end_to_end,
                            const nlohmann::json& counters) {
  nlohmann::json j = RunEvaluator::to_json(score);
  j["scenario"] = s.name;
  j["source"] = s.source;
  j["overrides"] = set;
  j["seed"] = seed;
  j["mode"] = mode;
  j["duration_s"] = s.duration_s;
  j["Ts"] = s.plant.Ts;
  j["thresholds"] = detector_thresholds(s);
  j["links"] = links;
  j["end_to_end_latency_us"] = end_to_end;
  j["counters"] = counters;
  j["version"] = kVersion;
  j["git_commit"] = kGitCommit;
  if (s.attack) {
    const auto& a = *s.attack;
    j["attack"] = {{"kind", a.kind},
                   {"position", to_string(a.position)},
                   {"start_s", a.start_s},
                   {"duration_s", a.duration_s},
                   {"impact", j["impact"]}};
    j.erase("impact");
  }
  return j;
}

// summary.json last: once it is closed, the directory is renamed into place.
void write_summary(RunDirectory& dir, const nlohmann::json& summary) {
  const auto file = dir.create("summary.json");
  file->write(summary.dump(2));
  file->write("\n");
  file->close();
}

// The run directory of a command: --out, else runs/<scenario name> (the name is one path
// component, which the scenario reader checked).
std::string run_directory_path(const std::string& out_dir, const Scenario& s) {
  return out_dir.empty() ? "runs/" + s.name : out_dir;
}

void print_score(std::ostream& out, const Scenario& s, const RunEvaluator::Result& r,
                 const std::string& dir, bool timeseries, const std::string& extra_files = "") {
  fmt::print(out, "{}: {} samples, {}, cost {:.6g}\n", s.name, r.samples,
             r.stable ? "stable" : "UNSTABLE (" + r.unstable_reason + ")", r.cost);
  fmt::print(out, "  rms estimation error [{:.4g}]\n", fmt::join(r.rms_estimation_error, ", "));
  if (r.estimate_diverged)
    fmt::print(out, "  ESTIMATE DIVERGED ({})\n", r.estimate_diverged_reason);
  if (r.attacked) {
    fmt::print(out,
               "  attack {} ({}) from {:g} s: max state deviation [{:.4g}], max estimation bias "
               "[{:.4g}]\n",
               s.attack->kind, s.attack->position, s.attack->start_s,
               fmt::join(r.max_state_deviation, ", "), fmt::join(r.max_estimation_bias, ", "));
  }
  for (const auto& d : r.detectors) {
    fmt::print(out, "  {:11} false alarms {} / {} (rate {:.4g}, alpha {:g})", d.name, d.alarms,
               d.monitored, d.false_alarm_rate, s.monitor.alpha);
    if (r.attacked) {
      const auto& v = d.verdict;
      fmt::print(out, "; {} ({} alarms in {} counted samples of the window, {:.3g} expected, ",
                 v.detected ? fmt::format("detected after {:.3f} s", *d.detection_delay_s)
                            : std::string("attack not detected"),
                 v.counted_alarms, v.counted_samples, v.expected_alarms);
      if (d.null_model.usable) {
        fmt::print(out, "p = {:.3g} at {:g} %)", v.p_value, 100.0 * v.confidence);
      } else {
        fmt::print(out, "{})", d.null_model.description);
      }
    }
    fmt::print(out, "\n");
  }
  if (r.passed()) {
    fmt::print(out, "  expectations: passed\n");
  } else {
    for (const auto& f : r.failures) fmt::print(out, "  expectation FAILED: {}\n", f);
  }
  if (dir.empty()) return;
  if (timeseries) {
    fmt::print(out, "  wrote {}/summary.json{} and {}/timeseries.csv\n", dir, extra_files, dir);
  } else {
    fmt::print(out, "  wrote {}/summary.json{} (no time series)\n", dir, extra_files);
  }
}

}  // namespace

int run_design(const DesignCommand& cmd, std::ostream& out, std::ostream& err) {
  const auto p = prepare(cmd.scenario, cmd.set, "design", err);
  if (!p) return kExitBadInput;
  if (cmd.json) {
    // One line: indented, a 50-state design was 939 KB, and its writing and reading cost
    // more than a tenth of `ncs design --json` (pipe it to `python3 -m json.tool` to read).
    out << design_to_json(p->scenario, p->design) << '\n';
  } else {
    out << design_to_text(p->scenario, p->design);
  }
  return unstable_closed_loop_eigenvalues(p->design).empty() ? kExitOk : kExitUnstableDesign;
}

int run_sim(const SimCommand& cmd, std::ostream& out, std::ostream& err) {
  const auto p = prepare(cmd.scenario, cmd.set, "sim", err);
  if (!p) return kExitBadInput;
  const Scenario& s = p->scenario;
  const SystemDesign& d = p->design;
  const std::uint64_t seed = cmd.seed.value_or(s.seed);
  try {
    RunDirectory dir(run_directory_path(cmd.out_dir, s), cmd.force);
    const auto csv = cmd.timeseries ? dir.create("timeseries.csv") : nullptr;
    SimulationOptions opt;
    opt.seed = seed;
    opt.timeseries_csv = csv ? &csv->stream() : nullptr;
    const SimulationResult r = simulate(s, d, opt);
    if (csv) csv->close();

    nlohmann::json summary = summary_json(s, cmd.set, seed, "sim", r.score, r.links,
                                          r.end_to_end_latency_us, r.counters);
    summary["wall_time_s"] = r.wall_time_s;
    write_summary(dir, summary);
    dir.commit();
    if (!cmd.quiet) print_score(out, s, r.score, dir.path(), cmd.timeseries);
    return r.score.passed() ? kExitOk : kExitExpectationFailed;
  } catch (const RunDirectoryError& e) {
    fmt::print(err, "ncs sim: {}\n", e.what());
    return e.refusal() ? kExitBadInput : kExitRuntimeError;
  } catch (const std::exception& e) {
    fmt::print(err, "ncs sim: {}\n", e.what());
    return kExitRuntimeError;
  }
}

int run_sim_seeds(const SimSeedsCommand& cmd, std::ostream& out, std::ostream& err) {
  if (cmd.seeds == 0) {
    fmt::print(err, "ncs sim: --seeds must be at least 1\n");
    return kExitBadInput;
  }
  const auto p = prepare(cmd.scenario, cmd.set, "sim", err);
  if (!p) return kExitBadInput;
  try {
    const SeedSweep sweep =
        sweep_seeds(p->scenario, cmd.first_seed, cmd.seeds, std::max(1u, cmd.jobs));
    if (!cmd.quiet || !sweep.holds()) fmt::print(out, "{}\n", describe(sweep));
    return sweep.holds() ? kExitOk : kExitExpectationFailed;
  } catch (const std::exception& e) {
    fmt::print(err, "ncs sim: {}\n", e.what());
    return kExitRuntimeError;
  }
}

int run_run(const RunCommand& cmd, std::ostream& out, std::ostream& err) {
  const auto p = prepare(cmd.scenario, cmd.set, "run", err);
  if (!p) return kExitBadInput;
  const Scenario& s = p->scenario;
  const SystemDesign& d = p->design;
  namespace fs = std::filesystem;
  RunOptions opt;
  // --kill times inside the run, checked before anything starts.
  for (const auto& k : cmd.kill) {
    const auto at = k.find('@');
    const std::string name = k.substr(0, at);
    char* end = nullptr;
    errno = 0;
    const double t = at == std::string::npos ? -1.0 : std::strtod(k.c_str() + at + 1, &end);
    const bool number_ok = at != std::string::npos && end != nullptr && end != k.c_str() + at + 1 &&
                           *end == '\0' && errno == 0 && std::isfinite(t);
    if (!(name == "plant" || name == "estimator" || name == "controller" ||
          (name == "attacker" && s.attack)) ||
        !number_ok || !(t >= 0.0 && t < s.duration_s)) {
      fmt::print(err,
                 "ncs run: --kill wants PROCESS@SECONDS (plant, estimator, controller or, with "
                 "an [attack], attacker; 0 <= SECONDS < duration_s = {:g}), got '{}'\n",
                 s.duration_s, k);
      return kExitBadInput;
    }
    opt.kill_at.emplace_back(name, t);
  }
  if (const auto problem = transport::run_speed_problem(cmd.speed, period_ns_of(s.plant.Ts));
      !problem.empty()) {
    fmt::print(err, "ncs run: --speed: {}\n", problem);
    return kExitBadInput;
  }
  opt.speed = cmd.speed;
  try {
    // The run directory first: a refusal (an earlier run, another writer, a symbolic
    // link) comes before anything starts.
    RunDirectory run_dir(run_directory_path(cmd.out_dir, s), cmd.force);
    const std::string dir = run_dir.incomplete_path();
    // Before any LCM instance, thread or child: the children inherit the namespace.
    const NetworkIsolation isolation = isolate_network();
    fmt::print(err, "ncs run: network isolation: {}\n", describe(isolation));
    // CAN links need their virtual buses inside that namespace (vcan_up leaves one that
    // is already up alone); FD if any link on the bus is FD.
    std::map<std::string, bool> buses;
    for (const LinkConfig* link : {&s.links.sensor, &s.links.estimate, &s.links.actuation})
      if (link->transport == "can") buses[link->can.iface] = buses[link->can.iface] || link->can.fd;
    for (const auto& [iface, fd] : buses) vcan_up(iface, fd);

    // The scenario as it runs: with --set applied, that is the copy the children read.
    const std::string scenario_copy = (fs::path(dir) / "scenario.toml").string();
    // The text the scenario and its design came from: the children must read the same
    // (design_codec.hpp ties the design handed to them to it).
    {
      opt.scenario_text =
          p->overrides.empty() ? p->text : apply_overrides(p->text, s.source, p->overrides);
      const auto copy = run_dir.create("scenario.toml");
      copy->write(opt.scenario_text);
      copy->close();
    }

    const auto csv = cmd.timeseries ? run_dir.create("timeseries.csv") : nullptr;
    // The children read the launcher's own copy (or the default), by absolute path.
    opt.scenario_path = cmd.scenario.empty() || !cmd.set.empty()
                            ? scenario_copy
                            : fs::absolute(cmd.scenario).string();
    opt.bin_dir = cmd.bin_dir;
    opt.lcm_url = cmd.lcm_url;
    opt.event_log = dir + "/events.lcmlog";
    opt.run_dir = dir;
    opt.timeseries_csv = csv ? &csv->stream() : nullptr;
    opt.progress = !cmd.quiet;
    opt.progress_in_place = &err == &std::cerr && ::isatty(STDERR_FILENO) == 1;
    RunResult r = run_processes(s, d, opt, err);
    if (!r.started) {
      // Left incomplete: the directory says so, and keeps what was heard.
      fmt::print(err, "ncs run: the run did not start; nothing scored{}\n",
                 r.events_logged > 0 ? " (what was seen is in " + dir + "/events.lcmlog)" : "");
      return kExitRuntimeError;
    }
    if (csv) csv->close();

    nlohmann::json summary = summary_json(s, cmd.set, s.seed, "run", r.score, r.links,
                                          r.end_to_end_latency_us, r.counters);
    summary["deadline_misses"] = r.deadline_misses;
    summary["speed"] = cmd.speed;
    summary["processes"] = r.processes;
    summary["network_isolation"] = describe(isolation);
    summary["events_logged"] = r.events_logged;
    summary["control_plane"] = r.control_plane;
    summary["errors"] = r.errors;
    summary["wall_time_s"] = r.wall_time_s;
    write_summary(run_dir, summary);
    run_dir.commit();
    if (!cmd.quiet)
      print_score(out, s, r.score, run_dir.path(), cmd.timeseries,
                  ", " + run_dir.path() + "/events.lcmlog");
    if (!r.errors.empty()) {
      fmt::print(err, "ncs run: FAILED ({}): {}\n",
                 r.errors.size() == 1 ? "1 error" : fmt::format("{} errors", r.errors.size()),
                 fmt::join(r.errors, "; "));
      return kExitRuntimeError;
    }
    return r.score.passed() ? kExitOk : kExitExpectationFailed;
  } catch (const RunDirectoryError& e) {
    fmt::print(err, "ncs run: {}\n", e.what());
    return e.refusal() ? kExitBadInput : kExitRuntimeError;
  } catch (const std::exception& e) {
    fmt::print(err, "ncs run: {}\n", e.what());
    return kExitRuntimeError;
  }
}

}  // namespace ncs
