// ImpairedLink: delay, jitter, loss (Bernoulli and Gilbert–Elliott), duplication, reordering,
// bandwidth cap, reproducibility and validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <boost/math/distributions/binomial.hpp>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ncs/core/impaired_link.hpp"

using namespace ncs;

// Counts heap allocations so the hot-path test can check offer() makes none. The replaced
// new/delete pair malloc with free, which GCC at -O3 misreads through Boost's inlined
// exception clones as a mismatch.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kUs = 1'000;

// Two-sided 99 % interval of Bin(n, p): a correct implementation fails with ≤ 1 % probability
// (and with a fixed seed, deterministically passes or fails).
std::pair<double, double> binomial99(std::uint64_t n, double p) {
  const boost::math::binomial b(static_cast<double>(n), p);
  return {boost::math::quantile(b, 0.005),
          boost::math::quantile(boost::math::complement(b, 0.005))};
}

struct Moments {
  double mean = 0, stddev = 0, min = 0, max = 0;
};

// Statistics of delivery − send − offset over n offers 1 ms apart, in ns.
Moments delivery_moments(ImpairedLink& link, int n, std::int64_t offset_ns = 0) {
  double sum = 0, sum2 = 0, lo = 1e300, hi = -1e300;
  for (int i = 0; i < n; ++i) {
    const std::int64_t t = i * kMs;
    const auto d = link.offer(t, 100);
    const double x = static_cast<double>(d.delivery_ns[0] - t - offset_ns);
    sum += x;
    sum2 += x * x;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  const double mean = sum / n;
  return {mean, std::sqrt(sum2 / n - mean * mean), lo, hi};
}

}  // namespace

TEST(ImpairedLink, UnimpairedDeliversEverythingAtSendTime) {
  ImpairedLink link({}, 1, "plant_to_ctrl");
  for (int i = 0; i < 1000; ++i) {
    const std::int64_t t = 12345 + i * 777;
    const auto d = link.offer(t, 64);
    ASSERT_EQ(d.copies, 1);
    EXPECT_EQ(d.delivery_ns[0], t);
    EXPECT_FALSE(d.reordered);
    EXPECT_FALSE(d.late);
  }
  const LinkCounters& c = link.counters();
  EXPECT_EQ(c.sent, 1000u);
  EXPECT_EQ(c.delivered, 1000u);
  EXPECT_EQ(c.dropped + c.duplicated + c.reordered + c.late, 0u);
}

TEST(ImpairedLink, ConstantDelayAndLateness) {
  ImpairmentConfig cfg;
  cfg.delay_s = 5e-3;
  cfg.late_after_s = 4e-3;
  ImpairedLink late(cfg, 1, "a");
  cfg.late_after_s = 6e-3;
  ImpairedLink on_time(cfg, 1, "a");
  for (int i = 0; i < 100; ++i) {
    const std::int64_t t = i * kMs;
    EXPECT_EQ(late.offer(t, 8).delivery_ns[0], t + 5 * kMs);
    EXPECT_TRUE(late.offer(t, 8).late);
    EXPECT_FALSE(on_time.offer(t, 8).late);
  }
  EXPECT_EQ(late.counters().late, 200u);
  EXPECT_EQ(on_time.counters().late, 0u);
}

TEST(ImpairedLink, UniformJitterBoundsAndMean) {
  ImpairmentConfig cfg;
  cfg.delay_s = 10e-3;
  cfg.jitter_s = 2e-3;
  ImpairedLink link(cfg, 7, "a");
  const int n = 100'000;
  const Moments m = delivery_moments(link, n, 10 * kMs);
  const double j = 2e6;
  // Bounds are hard; with 10^5 draws the extremes come within 0.1 % of j (miss prob ~e^-50).
  EXPECT_GE(m.min, -j);
  EXPECT_LE(m.max, j);
  EXPECT_LT(m.min, -0.999 * j);
  EXPECT_GT(m.max, 0.999 * j);
  // Mean 0 with std j/√3/√n: 4.5 σ tolerance (two-sided confidence > 99.999 %).
  EXPECT_NEAR(m.mean, 0.0, 4.5 * j / std::sqrt(3.0 * n));
  EXPECT_NEAR(m.stddev, j / std::sqrt(3.0), 0.01 * j / std::sqrt(3.0));  // sd of sd ≈ 0.16 %
}

