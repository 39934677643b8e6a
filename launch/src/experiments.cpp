#include "ncs/launch/experiments.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ncs/attacker/stealthy_plan.hpp"
#include "ncs/controller/state_feedback.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/estimator/calibration.hpp"
#include "ncs/estimator/detectors.hpp"
#include "ncs/launch/commands.hpp"
#include "ncs/launch/seed_sweep.hpp"
#include "ncs/launch/simulation.hpp"

namespace ncs {

namespace {

// The estimation results (Sinopoli's critical rate) have their own generated page.
std::string estimation_results_pointer() {
  return "\n## Estimation over a lossy link\n\n"
         "Sinopoli's critical arrival rate, measured through `ncs sim` beside the paper's "
         "bounds: [estimation.md](estimation.md).\n";
}

namespace fs = std::filesystem;

// Watermark cost runs are this many times the scenario's duration: the measured increase
// is a difference of two noisy averages and needs the samples.
constexpr double kCostRunLengthFactor = 20.0;

std::string vec_text(const Vector& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) out += fmt::format("{}{:.3g}", i ? ", " : "", v(i));
  return out + "]";
}

std::string delay_text(const RunEvaluator::Result::DetectorResult& d) {
  return d.detection_delay_s ? fmt::format("{:.3g} s", *d.detection_delay_s) : "—";
}

// The verdict cell: yes / no with the sequential p-value, or why there is none.
std::string verdict_text(const RunEvaluator::Result::DetectorResult& d) {
  if (!d.null_model.usable) return "no (no null model)";
  return fmt::format("{} (p = {:.2g})", d.verdict.detected ? "yes" : "no", d.verdict.p_value);
}

// Alarms counted by the verdict / samples counted, with the stride when not every sample.
std::string counted_text(const RunEvaluator::Result::DetectorResult& d) {
  const auto& v = d.verdict;
  if (d.null_model.stride == 1) return fmt::format("{} / {}", v.counted_alarms, v.counted_samples);
  return fmt::format("{} / {} (every {}th)", v.counted_alarms, v.counted_samples,
                     d.null_model.stride);
}

std::vector<fs::path> scenario_files(const std::string& dir, std::ostream& err) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  if (ec) {
    fmt::print(err, "ncs experiments: cannot read {}: {}\n", dir, ec.message());
    return {};
  }
  if (files.empty()) fmt::print(err, "ncs experiments: no *.toml scenarios in {}\n", dir);
  std::sort(files.begin(), files.end());
  return files;
}

struct Row {
  std::string file, name;
  Scenario scenario;
  RunEvaluator::Result score;
};

RunEvaluator::Result simulate_once(const Scenario& s) {
  const SystemDesign d = design_system(s);
  SimulationOptions opt;
  opt.seed = s.seed;
  return simulate(s, d, opt).score;
}

// Seeds for the bound section's means: enough for a 95 % interval of a few per cent.
constexpr std::uint64_t kBoundSeeds = 20;

