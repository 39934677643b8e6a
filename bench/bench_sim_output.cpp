// What `ncs sim` costs as a whole process against its own loop, in one run: the loop
// in-process with no output (what bench_sim measures), then `ncs sim` as a child process
// writing timeseries.csv, and `ncs sim --no-timeseries`, alternating, on the default
// cart-pole stretched to --duration. Prints median samples/s of each and the two ratios
// against the loop (goals: ≥ 0.6 with the CSV, ≥ 0.9 without). Not a pass/fail test.
#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "ncs/launch/simulation.hpp"

namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Runs argv to completion; its wall time [s]. Throws unless it exits 0.
double run_process(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) throw std::runtime_error("waitpid failed");
  const double wall = seconds_since(t0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(fmt::format("{} did not exit 0 (status {})", argv[0], status));
  return wall;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ncs sim as a whole process against its own loop"};
  double duration_s = 1000.0;
  int repeats = 5;
  std::string ncs_path = (fs::read_symlink("/proc/self/exe").parent_path() / "ncs").string();
  app.add_option("--duration", duration_s, "Simulated seconds per run (Ts = 0.01 s)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "Rounds of the three measurements")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--ncs", ncs_path, "The ncs executable")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const fs::path dir = fs::temp_directory_path() / fmt::format("ncs-bench-output-{}", ::getpid());
  fs::create_directories(dir);
  const std::string text =
      std::regex_replace(ncs::default_scenario_text(), std::regex("(^|\n)duration_s = [^\n]*"),
                         fmt::format("$1duration_s = {}", duration_s));
  const fs::path file = dir / "bench.toml";
  std::ofstream(file) << text;

  const ncs::Scenario s = ncs::load_scenario_file(file.string());
  const double samples = static_cast<double>(s.samples());
  std::vector<double> loop, with_csv, without_csv;
  std::uintmax_t csv_bytes = 0;
  for (int i = 0; i < repeats; ++i) {
    {
      const ncs::SystemDesign d = ncs::design_system(s);  // outside the time, as bench_sim
      const auto t0 = std::chrono::steady_clock::now();
      ncs::SimulationOptions opt;
      opt.seed = 1;
      const auto r = ncs::simulate(s, d, opt);
      loop.push_back(static_cast<double>(r.score.samples) / seconds_since(t0));
    }
    // Each run gets an empty directory: removing the previous run's 117 MB CSV (what
    // --force over it would do) is not this run's output cost, and was 10 % of it.
    const fs::path out = dir / "run";
    fs::remove_all(out);
    with_csv.push_back(samples / run_process({ncs_path, "sim", file.string(), "--seed", "1",
                                              "--out", out.string(), "-q"}));
    csv_bytes = fs::file_size(out / "timeseries.csv");
    fs::remove_all(out);
    without_csv.push_back(samples / run_process({ncs_path, "sim", file.string(), "--seed", "1",
                                                 "--out", out.string(), "-q", "--no-timeseries"}));
  }
  fs::remove_all(dir);

  const double l = median(loop), w = median(with_csv), wo = median(without_csv);
  fmt::print("default cart-pole, {:g} s at Ts = {:g} s ({:g} samples), medians of {} rounds\n",
             duration_s, s.plant.Ts, samples, repeats);
  fmt::print("| measured | samples/s | against the loop | goal |\n|---|---|---|---|\n");
  fmt::print("| the loop in-process, no output (bench_sim's measure) | {:.3g} | 1 | |\n", l);
  fmt::print("| `ncs sim`, timeseries.csv ({:.1f} MB) | {:.3g} | {:.2f} | ≥ 0.6 |\n",
             static_cast<double>(csv_bytes) / 1e6, w, w / l);
  fmt::print("| `ncs sim --no-timeseries` | {:.3g} | {:.2f} | ≥ 0.9 |\n", wo, wo / l);
  return 0;
}