TEST(ImpairedLink, NormalJitterStandardDeviation) {
  ImpairmentConfig cfg;
  cfg.delay_s = 50e-3;  // 50 σ: the clamp at 0 never acts
  cfg.jitter_s = 1e-3;
  cfg.jitter = JitterDistribution::kNormal;
  ImpairedLink link(cfg, 7, "a");
  const int n = 100'000;
  const Moments m = delivery_moments(link, n, 50 * kMs);
  const double s = 1e6;
  // Sample sd has relative std 1/√(2n) ≈ 0.22 %: 1 % is ≈ 4.5 σ (> 99.999 %).
  EXPECT_NEAR(m.stddev, s, 0.01 * s);
  EXPECT_NEAR(m.mean, 0.0, 4.5 * s / std::sqrt(n));
}

TEST(ImpairedLink, ExponentialJitterMeanAndSign) {
  ImpairmentConfig cfg;
  cfg.delay_s = 1e-3;
  cfg.jitter_s = 2e-3;
  cfg.jitter = JitterDistribution::kExponential;
  ImpairedLink link(cfg, 7, "a");
  const int n = 100'000;
  const Moments m = delivery_moments(link, n, 1 * kMs);
  const double mean = 2e6;
  EXPECT_GE(m.min, 0.0);  // exponential jitter only adds delay
  // Std of the sample mean is mean/√n: 4.5 σ tolerance (> 99.999 %).
  EXPECT_NEAR(m.mean, mean, 4.5 * mean / std::sqrt(n));
  EXPECT_NEAR(m.stddev, mean, 0.03 * mean);  // exponential: sd = mean
}

TEST(ImpairedLink, JitterIsClampedAtSendTime) {
  ImpairmentConfig cfg;
  cfg.delay_s = 1e-3;
  cfg.jitter_s = 5e-3;  // uniform on [-4, 6] ms around send: 40 % would arrive before sending
  ImpairedLink link(cfg, 3, "a");
  int at_send = 0;
  for (int i = 0; i < 10'000; ++i) {
    const std::int64_t t = i * kMs;
    const auto d = link.offer(t, 1);
    ASSERT_GE(d.delivery_ns[0], t);
    at_send += d.delivery_ns[0] == t;
  }
  EXPECT_GT(at_send, 3500);  // ≈ 4000 expected, sd 49
}

TEST(ImpairedLink, BernoulliLossRateInBinomialInterval) {
  ImpairmentConfig cfg;
  cfg.loss = 0.1;
  ImpairedLink link(cfg, 11, "a");
  const std::uint64_t n = 100'000;
  std::uint64_t dropped = 0;
  for (std::uint64_t i = 0; i < n; ++i)
    dropped += link.offer(static_cast<std::int64_t>(i), 8).copies == 0;
  const auto [lo, hi] = binomial99(n, cfg.loss);  // 99 % confidence
  EXPECT_GE(static_cast<double>(dropped), lo);
  EXPECT_LE(static_cast<double>(dropped), hi);
  EXPECT_EQ(link.counters().dropped, dropped);
  EXPECT_EQ(link.counters().delivered, n - dropped);
}

TEST(ImpairedLink, GilbertElliottStationaryLossRate) {
  ImpairmentConfig cfg;
  cfg.burst = GilbertElliott{0.01, 0.1, 0.01, 0.5};
  ImpairedLink link(cfg, 5, "a");
  const int n = 1'000'000;
  for (int i = 0; i < n; ++i) link.offer(i, 8);
  const GilbertElliott& g = *cfg.burst;
  const double pi_bad = g.p_good_bad / (g.p_good_bad + g.p_bad_good);
  const double expected = (1 - pi_bad) * g.loss_good + pi_bad * g.loss_bad;  // ≈ 0.0545
  // The state is correlated (λ = 0.89, variance inflation (1+λ)/(1−λ) ≈ 17): the estimate's
  // sd is ≈ 1.2 % of the mean, so 5 % is ≈ 4 σ (> 99.99 %).
  EXPECT_NEAR(static_cast<double>(link.counters().dropped) / n, expected, 0.05 * expected);
}

