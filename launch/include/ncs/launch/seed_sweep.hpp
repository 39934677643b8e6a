// A scenario's [expect] claims over many seeds: a claim that holds only for the shipped
// seed is not a result. `ncs sim --seeds` and `ncs experiments --seeds` run this.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "ncs/core/scenario.hpp"

namespace ncs {

/// The claims must hold on at least this share of the seeds.
inline constexpr double kRequiredPassShare = 0.95;

struct SeedSweep {
  std::string scenario;              ///< the scenario's name
  std::uint64_t first_seed = 1;      ///< seeds first_seed .. first_seed + seeds − 1
  std::uint64_t seeds = 0;           ///< runs
  std::uint64_t passed = 0;          ///< runs whose every [expect] claim held
  std::pair<double, double> wilson;  ///< Wilson 95 % interval of the pass share
  /// Per failed seed: the seed and its failed claims (human-readable).
  std::vector<std::pair<std::uint64_t, std::vector<std::string>>> failures;
  /// Runs needed: ⌈kRequiredPassShare · seeds⌉.
  std::uint64_t required() const;
  bool holds() const { return passed >= required(); }
};

/// Runs `scenario` in virtual time for seeds first_seed .. first_seed + seeds − 1, on
/// `jobs` threads (each run is independent and deterministic per seed).
SeedSweep sweep_seeds(const Scenario& scenario, std::uint64_t first_seed, std::uint64_t seeds,
                      unsigned jobs);

/// One line: "NAME: claims held on P of N seeds (Wilson 95 %: [lo, hi]) …" and the first
/// failed seeds with their first failure.
std::string describe(const SeedSweep& sweep);

}  // namespace ncs
