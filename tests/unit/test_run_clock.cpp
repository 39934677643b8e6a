// RunClock: plant time of `ncs run --speed X` against CLOCK_MONOTONIC. Every process maps
// the same instants to the same samples, and sample k's wall instant never drifts.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <limits>

#include "ncs/transport/run_clock.hpp"

namespace ncs::transport {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

TEST(RunClock, DefaultIsRealTimeFromZero) {
  const RunClock c;
  EXPECT_EQ(c.speed(), 1.0);
  EXPECT_EQ(c.plant_ns(123'456'789), 123'456'789);
  EXPECT_EQ(c.monotonic_at(987'654'321), 987'654'321);
  EXPECT_EQ(c.wall_ns(5 * kSecond), 5 * kSecond);
}

TEST(RunClock, TwentyTimesFasterPutsASecondSampleEveryFiftyMilliseconds) {
  RunClock c(kSecond, 20.0);
  c.start(7 * kSecond);
  EXPECT_EQ(c.wall_period_ns(), 50'000'000);
  EXPECT_EQ(c.monotonic_at(0), 7 * kSecond);
  EXPECT_EQ(c.monotonic_at(600 * kSecond), 7 * kSecond + 30 * kSecond);
  EXPECT_EQ(c.plant_ns(7 * kSecond + 75'000'000), 1'500'000'000);
  EXPECT_EQ(c.wall_ns(1'500'000'000), 75'000'000);      // a 1.5 s link delay
  EXPECT_EQ(c.plant_duration_ns(50'000'000), kSecond);  // one wall period
  EXPECT_LT(c.plant_ns(7 * kSecond - 1), 0);            // before sample 0
}

TEST(RunClock, RefusesSpeedsThatCannotDriveARun) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const double bad : {0.0, -1.0, nan, inf, kMaxRunSpeed * 1.01}) {
    EXPECT_FALSE(run_speed_problem(bad, kSecond).empty()) << bad;
    EXPECT_THROW(RunClock(kSecond, bad), std::invalid_argument) << bad;
  }
  // 1 ns at 1000× would be a wall period of 0.
  EXPECT_NE(run_speed_problem(kMaxRunSpeed, 1).find("shorter than 1 ns"), std::string::npos);
  EXPECT_TRUE(run_speed_problem(kMaxRunSpeed, kSecond).empty());
  EXPECT_TRUE(run_speed_problem(0.25, 10'000'000).empty());
}

// Ts/speed rarely is a whole number of nanoseconds: the clock scales by the rounded wall
// period exactly, so sample k lands on plant time k·Ts however large k is (a float speed
// would drift by k·rounding error).
RC_GTEST_PROP(RunClock, SampleKIsAlwaysAtKTimesTs, ()) {
  const std::int64_t period = *rc::gen::inRange<std::int64_t>(1'000, 10 * kSecond);
  const double speed = *rc::gen::inRange(1, 100'000) / 100.0;
  RC_PRE(run_speed_problem(speed, period).empty());
  RunClock c(period, speed);
  const std::int64_t t0 = *rc::gen::inRange<std::int64_t>(0, 1'000'000 * kSecond);
  c.start(t0);
  const std::int64_t k = *rc::gen::inRange<std::int64_t>(0, 1'000'000);
  RC_ASSERT(c.plant_ns(t0 + k * c.wall_period_ns()) == k * period);
  RC_ASSERT(c.monotonic_at(k * period) == t0 + k * c.wall_period_ns());
  // The wall period is Ts/speed to the nanosecond.
  RC_ASSERT(
      std::abs(static_cast<double>(c.wall_period_ns()) - static_cast<double>(period) / speed) <=
      0.5 + 1e-9 * static_cast<double>(period));
}

// monotonic_at(p) is the first wall instant at which plant time has reached p: a timer
// set there is never early, and never a nanosecond later than it needs to be.
RC_GTEST_PROP(RunClock, MonotonicAtIsTheFirstInstantReachingAPlantTime, ()) {
  const std::int64_t period = *rc::gen::inRange<std::int64_t>(1'000, 10 * kSecond);
  const double speed = *rc::gen::inRange(1, 100'000) / 100.0;
  RC_PRE(run_speed_problem(speed, period).empty());
  RunClock c(period, speed);
  c.start(*rc::gen::inRange<std::int64_t>(0, 1'000'000 * kSecond));
  const std::int64_t p = *rc::gen::inRange<std::int64_t>(-kSecond, 100'000 * kSecond);
  const std::int64_t at = c.monotonic_at(p);
  RC_ASSERT(c.plant_ns(at) >= p);
  RC_ASSERT(c.plant_ns(at - 1) < p);
  // wall_ns rounds up: a delay is never shortened, and never lengthened by a wall ns more.
  const std::int64_t d = *rc::gen::inRange<std::int64_t>(0, 100 * kSecond);
  const std::int64_t w = c.wall_ns(d);
  RC_ASSERT(c.plant_duration_ns(w) >= d);
  RC_ASSERT(w == 0 || c.plant_duration_ns(w - 1) <= d);
}

}  // namespace
}  // namespace ncs::transport
