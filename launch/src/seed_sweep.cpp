#include "ncs/launch/seed_sweep.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "ncs/core/system_design.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/simulation.hpp"

namespace ncs {

namespace {
// describe() names this many failed seeds.
constexpr std::size_t kFailuresShown = 3;
}  // namespace

std::uint64_t SeedSweep::required() const {
  return static_cast<std::uint64_t>(
      std::ceil(kRequiredPassShare * static_cast<double>(seeds) - 1e-9));
}

SeedSweep sweep_seeds(const Scenario& scenario, std::uint64_t first_seed, std::uint64_t seeds,
                      unsigned jobs) {
  SeedSweep out;
  out.scenario = scenario.name;
  out.first_seed = first_seed;
  out.seeds = seeds;
  const SystemDesign design = design_system(scenario);
  std::vector<std::vector<std::string>> failures(static_cast<std::size_t>(seeds));
  std::atomic<std::uint64_t> next{0};
  std::mutex error_mu;
  std::exception_ptr error;
  auto worker = [&] {
    for (std::uint64_t i = next++; i < seeds; i = next++) {
      try {
        SimulationOptions opt;
        opt.seed = first_seed + i;
        failures[static_cast<std::size_t>(i)] = simulate(scenario, design, opt).score.failures;
      } catch (...) {
        const std::lock_guard lock(error_mu);
        if (!error) error = std::current_exception();
      }
    }
  };
  const unsigned threads =
      std::max(1u, std::min(jobs, static_cast<unsigned>(std::min<std::uint64_t>(seeds, 64))));
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  for (std::uint64_t i = 0; i < seeds; ++i) {
    auto& f = failures[static_cast<std::size_t>(i)];
    if (f.empty()) {
      ++out.passed;
    } else {
      out.failures.emplace_back(first_seed + i, std::move(f));
    }
  }
  out.wilson = wilson_interval(out.passed, out.seeds, 0.95);
  return out;
}

std::string describe(const SeedSweep& s) {
  std::string line = fmt::format(
      "{}: claims held on {} of {} seeds ({}..{}), Wilson 95 %: [{:.3f}, {:.3f}]; {} (needs {})",
      s.scenario, s.passed, s.seeds, s.first_seed, s.first_seed + s.seeds - 1, s.wilson.first,
      s.wilson.second, s.holds() ? "holds" : "DOES NOT HOLD", s.required());
  for (std::size_t i = 0; i < s.failures.size() && i < kFailuresShown; ++i) {
    const auto& [seed, why] = s.failures[i];
    line += fmt::format("\n  seed {}: {}", seed, why.front());
  }
  if (s.failures.size() > kFailuresShown)
    line += fmt::format("\n  … and {} more failed seeds", s.failures.size() - kFailuresShown);
  return line;
}

}  // namespace ncs
