// Plant time against CLOCK_MONOTONIC in `ncs run`: sample 0 at t0, and plant time running
// `speed` times faster than wall time (`ncs run --speed X`; 1 is real time).
#pragma once

#include <cstdint>
#include <string>

namespace ncs::transport {

/// The fastest `ncs run --speed`: beyond it a period of 1 s is under a millisecond of wall
/// time, where this machine kind's wake-up floor alone misses deadlines.
inline constexpr double kMaxRunSpeed = 1000.0;

/// Empty when `speed` can drive a run of sample period `period_ns` [ns], else why not.
std::string run_speed_problem(double speed, std::int64_t period_ns);

/// One run's mapping between CLOCK_MONOTONIC [ns] and plant time [ns]. The ratio is exact:
/// the wall period is Ts/speed rounded to a nanosecond, and plant time scales by Ts over
/// that, so sample k's plant time k·Ts and its wall instant t0 + k·wall_period agree in
/// every process, however long the run. Every process computes it from the same Ts and
/// speed, so they agree with each other too.
class RunClock {
 public:
  /// Real time with t0 = 0, until start().
  RunClock() = default;
  /// Throws std::invalid_argument with run_speed_problem() when the speed cannot work.
  RunClock(std::int64_t period_ns, double speed);

  /// Sample 0 happens at CLOCK_MONOTONIC `t0_ns` [ns].
  void start(std::int64_t t0_ns) { t0_ns_ = t0_ns; }
  std::int64_t t0_ns() const { return t0_ns_; }
  double speed() const { return speed_; }
  /// The sample period in plant time [ns].
  std::int64_t period_ns() const { return period_ns_; }
  /// The sample period in wall time [ns].
  std::int64_t wall_period_ns() const { return wall_period_ns_; }

  /// Plant time [ns] at CLOCK_MONOTONIC `monotonic_ns` (floor; negative before t0).
  std::int64_t plant_ns(std::int64_t monotonic_ns) const;
  /// The first CLOCK_MONOTONIC instant [ns] at which plant time has reached `plant_ns`.
  std::int64_t monotonic_at(std::int64_t plant_ns) const;
  /// A plant-time duration [ns] in wall time [ns] (rounded up, so a timer is never early).
  std::int64_t wall_ns(std::int64_t plant_duration_ns) const;
  /// A wall duration [ns] in plant time [ns] (rounded up: an upper bound).
  std::int64_t plant_duration_ns(std::int64_t wall_duration_ns) const;

 private:
  std::int64_t period_ns_ = 1, wall_period_ns_ = 1;
  double speed_ = 1.0;
  std::int64_t t0_ns_ = 0;
};

}  // namespace ncs::transport
