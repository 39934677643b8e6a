#include "ncs/launch/seed_sweep.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ncs/core/system_design.hpp"
#include "ncs/launch/detection_verdict.hpp"
#include "ncs/launch/parallel_for.hpp"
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
  parallel_for(static_cast<std::size_t>(seeds), jobs, [&](std::size_t i) {
    SimulationOptions opt;
    opt.seed = first_seed + i;
    failures[i] = simulate(scenario, design, opt).score.failures;
  });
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
