// Throughput of the virtual-time loop (`ncs sim` without output): plant, Kalman filter,
// χ² and CUSUM monitor, LQR. Reports samples/s and ns per sample; and the cost of one
// timeseries.csv number written three ways.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "ncs/launch/csv_number.hpp"
#include "ncs/launch/simulation.hpp"

namespace {

void run(benchmark::State& state, ncs::Integrator integrator) {
  ncs::Scenario s = ncs::default_scenario();
  s.plant.integrator = integrator;
  s.duration_s = 1000.0;  // 10⁵ samples per iteration
  const ncs::SystemDesign d = ncs::design_system(s);
  std::uint64_t samples = 0;
  for (auto _ : state) {
    ncs::SimulationOptions opt;
    opt.seed = 1;
    const auto r = ncs::simulate(s, d, opt);
    samples += r.score.samples;
    benchmark::DoNotOptimize(r.score.cost);
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
  // kIsRate | kInvert turns a count into seconds per count; scaled by 1e-9 it reads in ns.
  state.counters["ns_per_sample"] =
      benchmark::Counter(static_cast<double>(samples) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_SimCartPoleLinearPlant(benchmark::State& state) { run(state, ncs::Integrator::kExact); }
void BM_SimCartPoleNonlinearRk4(benchmark::State& state) { run(state, ncs::Integrator::kRk4); }

// One timeseries.csv number (",%.10g") three ways, on normal draws scaled over 10^-3..10^2.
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
void BM_CsvNumberToChars(benchmark::State& state) {
  format_numbers(state, [](std::string& l, double v) { ncs::append_csv_number(l, v); });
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

BENCHMARK(BM_CsvNumberToChars);
BENCHMARK(BM_CsvNumberFmtRuntime);
BENCHMARK(BM_CsvNumberSnprintf);
BENCHMARK(BM_SimCartPoleLinearPlant)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCartPoleNonlinearRk4)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