TEST(ImpairedLink, GilbertElliottLossesComeInBursts) {
  ImpairmentConfig cfg;
  cfg.burst = GilbertElliott{0.05, 0.25, 0.0, 1.0};  // loss iff bad: bursts = bad runs
  ImpairedLink link(cfg, 5, "a");
  const int n = 1'000'000;
  std::uint64_t bursts = 0, lost = 0;
  bool prev_lost = false;
  for (int i = 0; i < n; ++i) {
    const bool l = link.offer(i, 8).copies == 0;
    lost += l;
    bursts += l && !prev_lost;
    prev_lost = l;
  }
  // π_bad = 1/6; ≈ 41 700 bursts of geometric length (mean 4, sd 3.46): the mean's sd is
  // 0.017, so 0.1 is ≈ 6 σ. Independent losses at the same rate would give bursts of 1.2.
  const double mean_burst = static_cast<double>(lost) / static_cast<double>(bursts);
  EXPECT_NEAR(mean_burst, 1 / 0.25, 0.1);
  EXPECT_NEAR(static_cast<double>(lost) / n, 1.0 / 6.0, 0.05 / 6.0);  // sd ≈ 0.6 %: > 6 σ
}

TEST(ImpairedLink, DuplicationRate) {
  ImpairmentConfig cfg;
  cfg.duplicate = 0.05;
  cfg.delay_s = 1e-3;
  ImpairedLink link(cfg, 13, "a");
  const std::uint64_t n = 100'000;
  std::uint64_t twice = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto d = link.offer(static_cast<std::int64_t>(i) * kMs, 8);
    if (d.copies == 2) {
      ++twice;
      EXPECT_EQ(d.delivery_ns[1], d.delivery_ns[0] + 1);
    }
  }
  const auto [lo, hi] = binomial99(n, cfg.duplicate);  // 99 % confidence
  EXPECT_GE(static_cast<double>(twice), lo);
  EXPECT_LE(static_cast<double>(twice), hi);
  EXPECT_EQ(link.counters().duplicated, twice);
  EXPECT_EQ(link.counters().delivered, n + twice);
}

TEST(ImpairedLink, ReorderedMessagesOvertake) {
  ImpairmentConfig cfg;
  cfg.delay_s = 10e-3;  // 10 send periods: a skipped delay overtakes unless the 9 before it
  cfg.reorder = 0.2;    // were all reordered too (0.2^9 ≈ 5e-7)
  ImpairedLink link(cfg, 17, "a");
  const std::uint64_t n = 100'000;
  std::int64_t latest = std::numeric_limits<std::int64_t>::min();
  std::uint64_t overtakes = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::int64_t t = static_cast<std::int64_t>(i) * kMs;
    const auto d = link.offer(t, 8);
    const bool overtakes_earlier = d.delivery_ns[0] < latest;  // checked independently here
    ASSERT_EQ(d.reordered, overtakes_earlier) << "offer " << i;
    if (d.reordered) {
      EXPECT_EQ(d.delivery_ns[0], t);  // netem: sent without delay
    }
    overtakes += overtakes_earlier;
    latest = std::max(latest, d.delivery_ns[0]);
  }
  const auto [lo, hi] = binomial99(n, cfg.reorder);  // 99 % confidence
  EXPECT_GE(static_cast<double>(overtakes), lo);
  EXPECT_LE(static_cast<double>(overtakes), hi);
  EXPECT_EQ(link.counters().reordered, overtakes);
}

