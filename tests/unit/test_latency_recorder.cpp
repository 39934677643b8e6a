#include <gtest/gtest.h>

#include <map>
#include <random>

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
