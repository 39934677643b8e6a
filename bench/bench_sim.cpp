// Throughput of the virtual-time loop (`ncs sim` without output): plant, Kalman filter,
// χ² and CUSUM monitor, LQR. Reports samples/s and ns per sample.
#include <benchmark/benchmark.h>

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

}  // namespace

BENCHMARK(BM_SimCartPoleLinearPlant)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCartPoleNonlinearRk4)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
