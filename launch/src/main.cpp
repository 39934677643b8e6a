// The `ncs` command: design, sim, run, experiments, vcan.
#include <CLI/CLI.hpp>
#include <iostream>

#include "dbc_command.hpp"
#include "ncs/launch/commands.hpp"
#include "ncs/launch/experiments.hpp"
#include "ncs/launch/parallel_for.hpp"
#include "ncs/launch/sweep.hpp"
#include "ncs/launch/vcan.hpp"
#include "ncs/launch/version.hpp"
#include "report_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"ncs: networked-control and cyber-physical security testbed"};
  app.require_subcommand(1);
  app.set_version_flag("--version",
                       std::string("ncs ") + ncs::kVersion + " (" + ncs::kGitCommit + ")");

  ncs::DesignCommand design;
  auto* d =
      app.add_subcommand("design", "Model, structure, zeros, gains and thresholds of a scenario");
  d->add_option("scenario", design.scenario, "Scenario TOML file (default: built-in cart-pole)");
  d->add_flag("--json", design.json, "Print JSON, on one line, instead of text");
  const char* set_help =
      "Set a scenario key by its path, as if the file said so (VALUE in TOML; repeatable), "
      "e.g. links.sensor.impair.loss=0.1 or attack.scale=0.5";
  d->add_option("--set", design.set, set_help)->type_name("KEY=VALUE")->allow_extra_args(false);

  ncs::SimCommand sim;
  std::uint64_t seed = 0;
  auto* s = app.add_subcommand("sim", "Run a scenario in one process in virtual time");
  s->add_option("scenario", sim.scenario, "Scenario TOML file (default: built-in cart-pole)");
  auto* seed_opt = s->add_option("--seed", seed, "Random seed (default: the scenario's)");
  s->add_option("--out", sim.out_dir, "Run directory (default: runs/<scenario name>)");
  s->add_flag("--quiet,-q", sim.quiet, "Print nothing on success");
  ncs::SimSeedsCommand sim_seeds;
  auto* seeds_opt = s->add_option(
      "--seeds", sim_seeds.seeds,
      "Run this many seeds (from --seed, default 1) without output files; succeed when the "
      "[expect] claims hold on at least 95 % of them");
  sim_seeds.jobs = ncs::default_jobs();
  s->add_option("--jobs,-j", sim_seeds.jobs, "Threads for --seeds (default: every core)")
      ->capture_default_str();
  s->add_option("--set", sim.set, set_help)->type_name("KEY=VALUE")->allow_extra_args(false);
  s->add_flag("--force", sim.force, "Replace an earlier run in the run directory");
  s->add_flag("!--no-timeseries", sim.timeseries,
              "Write no timeseries.csv (the summary only; scoring is the same)");

  ncs::RunCommand run;
  auto* r =
      app.add_subcommand("run", "Run a scenario as separate processes over LCM, in real time");
  r->add_option("scenario", run.scenario, "Scenario TOML file (default: built-in cart-pole)");
  r->add_option("--out", run.out_dir, "Run directory (default: runs/<scenario name>)");
  r->add_option("--lcm-url", run.lcm_url, "LCM URL for every process (default: host-only udpm)");
  r->add_option("--bin-dir", run.bin_dir,
                "Directory of ncs-plant, ncs-estimator, ncs-controller (default: next to ncs)");
  r->add_flag("--quiet,-q", run.quiet, "Print nothing on success, no progress line");
  r->add_option("--set", run.set, set_help)->type_name("KEY=VALUE")->allow_extra_args(false);
  r->add_flag("--force", run.force, "Replace an earlier run in the run directory");
  r->add_flag("!--no-timeseries", run.timeseries,
              "Write no timeseries.csv (the summary only; scoring is the same)");
  r->add_option("--kill", run.kill, "Fault injection: SIGKILL PROCESS at SECONDS into the run")
      ->type_name("PROCESS@SECONDS");
  r->add_option("--speed", run.speed,
                "Plant seconds per wall second: delays and deadlines scale with it; the run "
                "stops if the machine cannot keep up (default 1: real time)")
      ->type_name("X");

  ncs::VcanCommand vcan;
  std::string vcan_action;
  auto* v = app.add_subcommand("vcan", "Create (up) or remove (down) virtual CAN interfaces");
  v->add_option("action", vcan_action, "up or down")
      ->required()
      ->check(CLI::IsMember({"up", "down"}));
  v->add_option("iface", vcan.ifaces, "Interfaces, e.g. vcan0 vcan1")->required();
  v->add_flag("--fd", vcan.fd, "CAN FD: MTU 72 (default: classic CAN, MTU 16)");

  ncs::ExperimentsCommand experiments;
  auto* x = app.add_subcommand(
      "experiments",
      "Run every attack scenario of a folder in virtual time and tabulate the results");
  x->add_option("dir", experiments.dir, "Folder of scenarios")->capture_default_str();
  x->add_option("--markdown", experiments.markdown, "Write the tables here (default: stdout)");
  x->add_flag("--quiet,-q", experiments.quiet, "No progress lines");
  x->add_option("--seeds", experiments.seeds,
                "Also run every scenario for seeds 1..N and tabulate how often its claims hold");
  x->add_option("--seed-dir", experiments.seed_dirs,
                "Further folders whose scenarios join the --seeds table (not the others)");
  x->add_option("--campaign-seeds", experiments.campaign_seeds,
                "Seeds of each scenario's campaign and of each sweep factor")
      ->capture_default_str()
      ->check(CLI::Range(std::uint64_t{2}, std::uint64_t{1000000}));
  x->add_option("--campaign-dir", experiments.campaign_dir,
                "Where the campaigns go (each replaced; `ncs report` draws them)")
      ->capture_default_str();
  experiments.jobs = ncs::default_jobs();
  x->add_option("--jobs,-j", experiments.jobs,
                "Threads for the scenarios, their sweeps and seeds (default: every core)")
      ->capture_default_str();

  ncs::SweepCommand sweep;
  auto* w = app.add_subcommand(
      "sweep",
      "Monte Carlo campaign: a grid of scenario keys crossed with seeds, in virtual time on "
      "every core; resumable; per-cell statistics with confidence intervals and ROC curves");
  w->add_option("scenario", sweep.scenario, "Scenario TOML file (default: built-in cart-pole)");
  w->add_option("--seeds", sweep.seeds, "Seeds per cell (required)");
  w->add_option("--first-seed", sweep.first_seed, "The first seed of every cell")
      ->capture_default_str();
  w->add_option("--set", sweep.set,
                "A key of the grid and its values, e.g. attack.scale=0.1,0.5,1 or "
                "'attack.bias=[0.01,0],[0.02,0]' (repeatable; cells are the cross product)")
      ->type_name("KEY=V1,V2,...")
      ->allow_extra_args(false);
  w->add_option("--out", sweep.out_dir, "Campaign directory (default: sweeps/<scenario name>)");
  sweep.jobs = ncs::default_jobs();
  w->add_option("--jobs,-j", sweep.jobs, "Threads (default: every core)")->capture_default_str();
  w->add_option("--shard", sweep.shard,
                "Run slice K of N (runs i with i mod N = K - 1); join with `ncs sweep merge`")
      ->type_name("K/N");
  w->add_flag("--quiet,-q", sweep.quiet, "No progress line and no table");
  w->add_flag("--slurm", sweep.slurm,
              "Submit as a Slurm array job (sbatch --wait), then merge the shards into --out; "
              "every node must see --out and ncs under the same paths");
  w->add_option("--slurm-tasks", sweep.slurm_tasks,
                "Array tasks (shards) for --slurm (default: min(runs, 32))");
  w->add_option("--sbatch", sweep.sbatch_args,
                "An argument for sbatch with --slurm (repeatable), e.g. --sbatch=--partition=long")
      ->allow_extra_args(false);
  ncs::SweepMergeCommand sweep_merge;
  auto* wm = w->add_subcommand("merge", "Join the shards of one campaign into one directory");
  wm->add_option("shards", sweep_merge.shard_dirs, "The shards' campaign directories")->required();
  wm->add_option("--out", sweep_merge.out_dir, "Directory of the joined campaign")->required();

  ncs::DbcCommand dbc;
  ncs::add_dbc_command(app, dbc);
  ncs::ReportCommand report;
  ncs::add_report_command(app, report);

  CLI11_PARSE(app, argc, argv);
  if (*seed_opt) sim.seed = seed;
  try {
    if (*d) return ncs::run_design(design, std::cout, std::cerr);
    if (*r) return ncs::run_run(run, std::cout, std::cerr);
    if (*x) return ncs::run_experiments(experiments, std::cout, std::cerr);
    if (*wm) return ncs::run_sweep_merge(sweep_merge, std::cout, std::cerr);
    if (*w) return ncs::run_sweep(sweep, std::cout, std::cerr);
    if (dbc.parsed()) return ncs::run_dbc(dbc, std::cout, std::cerr);
    if (report.parsed()) return ncs::run_report(report, std::cerr);
    if (*v) {
      vcan.up = vcan_action == "up";
      return ncs::run_vcan(vcan, std::cout, std::cerr);
    }
    if (*seeds_opt) {
      sim_seeds.scenario = sim.scenario;
      sim_seeds.set = sim.set;
      sim_seeds.first_seed = sim.seed.value_or(1);
      sim_seeds.quiet = sim.quiet;
      return ncs::run_sim_seeds(sim_seeds, std::cout, std::cerr);
    }
    return ncs::run_sim(sim, std::cout, std::cerr);
  } catch (const std::exception& e) {
    std::cerr << "ncs: " << e.what() << '\n';
    return ncs::kExitRuntimeError;
  }
}