// The attacks tuned against a known detector, beside the papers: Mo & Sinopoli's reachable
// bound for `stealthy` (measured / bound over seeds), and Murguia & Ruths' impact ratio
// √(b/τ) for each pair of scenarios NAME_chi2 / NAME_cusum of the same kind.
std::string tuned_attack_section(const std::vector<Row>& rows) {
  struct Tuned {
    std::string name, kind, detector;
    Eigen::Index state = 0;  // the state the attack aims at
    double measured = 0.0, bound = std::nan("");
  };
  std::vector<Tuned> tuned;
  std::ostringstream bounds;
  for (const auto& row : rows) {
    const Scenario& s = row.scenario;
    if (!s.attack || (s.attack->kind != "stealthy" && s.attack->kind != "takeover")) continue;
    Tuned t;
    t.name = s.name;
    t.kind = s.attack->kind;
    t.detector = s.attack->knows.detector;
    if (s.attack->kind == "takeover") {
      s.attack->direction.cwiseAbs().maxCoeff(&t.state);
      t.measured = row.score.max_state_deviation(t.state);
      tuned.push_back(t);
      continue;
    }
    const SystemDesign d = design_system(s);
    const StealthyPlan plan = plan_stealthy_attack(s, d);
    t.state = plan.target;
    t.bound = plan.bound(t.state);
    // measured / bound over seeds: mean and its normal 95 % interval.
    double sum = 0.0, sum2 = 0.0;
    for (std::uint64_t seed = 1; seed <= kBoundSeeds; ++seed) {
      SimulationOptions opt;
      opt.seed = seed;
      const double r = simulate(s, d, opt).score.max_state_deviation(t.state) / t.bound;
      sum += r;
      sum2 += r * r;
    }
    const double n = static_cast<double>(kBoundSeeds), mean = sum / n;
    const double half = 1.96 * std::sqrt(std::max(0.0, sum2 / n - mean * mean) / (n - 1.0));
    t.measured = row.score.max_state_deviation(t.state);
    bounds << fmt::format("| {} | {} | {:g} | {:.4g} | {} | {:.4g} | {:.4g} | {:.3f} ± {:.3f} |\n",
                          s.name, plan.detector, plan.alarm_rate, plan.delta,
                          s.model->state_names()[static_cast<std::size_t>(t.state)], t.bound,
                          t.measured, mean, half);
    tuned.push_back(t);
  }
  if (tuned.empty()) return "";
  std::ostringstream md;
  md << "\n## Attacks tuned against a known detector, beside the papers\n\n";
  if (!bounds.str().empty()) {
    md << "Mo & Sinopoli (2010): an attacker adding a_k to the measurements with the "
          "residual's deviation inside the detector's budget can move each state only within a "
          "reachable set. `stealthy` keeps ‖S^{-1/2} Δr_k‖ = δ every sample (δ from the alarm "
          "rate it accepts) and the bound is exact: the largest |Δx_i| any such sequence "
          "reaches (docs/design.md, the stealthy plan). Measured: the largest deviation of the "
          "target state from the set-point, from the attack start on, in this table's run; "
          "measured / bound is the mean over seeds 1 to "
       << kBoundSeeds
       << " with its normal 95 % interval. The bound is noise-free and the measured "
          "deviation is not, so the ratio sits near or above 1 (the noise adds to the "
          "planned deviation).\n\n"
       << "| scenario | detector | alarm rate | δ | target | reachable bound | measured | "
          "measured / bound (20 seeds) |\n"
       << "|---|---|---|---|---|---|---|---|\n"
       << bounds.str();
  }
  // Pairs: the same name with _chi2 and _cusum.
  std::ostringstream pairs;
  for (const auto& a : tuned) {
    if (a.detector != "chi2" || a.name.size() < 5 || a.name.substr(a.name.size() - 5) != "_chi2")
      continue;
    const std::string stem = a.name.substr(0, a.name.size() - 5);
    for (const auto& b : tuned) {
      if (b.name != stem + "_cusum" || b.kind != a.kind || b.state != a.state) continue;
      const auto it =
          std::find_if(rows.begin(), rows.end(), [&](const Row& r) { return r.name == b.name; });
      const Scenario& s = it->scenario;
      const int p = s.model->p();
      const double tau = chi_square_threshold(p, s.monitor.alpha);
      const double bias = CusumDetector(p, s.monitor.alpha, s.monitor.cusum_bias).bias();
      const std::string bounds_ratio =
          std::isfinite(a.bound) ? fmt::format("{:.3f}", b.bound / a.bound) : "—";
      pairs << fmt::format("| {} / {} | {} | {:.3f} | {:.3f} | {} |\n", a.name, b.name, a.kind,
                           std::sqrt(bias / tau), b.measured / a.measured, bounds_ratio);
    }
  }
  if (!pairs.str().empty()) {
    md << "\nMurguia & Ruths (2019): an attacker that keeps a χ² detector silent sustains "
          "residuals of size √τ, one that keeps a CUSUM silent (once its sum is spent) only "
          "√b, so the reachable sets scale by √(b/τ). That attacker sees the noise: `takeover` "
          "is it. `stealthy` does not: at equal alarm rates its budgets δ differ by the ratio "
          "in the last column (its bounds scale with δ). Measured: the attacked state's "
          "largest deviation, CUSUM-tuned over χ²-tuned, in the runs of the table above.\n\n"
       << "| pair | attack | √(b/τ) | measured ratio | bound ratio |\n"
       << "|---|---|---|---|---|\n"
       << pairs.str();
  }
  return md.str();
}

}  // namespace