TEST(ImpairedLink, BandwidthCapSaturatesAtCanFrameRate) {
  ImpairmentConfig cfg;
  cfg.rate_bps = 500e3;
  cfg.delay_s = 1e-4;
  ImpairedLink link(cfg, 1, "can0");
  const int n = 10'000;
  const std::uint64_t frame_bits = 111;  // 8 data bytes with interframe space
  std::int64_t first = 0, last = 0, prev = 0;
  for (int i = 0; i < n; ++i) {
    const auto d = link.offer_bits(i * 100 * kUs, frame_bits);  // offered at 10 kHz > 4.5 kHz
    ASSERT_EQ(d.copies, 1);
    if (i == 0) first = d.delivery_ns[0];
    if (i > 0) {
      ASSERT_GT(d.delivery_ns[0], prev);  // FIFO
    }
    prev = last = d.delivery_ns[0];
  }
  EXPECT_EQ(first, 222 * kUs + 100 * kUs);  // 111 bits at 2 µs/bit, then the delay
  const double rate = (n - 1) / (static_cast<double>(last - first) * 1e-9);
  const double bus = cfg.rate_bps / static_cast<double>(frame_bits);  // ≈ 4504.5 frames/s
  EXPECT_NEAR(rate, bus, 0.01 * bus);
}

TEST(ImpairedLink, BandwidthCapWithoutQueueingAndInBytes) {
  ImpairmentConfig cfg;
  cfg.rate_bps = 1e6;
  ImpairedLink link(cfg, 1, "eth");
  // 1000 bytes at 1 Mbit/s take 8 ms; offered 10 ms apart, nothing queues.
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(link.offer(i * 10 * kMs, 1000).delivery_ns[0], i * 10 * kMs + 8 * kMs);
  }
  // Two offered at once: the second waits for the first.
  EXPECT_EQ(link.offer(200 * kMs, 1000).delivery_ns[0], 208 * kMs);
  EXPECT_EQ(link.offer(200 * kMs, 1000).delivery_ns[0], 216 * kMs);
}

namespace {

ImpairmentConfig everything() {
  ImpairmentConfig cfg;
  cfg.delay_s = 2e-3;
  cfg.jitter_s = 1e-3;
  cfg.jitter = JitterDistribution::kNormal;
  cfg.burst = GilbertElliott{0.05, 0.3, 0.01, 0.8};
  cfg.duplicate = 0.05;
  cfg.reorder = 0.1;
  cfg.rate_bps = 1e6;
  return cfg;
}

std::vector<ImpairedLink::Decision> run(const ImpairmentConfig& cfg, std::uint64_t seed,
                                        std::string_view name, int n = 5000) {
  ImpairedLink link(cfg, seed, name);
  std::vector<ImpairedLink::Decision> out;
  for (int i = 0; i < n; ++i) out.push_back(link.offer(i * 500 * kUs, 50));
  return out;
}

bool same(const std::vector<ImpairedLink::Decision>& a,
          const std::vector<ImpairedLink::Decision>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const auto& x, const auto& y) {
    return x.copies == y.copies && (x.copies == 0 || x.delivery_ns[0] == y.delivery_ns[0]) &&
           x.reordered == y.reordered;
  });
}

}  // namespace

TEST(ImpairedLink, SameSeedSameDecisionsOtherSeedOrNameDiffers) {
  const ImpairmentConfig cfg = everything();
  EXPECT_TRUE(same(run(cfg, 42, "a"), run(cfg, 42, "a")));
  EXPECT_FALSE(same(run(cfg, 42, "a"), run(cfg, 43, "a")));
  EXPECT_FALSE(same(run(cfg, 42, "a"), run(cfg, 42, "b")));
}

TEST(ImpairedLink, EffectsDrawFromSeparateStreams) {
  // Turning duplication and reordering off leaves the loss pattern and (for messages that
  // were not reordered) the delivery times unchanged: paired comparisons across configs.
  const ImpairmentConfig cfg = everything();
  ImpairmentConfig fewer = cfg;
  fewer.duplicate = 0;
  fewer.reorder = 0;
  fewer.rate_bps = 0;
  ImpairmentConfig base = cfg;
  base.rate_bps = 0;
  const auto a = run(base, 42, "a"), b = run(fewer, 42, "a");
  int compared = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].copies == 0, b[i].copies == 0) << "offer " << i;
    if (a[i].copies == 0 || a[i].delivery_ns[0] == static_cast<std::int64_t>(i) * 500 * kUs) {
      continue;  // dropped, or reordered in `a` (sent without delay)
    }
    EXPECT_EQ(a[i].delivery_ns[0], b[i].delivery_ns[0]) << "offer " << i;
    ++compared;
  }
  EXPECT_GT(compared, 3000);
}

