#include "ncs/transport/run_clock.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace ncs::transport {

namespace {

__extension__ typedef __int128 Wide;  // -Wpedantic: a GCC and Clang extension

// Division rounding towards −∞ and towards +∞ (d > 0), clamped to int64.
std::int64_t clamp(Wide v) {
  constexpr auto lo = std::numeric_limits<std::int64_t>::min();
  constexpr auto hi = std::numeric_limits<std::int64_t>::max();
  return v < lo ? lo : v > hi ? hi : static_cast<std::int64_t>(v);
}
std::int64_t floor_div(Wide n, Wide d) {
  Wide q = n / d;
  if (n % d != 0 && n < 0) --q;
  return clamp(q);
}
std::int64_t ceil_div(Wide n, Wide d) {
  Wide q = n / d;
  if (n % d != 0 && n > 0) ++q;
  return clamp(q);
}

}  // namespace

std::string run_speed_problem(double speed, std::int64_t period_ns) {
  if (!std::isfinite(speed) || !(speed > 0.0) || speed > kMaxRunSpeed)
    return fmt::format("speed {} is not in (0, {:g}] (plant seconds per wall second)", speed,
                       kMaxRunSpeed);
  if (period_ns <= 0) return fmt::format("sample period {} ns is not positive", period_ns);
  if (std::llround(static_cast<double>(period_ns) / speed) < 1)
    return fmt::format("speed {} makes the sample period of {} ns shorter than 1 ns", speed,
                       period_ns);
  return {};
}

RunClock::RunClock(std::int64_t period_ns, double speed) {
  if (const auto problem = run_speed_problem(speed, period_ns); !problem.empty())
    throw std::invalid_argument("run clock: " + problem);
  period_ns_ = period_ns;
  wall_period_ns_ = std::llround(static_cast<double>(period_ns) / speed);
  speed_ = speed;
}

std::int64_t RunClock::plant_ns(std::int64_t monotonic_ns) const {
  return floor_div((static_cast<Wide>(monotonic_ns) - t0_ns_) * period_ns_, wall_period_ns_);
}

std::int64_t RunClock::monotonic_at(std::int64_t plant_ns) const {
  return clamp(static_cast<Wide>(t0_ns_) +
               ceil_div(static_cast<Wide>(plant_ns) * wall_period_ns_, period_ns_));
}

std::int64_t RunClock::wall_ns(std::int64_t plant_duration_ns) const {
  return ceil_div(static_cast<Wide>(plant_duration_ns) * wall_period_ns_, period_ns_);
}

std::int64_t RunClock::plant_duration_ns(std::int64_t wall_duration_ns) const {
  return ceil_div(static_cast<Wide>(wall_duration_ns) * period_ns_, wall_period_ns_);
}

}  // namespace ncs::transport
