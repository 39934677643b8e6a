// The bound every receiver puts on a sample index from the wire: no sender can have made
// sample k before plant time k·Ts, so an index ahead of the receiver's own clock is forged
// or corrupt. Without it one forged k = 2^62 makes every genuine sample after it look stale,
// and a gap to k = 2^40 makes the estimator bridge 10^12 samples.
#pragma once

#include <cmath>
#include <cstdint>

namespace ncs {

/// A time [s] as the integer nanoseconds the loop counts in.
inline std::int64_t nanoseconds_of(double seconds) {
  return static_cast<std::int64_t>(std::llround(seconds * 1e9));
}

/// The sample period Ts [s] as the integer nanoseconds every clock in the loop steps by.
inline std::int64_t period_ns_of(double Ts_s) { return nanoseconds_of(Ts_s); }

/// Samples a receiver's clock may lag a sender's: scheduling and rounding at a period
/// boundary. Larger leads are refused.
inline constexpr std::uint64_t kSampleClockSlack = 1;

/// True when sample `k` cannot exist yet at plant time `now_ns` [ns] with period `period_ns`.
inline bool from_the_future(std::uint64_t k, std::int64_t now_ns, std::int64_t period_ns) {
  if (period_ns <= 0) return false;
  const std::uint64_t latest = now_ns <= 0 ? 0 : static_cast<std::uint64_t>(now_ns / period_ns);
  return k > latest + kSampleClockSlack;
}

}  // namespace ncs