TEST(ImpairedLink, CountersAreConsistent) {
  ImpairedLink link(everything(), 9, "a");
  for (int i = 0; i < 20'000; ++i) {
    const std::int64_t t = i * 100 * kUs;
    const auto d = link.offer(t, 20);
    for (int c = 0; c < d.copies; ++c) ASSERT_GE(d.delivery_ns[static_cast<std::size_t>(c)], t);
  }
  const LinkCounters& c = link.counters();
  EXPECT_EQ(c.sent, 20'000u);
  EXPECT_EQ(c.sent, c.dropped + c.delivered - c.duplicated);
  EXPECT_GT(c.dropped, 0u);
  EXPECT_GT(c.duplicated, 0u);
  EXPECT_GT(c.reordered, 0u);
}

TEST(ImpairedLink, OfferDoesNotAllocate) {
  ImpairedLink link(everything(), 9, "a");
  const long before = g_allocations.load();
  std::int64_t sink = 0;
  for (int i = 0; i < 100'000; ++i) sink += link.offer(i * 100 * kUs, 20).delivery_ns[0];
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_NE(sink, 0);
  std::vector<ImpairedLink::Decision> control;  // the counter does see allocations
  control.reserve(16);
  EXPECT_GT(g_allocations.load(), before) << control.data();
}

TEST(ImpairmentConfig, ValidateNamesTheField) {
  auto message = [](void (*edit)(ImpairmentConfig&)) -> std::string {
    ImpairmentConfig cfg;
    edit(cfg);
    try {
      cfg.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_EQ(message([](ImpairmentConfig&) {}), "accepted");
  EXPECT_EQ(message([](ImpairmentConfig& c) { c.loss = 1.5; }), "loss must be in [0, 1], got 1.5");
  EXPECT_EQ(message([](ImpairmentConfig& c) { c.loss = 1.0; }), "accepted");
  auto names = [&](void (*edit)(ImpairmentConfig&), const std::string& field) {
    const std::string m = message(edit);
    EXPECT_EQ(m.rfind(field + " must", 0), 0u) << m;
  };
  names([](ImpairmentConfig& c) { c.delay_s = -1e-3; }, "delay_s");
  names([](ImpairmentConfig& c) { c.delay_s = std::nan(""); }, "delay_s");
  names([](ImpairmentConfig& c) { c.jitter_s = -1; }, "jitter_s");
  names([](ImpairmentConfig& c) { c.late_after_s = INFINITY; }, "late_after_s");
  names([](ImpairmentConfig& c) { c.duplicate = -0.1; }, "duplicate");
  names([](ImpairmentConfig& c) { c.reorder = 2; }, "reorder");
  names([](ImpairmentConfig& c) { c.rate_bps = -5; }, "rate_bps");
  names([](ImpairmentConfig& c) { c.rate_bps = 0.5; }, "rate_bps");
  names([](ImpairmentConfig& c) { c.burst = GilbertElliott{1.2, 1, 0, 1}; }, "burst.p_good_bad");
  names([](ImpairmentConfig& c) { c.burst = GilbertElliott{0, -1, 0, 1}; }, "burst.p_bad_good");
  names([](ImpairmentConfig& c) { c.burst = GilbertElliott{0, 1, 3, 1}; }, "burst.loss_good");
  names([](ImpairmentConfig& c) { c.burst = GilbertElliott{0, 1, 0, 1.01}; }, "burst.loss_bad");
  ImpairmentConfig bad;
  bad.loss = -0.5;
  EXPECT_THROW(ImpairedLink(bad, 1, "a"), std::invalid_argument);  // the constructor validates
}