int run_experiments(const ExperimentsCommand& cmd, std::ostream& out, std::ostream& err) {
  const std::vector<fs::path> files = scenario_files(cmd.dir, err);
  if (files.empty()) return kExitBadInput;

  std::vector<Row> rows;
  std::ostringstream sweeps, costs;
  bool all_passed = true;
  for (const auto& f : files) {
    Row row;
    row.file = f.filename().string();
    try {
      row.scenario = load_scenario_file(f.string());
    } catch (const std::exception& e) {
      fmt::print(err, "ncs experiments: {}\n", e.what());
      return kExitBadInput;
    }
    const Scenario& s = row.scenario;
    row.name = s.name;
    if (!cmd.quiet) fmt::print(err, "ncs experiments: {}\n", row.file);
    row.score = simulate_once(s);
    all_passed = all_passed && row.score.passed();

    if (s.attack && !s.attack->sweep.empty()) {
      for (const double factor : s.attack->sweep) {
        Scenario scaled = s;
        scaled.attack = s.attack->scaled(factor);
        const auto r = simulate_once(scaled);
        sweeps << fmt::format("| {} | {:g} |", s.name, factor);
        sweeps << " ";
        for (const auto& d : r.detectors)
          sweeps << fmt::format("{}: {} ({}); ", d.name, delay_text(d), counted_text(d));
        sweeps << "|";
        sweeps << fmt::format(" {} |\n", vec_text(r.max_estimation_bias));
      }
    }
    if (s.controller.watermark_sigma > 0.0) {
      // The price of the watermark: the same loop without attack, with and without it,
      // same seed (so the same noise), against the LQG prediction.
      Scenario with = s;
      with.attack.reset();
      with.expect = ExpectConfig{};
      with.duration_s = s.duration_s * kCostRunLengthFactor;
      Scenario without = with;
      without.controller.watermark_sigma = 0.0;
      const double measured = simulate_once(with).cost - simulate_once(without).cost;
      const double theory =
          watermark_cost_increase(design_system(with), with.controller.Q, with.controller.R,
                                  with.controller.watermark_sigma);
      costs << fmt::format("| {} | {:g} | {:g} s | {:.4g} | {:.4g} | {:+.1f} % |\n", s.name,
                           s.controller.watermark_sigma, with.duration_s, measured, theory,
                           100.0 * (measured - theory) / theory);
    }
    rows.push_back(std::move(row));
  }

  std::ostringstream md;
  md << "# Attack and detection results\n\n"
     << "Generated by `ncs experiments " << cmd.dir << "` from the scenarios in that folder, "
     << "each run in virtual time (`ncs sim`) with its own seed; nothing here is typed by "
     << "hand. A test (label `experiment`) regenerates this file and fails when it differs.\n\n"
     << "A detector has detected an attack when its alarms inside the attack window are more "
        "than its false-alarm model explains at 99 % confidence: a one-sided binomial test of "
        "the window's alarms at the detector's calibrated per-sample rate α that looks at every "
        "prefix of the window, with the exact p-value of that sequential test (so chance "
        "passes it with probability at most 1 %, however long the window). The windowed "
        "detectors (window_chi2, watermark), whose alarms cluster, are counted at every W-th "
        "sample, where their windows share no sample and their alarms are independent; chi2 "
        "alarms are independent at every sample and cusum and mewma restart after each alarm "
        "(a renewal process at rate α; mewma is tested at a stricter level because its alarms "
        "right after a restart are likelier than α). Fixed-limit detectors (arrival, sequence) are "
        "tested "
        "against the 99.5 % upper bound of their own rate before the attack, auth against "
        "zero. The delay is from the attack start to the alarm with which the window's prefix "
        "first rejected the null. False alarms are counted outside the window. "
     << "For runs without an attack the false alarms are those of the whole run. "
     << "Impact is the largest deviation from the set-point of each state, and the largest "
     << "estimation error, from the attack start on (model units: cm for the tanks; m, m/s, "
     << "rad, rad/s for the cart-pole). This table is one run per scenario, with its own seed; "
     << "the section \"Claims over seeds\" gives how often each scenario's claims hold.\n\n";
  md << "## Attack × detector\n\n"
     << "| scenario | attack | detector | detected (99 %) | delay | alarms counted in window | "
        "expected without attack | false alarms before the attack | max state deviation | max "
        "estimation error | expectations |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& row : rows) {
    const Scenario& s = row.scenario;
    const auto& r = row.score;
    const std::string verdict =
        r.passed() ? "passed" : fmt::format("FAILED: {}", fmt::join(r.failures, "; "));
    const std::string attack =
        s.attack ? fmt::format("{} ({})", s.attack->kind, s.attack->position) : "none";
    for (const auto& d : r.detectors) {
      md << fmt::format(
          "| {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} | {} |\n", s.name, attack, d.name,
          s.attack ? verdict_text(d) : "—", delay_text(d), s.attack ? counted_text(d) : "—",
          s.attack && d.null_model.usable ? fmt::format("{:.3g}", d.verdict.expected_alarms) : "—",
          s.attack ? d.pre_attack_alarms : d.alarms,
          s.attack ? d.pre_attack_monitored : d.monitored,
          s.attack ? vec_text(r.max_state_deviation) : "—",
          s.attack ? vec_text(r.max_estimation_bias) : "—", verdict);
    }
  }
  if (!sweeps.str().empty()) {
    md << "\n## Sweeps: detection delay against the attack's size\n\n"
       << "Each row reruns the scenario with the attack's size scaled by the factor: the bias, "
          "the ramp's slope, the zero-dynamics magnitude, or the covert attacker's model error. "
          "\"—\": not detected at 99 % (the verdict of the table above).\n\n"
       << "| scenario | factor | per detector: delay (alarms / samples counted in the window) | "
          "max estimation error |\n"
       << "|---|---|---|---|\n"
       << sweeps.str();
  }
  if (!costs.str().empty()) {
    md << "\n## The control cost of the watermark\n\n"
       << "Per-sample cost E[ΔxᵀQΔx + ΔuᵀRΔu] with the watermark minus without it, measured "
          "over one long run each with the same seed, against the LQG prediction "
          "tr(QX) + tr(RKXKᵀ) + σ² tr(R) with X = (A−BK) X (A−BK)ᵀ + σ² BBᵀ.\n\n"
       << "| scenario | σ | run length | measured increase | LQG prediction | difference |\n"
       << "|---|---|---|---|---|---|\n"
       << costs.str();
  }

  md << tuned_attack_section(rows);
  // Before the seed section, which check_results.cmake compares only for being there.
  md << estimation_results_pointer();
  if (cmd.seeds > 0) {
    std::vector<fs::path> seed_files = files;
    for (const auto& dir : cmd.seed_dirs) {
      const auto more = scenario_files(dir, err);
      if (more.empty()) return kExitBadInput;
      seed_files.insert(seed_files.end(), more.begin(), more.end());
    }
    md << "\n"
       << kSeedSectionHeading << "\n\n"
       << fmt::format(
              "Generated by `ncs experiments {} --seeds {}{}`: every scenario run for seeds 1 "
              "to {} in virtual time; a seed passes when every claim of the scenario's [expect] "
              "block holds. A scenario's claims hold when they pass on at least {:g} % of the "
              "seeds. The interval is the Wilson 95 % score interval of the pass share. "
              "(`ncs sim SCENARIO --seeds N` gives one scenario's line; the `experiment` test "
              "label runs 20 seeds of each.)\n\n",
              cmd.dir, cmd.seeds,
              [&] {
                std::string extra;
                for (const auto& d : cmd.seed_dirs) extra += " --seed-dir " + d;
                return extra;
              }(),
              cmd.seeds, 100.0 * kRequiredPassShare)
       << "| scenario | file | passed | Wilson 95 % | holds | first failure |\n"
       << "|---|---|---|---|---|---|\n";
    for (const auto& f : seed_files) {
      Scenario s;
      try {
        s = load_scenario_file(f.string());
      } catch (const std::exception& e) {
        fmt::print(err, "ncs experiments: {}\n", e.what());
        return kExitBadInput;
      }
      if (!cmd.quiet) fmt::print(err, "ncs experiments: {} seeds of {}\n", cmd.seeds, f.string());
      const SeedSweep sweep = sweep_seeds(s, 1, cmd.seeds, std::max(1u, cmd.jobs));
      all_passed = all_passed && sweep.holds();
      const std::string first = sweep.failures.empty()
                                    ? "—"
                                    : fmt::format("seed {}: {}", sweep.failures.front().first,
                                                  sweep.failures.front().second.front());
      md << fmt::format("| {} | {} | {} / {} | [{:.3f}, {:.3f}] | {} | {} |\n", s.name, f.string(),
                        sweep.passed, sweep.seeds, sweep.wilson.first, sweep.wilson.second,
                        sweep.holds() ? "yes" : "NO", first);
    }
  }

  if (cmd.markdown.empty()) {
    out << md.str();
  } else {
    std::ofstream file(cmd.markdown, std::ios::binary);
    file << md.str();
    if (!file) {
      fmt::print(err, "ncs experiments: cannot write {}\n", cmd.markdown);
      return kExitRuntimeError;
    }
    if (!cmd.quiet) fmt::print(out, "ncs experiments: wrote {}\n", cmd.markdown);
  }
  return all_passed ? kExitOk : kExitExpectationFailed;
}

}  // namespace ncs
