// Whether an `ncs run` kept to its schedule, read from the run's own counters, so a test
// that compares a real-time run with the simulation or with another transport can tell a
// machine that fell behind from a loop that is wrong.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace ncs::test {

/// Why a run's summary shows it did not keep up; empty when it did. Kept up means at most
/// 1 % of the samples each: plant deadlines missed, sensor samples the estimator skipped
/// (counted missing), commands too late for their sample (stale). What an idle machine
/// shows passes: 3 stale start-up commands of 1001 on the cart-pole, now and then one
/// missed deadline. (1 % of misses is also where the launcher stops a run at --speed above
/// 1.) For scenarios without injected loss on the sensor link: a lost sample counts missing.
inline std::string why_not_kept_up(const nlohmann::json& summary) {
  if (!summary.contains("processes") || !summary.contains("samples")) return "no summary";
  const auto counter = [&](const char* process, const char* name) {
    return summary["processes"][process]["counters"].value(name, std::int64_t{-1});
  };
  const std::int64_t samples = counter("plant", "samples");
  const std::int64_t bound = samples / 100;
  const std::int64_t misses = summary.value("deadline_misses", std::int64_t{-1});
  const std::int64_t missing = counter("estimator", "missing");
  const std::int64_t stale = counter("plant", "commands_stale");
  std::string why = samples <= 0 ? "the plant counted no samples" : "";
  // A counter absent from the summary reads −1 and fails too.
  const auto check = [&](std::int64_t count, const char* what) {
    if (count >= 0 && count <= bound) return;
    why += (why.empty() ? "" : ", ") + std::to_string(count) + " of " + std::to_string(samples) +
           " samples: " + what;
  };
  check(misses, "plant deadlines missed");
  check(missing, "sensor samples missing at the estimator");
  check(stale, "stale commands at the plant");
  return why;
}

/// Runs `run(attempt)` (attempt 1, 2, ...) until a run keeps up, at most `attempts` times,
/// and returns that run's summary, or the last one. What a run's timing changes is then
/// not mistaken for a difference of the loop; what is rerun is chosen by the counters
/// alone, never by the quantity the test compares. Each run that fell behind is logged.
inline nlohmann::json first_run_that_kept_up(const std::function<nlohmann::json(int)>& run,
                                             int attempts = 3) {
  nlohmann::json summary;
  for (int attempt = 1; attempt <= attempts; ++attempt) {
    summary = run(attempt);
    const std::string why = why_not_kept_up(summary);
    if (why.empty()) break;
    std::fprintf(stderr, "run %d of at most %d did not keep up: %s\n", attempt, attempts,
                 why.c_str());
  }
  return summary;
}

}  // namespace ncs::test
