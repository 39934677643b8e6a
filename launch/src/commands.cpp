#include "ncs/launch/commands.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>

#include <filesystem>
#include <fstream>
#include <optional>

#include "ncs/core/slicot.hpp"
#include "ncs/launch/design_report.hpp"
#include "ncs/launch/simulation.hpp"

namespace ncs {

namespace {

struct Prepared {
  Scenario scenario;
  SystemDesign design;
};

// Loads and designs; a refusal is printed as "ncs <command>: ..." and gives nothing, so no
// command starts on input it would reject.
std::optional<Prepared> prepare(const std::string& path, const char* command, std::ostream& err) {
  try {
    Prepared p;
    p.scenario = path.empty() ? default_scenario() : load_scenario_file(path);
    p.design = design_system(p.scenario);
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

void print_score(std::ostream& out, const Scenario& s, const RunEvaluator::Result& r,
                 const std::string& dir) {
  fmt::print(out, "{}: {} samples, {}, cost {:.6g}\n", s.name, r.samples,
             r.stable ? "stable" : "UNSTABLE (" + r.unstable_reason + ")", r.cost);
  fmt::print(out, "  rms estimation error [{:.4g}]\n", fmt::join(r.rms_estimation_error, ", "));
  for (const auto& d : r.detectors) {
    fmt::print(out, "  {:6} false alarms {} / {} (rate {:.4g}, alpha {:g})\n", d.name, d.alarms,
               d.monitored, d.false_alarm_rate, s.monitor.alpha);
  }
  if (r.passed()) {
    fmt::print(out, "  expectations: passed\n");
  } else {
    for (const auto& f : r.failures) fmt::print(out, "  expectation FAILED: {}\n", f);
  }
  if (!dir.empty()) fmt::print(out, "  wrote {}/summary.json and {}/timeseries.csv\n", dir, dir);
}

}  // namespace

int run_design(const DesignCommand& cmd, std::ostream& out, std::ostream& err) {
  const auto p = prepare(cmd.scenario, "design", err);
  if (!p) return kExitBadInput;
  if (cmd.json) {
    out << design_to_json(p->scenario, p->design).dump(2) << '\n';
  } else {
    out << design_to_text(p->scenario, p->design);
  }
  return kExitOk;
}

int run_sim(const SimCommand& cmd, std::ostream& out, std::ostream& err) {
  const auto p = prepare(cmd.scenario, "sim", err);
  if (!p) return kExitBadInput;
  const Scenario& s = p->scenario;
  const SystemDesign& d = p->design;
  const std::uint64_t seed = cmd.seed.value_or(s.seed);
  const std::string dir = cmd.out_dir.empty() ? "runs/" + s.name : cmd.out_dir;
  try {
    std::filesystem::create_directories(dir);
    std::ofstream csv(dir + "/timeseries.csv", std::ios::binary);
    if (!csv) throw std::runtime_error("cannot write " + dir + "/timeseries.csv");
    SimulationOptions opt;
    opt.seed = seed;
    opt.timeseries_csv = &csv;
    const SimulationResult r = simulate(s, d, opt);
    csv.close();
    if (!csv) throw std::runtime_error("writing " + dir + "/timeseries.csv failed");

    nlohmann::json summary = RunEvaluator::to_json(r.score);
    summary["scenario"] = s.name;
    summary["source"] = s.source;
    summary["seed"] = seed;
    summary["mode"] = "sim";
    summary["duration_s"] = s.duration_s;
    summary["Ts"] = s.plant.Ts;
    summary["thresholds"] = detector_thresholds(s);
    summary["links"] = r.links;
    summary["end_to_end_latency_us"] = r.end_to_end_latency_us;
    summary["counters"] = counters_json(r);
    summary["wall_time_s"] = r.wall_time_s;
    std::ofstream js(dir + "/summary.json", std::ios::binary);
    js << summary.dump(2) << '\n';
    if (!js) throw std::runtime_error("writing " + dir + "/summary.json failed");
    if (!cmd.quiet) print_score(out, s, r.score, dir);
    return r.score.passed() ? kExitOk : kExitExpectationFailed;
  } catch (const std::exception& e) {
    fmt::print(err, "ncs sim: {}\n", e.what());
    return kExitRuntimeError;
  }
}

}  // namespace ncs
