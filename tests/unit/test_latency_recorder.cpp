#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "ncs/core/latency_recorder.hpp"

using namespace ncs;

namespace {
std::map<std::string, std::int64_t> as_map(const CounterList& list) {
  return {list.begin(), list.end()};
}
}  // namespace

TEST(LatencyRecorder, NearestRankPercentilesAndBinsOfKnownValues) {
  LatencyRecorder r;
  for (int i = 1; i <= 100; ++i) r.add(i * 1000);  // 1 .. 100 µs
  const auto s = r.summary();
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(*s.p50_ns, 50'000);
  EXPECT_EQ(*s.p99_ns, 99'000);
  EXPECT_EQ(*s.max_ns, 100'000);
  std::uint64_t total = 0;
  for (auto n : s.bins) total += n;
  EXPECT_EQ(total, 100u);
  EXPECT_EQ(s.bins[0], 1u);   // [1, 1.26) µs: 1 µs only
  EXPECT_EQ(s.bins[20], 1u);  // [100, 126) µs: 100 µs only
}

TEST(LatencyRecorder, TheSummarySurvivesAProcesssCounters) {
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> d(std::log(3e5), 1.0);  // around 300 µs
  LatencyRecorder r;
  for (int i = 0; i < 5000; ++i) r.add(static_cast<std::int64_t>(d(rng)));
  r.add(-5);  // a clock step: lands in the first bin, as before
  const auto s = r.summary();
  CounterList out;
  LatencyRecorder::append_counters(s, "end_to_end", out);
  std::uint64_t refused = 0;
  const auto back = LatencyRecorder::from_counters(as_map(out), "end_to_end", refused);
  ASSERT_TRUE(back);
  EXPECT_EQ(refused, 0u);
  EXPECT_EQ(back->count, s.count);
  EXPECT_EQ(back->p50_ns, s.p50_ns);
  EXPECT_EQ(back->p99_ns, s.p99_ns);
  EXPECT_EQ(back->max_ns, s.max_ns);
  EXPECT_EQ(back->bins, s.bins);
}

TEST(LatencyRecorder, AbsurdCountersAreRefusedAndCounted) {
  std::uint64_t refused = 0;
  EXPECT_FALSE(LatencyRecorder::from_counters({}, "end_to_end", refused));
  EXPECT_FALSE(LatencyRecorder::from_counters({{"end_to_end.count", -1}}, "end_to_end", refused));
  EXPECT_EQ(refused, 1u);
  refused = 0;
  const auto s = LatencyRecorder::from_counters({{"end_to_end.count", 3},
                                                 {"end_to_end.p50_ns", -7},
                                                 {"end_to_end.p99_ns", 9},
                                                 {"end_to_end.bin.5", 2},
                                                 {"end_to_end.bin.70", 1},
                                                 {"end_to_end.bin.-1", 1},
                                                 {"end_to_end.bin.x", 1},
                                                 {"end_to_end.bin.123", 1},
                                                 {"end_to_end.bin.05", 8},
                                                 {"end_to_end.bin.6", -4},
                                                 {"other.bin.1", 1}},
                                                "end_to_end", refused);
  ASSERT_TRUE(s);
  EXPECT_EQ(refused, 7u);  // p50, bins 70, -1, x, 123, 05 and the negative count of bin 6
  EXPECT_FALSE(s->p50_ns);
  EXPECT_EQ(*s->p99_ns, 9);
  EXPECT_EQ(s->bins[5], 2u);
  EXPECT_EQ(s->bins[6], 0u);
}

namespace {
// Nearest rank in a sorted copy: the test's own oracle, not the recorder's code.
std::int64_t nearest_rank(std::vector<std::int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1];
}
}  // namespace

TEST(LatencyRecorder, PastTheKeptLatenciesPercentilesStayWithinTheBucketResolution) {
  std::mt19937_64 rng(11);
  std::lognormal_distribution<double> d(std::log(3e5), 1.5);  // 300 µs, wide tails
  LatencyRecorder kept, bucketed(1000);
  std::vector<std::int64_t> all;
  for (int i = 0; i < 200'000; ++i) {
    const auto v = static_cast<std::int64_t>(d(rng));
    all.push_back(v);
    kept.add(v);
    bucketed.add(v);
  }
  const auto exact = kept.summary(), approx = bucketed.summary();
  EXPECT_TRUE(exact.exact);
  EXPECT_FALSE(approx.exact);
  EXPECT_EQ(*exact.p50_ns, nearest_rank(all, 0.50));
  EXPECT_EQ(*exact.p99_ns, nearest_rank(all, 0.99));
  // Half a bucket: 2^-11 of the value (1 ns buckets below 1024 ns).
  for (const auto& [got, q] : {std::pair{approx.p50_ns, 0.50}, std::pair{approx.p99_ns, 0.99}}) {
    const auto want = static_cast<double>(nearest_rank(all, q));
    EXPECT_LE(std::abs(static_cast<double>(*got) - want), want / 2048.0 + 1.0) << q;
  }
  EXPECT_EQ(approx.count, exact.count);
  EXPECT_EQ(approx.max_ns, exact.max_ns);  // max and bins are exact either way
  EXPECT_EQ(approx.bins, exact.bins);
}

TEST(LatencyRecorder, AFixedDelayPastTheKeptLatenciesIsReportedExactly) {
  // The bucket's midpoint (19.996671 ms) is held within what the bucket counted.
  LatencyRecorder r(10);
  for (int i = 0; i < 1000; ++i) r.add(20'000'000);  // a fixed 20 ms delay
  r.add(20'000'001);                                 // in the same 2^14 ns bucket
  const auto s = r.summary();
  EXPECT_FALSE(s.exact);
  EXPECT_EQ(*s.p50_ns, 20'000'000);
  EXPECT_EQ(*s.p99_ns, 20'000'000);
  EXPECT_EQ(*s.max_ns, 20'000'001);
}

TEST(LatencyRecorder, NegativeAndExtremeLatenciesKeepTheirOrder) {
  // A clock stepped back, and the ends of the range: nothing overflows.
  LatencyRecorder r(2);
  const std::vector<std::int64_t> values = {INT64_MIN, -5, -5, -5, 0, 7, 7, INT64_MAX};
  for (const auto v : values) r.add(v);
  const auto s = r.summary();
  EXPECT_FALSE(s.exact);
  EXPECT_EQ(*s.p50_ns, -5);  // rank 4 of 8
  EXPECT_EQ(*s.p99_ns, INT64_MAX);
  EXPECT_EQ(*s.max_ns, INT64_MAX);
  LatencyRecorder low(2);
  for (int i = 0; i < 8; ++i) low.add(INT64_MIN);
  EXPECT_EQ(*low.summary().p50_ns, INT64_MIN);
}

TEST(LatencyRecorder, AnApproximateSummarySaysSoThroughTheCounters) {
  LatencyRecorder r(4);
  for (int i = 1; i <= 100; ++i) r.add(i * 1000);
  const auto s = r.summary();
  ASSERT_FALSE(s.exact);
  CounterList out;
  LatencyRecorder::append_counters(s, "end_to_end", out);
  auto counters = as_map(out);
  EXPECT_EQ(counters.at("end_to_end.approximate"), 1);
  std::uint64_t refused = 0;
  const auto back = LatencyRecorder::from_counters(counters, "end_to_end", refused);
  ASSERT_TRUE(back);
  EXPECT_EQ(refused, 0u);
  EXPECT_FALSE(back->exact);
  EXPECT_EQ(back->p50_ns, s.p50_ns);
  // A process claiming anything but 1 is refused and read as approximate.
  counters["end_to_end.approximate"] = 7;
  const auto odd = LatencyRecorder::from_counters(counters, "end_to_end", refused);
  EXPECT_EQ(refused, 1u);
  EXPECT_FALSE(odd->exact);
  // An exact summary writes no such counter.
  LatencyRecorder few;
  few.add(5);
  CounterList plain;
  LatencyRecorder::append_counters(few.summary(), "e", plain);
  EXPECT_FALSE(as_map(plain).count("e.approximate"));
}

TEST(LatencyRecorder, ABucketsWorstCaseIsHalfItsWidth) {
  // 2^20 ns is the first of a 1024 ns bucket: p50 falls on its least value and p99 on its
  // greatest, and the midpoint is 511 and 512 ns off, within 2^-11 of 2^20.
  constexpr std::int64_t kFirst = std::int64_t{1} << 20;
  LatencyRecorder r(10);
  for (int i = 0; i < 600; ++i) r.add(kFirst);
  for (int i = 0; i < 400; ++i) r.add(kFirst + 1023);
  const auto s = r.summary();
  EXPECT_FALSE(s.exact);
  EXPECT_EQ(*s.p50_ns, kFirst + 511);
  EXPECT_EQ(*s.p99_ns, kFirst + 511);
  EXPECT_LE(std::abs(*s.p50_ns - kFirst), kFirst / 2048);
  EXPECT_LE(std::abs(*s.p99_ns - (kFirst + 1023)), kFirst / 2048);
}
