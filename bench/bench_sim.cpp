// Throughput of the virtual-time loop (`ncs sim` without output): plant, Kalman filter,
// χ² and CUSUM monitor, LQR. Reports samples/s and ns per sample, against the same work
// hand-written with fixed-size and with dynamic-size Eigen (reference_loop.hpp) in the
// same run, and prints the ratios (goal: the linear loop within 1.5× of the fixed-size
// one); and the cost of one timeseries.csv number written three ways.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "ncs/launch/csv_number.hpp"
#include "ncs/launch/simulation.hpp"
#include "reference_loop.hpp"

namespace {

constexpr double kDurationS = 1000.0;  // 10⁵ samples per iteration

void set_rate_counters(benchmark::State& state, std::uint64_t samples, double cost) {
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
  // kIsRate | kInvert turns a count into seconds per count; scaled by 1e-9 it reads in ns.
  state.counters["ns_per_sample"] =
      benchmark::Counter(static_cast<double>(samples) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  // From the operating point the two loops' costs agree (1.340e-3 and 1.321e-3, seed 1);
  // from the default's tilted start the reference's steady gain adds to the transient.
  state.counters["cost"] = cost;
}

// Runs of `s`, seed 1, with or without the summaries (a sweep's runs have none).
void time_runs(benchmark::State& state, const ncs::Scenario& s, bool summaries) {
  const ncs::SystemDesign d = ncs::design_system(s);
  std::uint64_t samples = 0;
  double cost = 0.0;
  for (auto _ : state) {
    ncs::SimulationOptions opt;
    opt.seed = 1;
    opt.summaries = summaries;
    const auto r = ncs::simulate(s, d, opt);
    samples += r.score.samples;
    cost = r.score.cost;
    benchmark::DoNotOptimize(r.score.cost);
  }
  set_rate_counters(state, samples, cost);
}

void run(benchmark::State& state, ncs::Integrator integrator) {
  ncs::Scenario s = ncs::default_scenario();
  s.plant.integrator = integrator;
  s.duration_s = kDurationS;
  time_runs(state, s, true);
}

void BM_SimCartPoleLinearPlant(benchmark::State& state) { run(state, ncs::Integrator::kExact); }
void BM_SimCartPoleNonlinearRk4(benchmark::State& state) { run(state, ncs::Integrator::kRk4); }

// The campaigns' plant (bench/campaign_throughput.py): the quadruple tank in P−, RK4 with
// the default 4 substeps, chi2 and CUSUM, without the summaries a sweep's rows leave out.
void BM_SimQuadrupleTankRk4(benchmark::State& state) {
  ncs::Scenario s = ncs::load_scenario_file(NCS_SOURCE_DIR "/scenarios/quadruple_tank_pminus.toml");
  s.duration_s = 1e5;  // Ts = 1 s: 10⁵ samples per iteration
  time_runs(state, s, false);
}

template <int N, int M, int P>
void reference(benchmark::State& state) {
  const ncs::Scenario s = ncs::default_scenario();
  const ncs::SystemDesign d = ncs::design_system(s);
  ncs::bench::ReferenceLoop<N, M, P> loop(s, d);
  const auto per_iteration = static_cast<std::uint64_t>(std::llround(kDurationS / s.plant.Ts));
  std::uint64_t samples = 0;
  double cost = 0.0;
  for (auto _ : state) {
    const auto r = loop.run(per_iteration, 1);
    samples += r.samples;
    cost = r.cost;
    benchmark::DoNotOptimize(r.cost);
  }
  set_rate_counters(state, samples, cost);
}
// The default cart-pole: 4 states, 1 input, 2 outputs.
void BM_ReferenceCartPoleFixedSize(benchmark::State& state) { reference<4, 1, 2>(state); }
void BM_ReferenceCartPoleDynamicSize(benchmark::State& state) {
  reference<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>(state);
}

// Console output as usual, then the loop's ns per sample over each reference's: of the
// median with --benchmark_repetitions, else of the one run.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& run : runs) {
      const auto it = run.counters.find("ns_per_sample");
      if (it == run.counters.end()) continue;
      if (run.run_type == Run::RT_Iteration && run.repetitions <= 1)
        ns_per_sample_[run.run_name.function_name] = it->second.value;
      else if (run.run_type == Run::RT_Aggregate && run.aggregate_name == "median")
        ns_per_sample_[run.run_name.function_name] = it->second.value;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    const auto loop = ns_per_sample_.find("BM_SimCartPoleLinearPlant");
    if (loop == ns_per_sample_.end()) return;
    for (const char* ref : {"BM_ReferenceCartPoleFixedSize", "BM_ReferenceCartPoleDynamicSize"}) {
      const auto r = ns_per_sample_.find(ref);
      if (r != ns_per_sample_.end())
        std::printf("loop / %s: %.2f (%.0f ns against %.0f ns per sample)\n", ref,
                    loop->second / r->second, loop->second, r->second);
    }
  }

 private:
  std::map<std::string, double> ns_per_sample_;
};

// One timeseries.csv number (",%.10g") four ways, on normal draws scaled over 10^-3..10^2.
template <class Append>
void format_numbers(benchmark::State& state, Append append) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> normal;
  std::vector<double> values(4096);
  for (std::size_t i = 0; i < values.size(); ++i)
    values[i] = normal(rng) * std::pow(10.0, static_cast<double>(i % 6) - 3.0);
  std::string line;
  std::size_t i = 0;
  for (auto _ : state) {
    line.clear();
    append(line, values[i++ % values.size()]);
    benchmark::DoNotOptimize(line.data());
  }
  state.SetItemsProcessed(state.iterations());
}
void BM_CsvNumber(benchmark::State& state) {
  format_numbers(state, [](std::string& l, double v) { ncs::append_csv_number(l, v); });
}
void BM_CsvNumberToChars(benchmark::State& state) {
  format_numbers(state,
                 [](std::string& l, double v) { ncs::csv_detail::append_with_to_chars(l, v); });
}
void BM_CsvNumberFmtRuntime(benchmark::State& state) {
  format_numbers(state, [](std::string& l, double v) {
    fmt::format_to(std::back_inserter(l), ",{:.10g}", v);
  });
}
void BM_CsvNumberSnprintf(benchmark::State& state) {
  format_numbers(state, [](std::string& l, double v) {
    char buf[32];
    const int k = std::snprintf(buf, sizeof buf, ",%.10g", v);
    l.append(buf, static_cast<std::size_t>(k));
  });
}

}  // namespace

BENCHMARK(BM_CsvNumber);
BENCHMARK(BM_CsvNumberToChars);
BENCHMARK(BM_CsvNumberFmtRuntime);
BENCHMARK(BM_CsvNumberSnprintf);
BENCHMARK(BM_SimCartPoleLinearPlant)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCartPoleNonlinearRk4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimQuadrupleTankRk4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReferenceCartPoleFixedSize)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReferenceCartPoleDynamicSize)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
