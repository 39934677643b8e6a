// The CAN wire format: round trips, saturation and NaN, k reconstruction across wrap-around,
// E2E and SecOC rejection (bad CRC, forged MAC, replay), reassembly and bad frames.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "ncs/can/codec.hpp"
#include "ncs/can/crc8.hpp"
#include "ncs/core/sample_clock.hpp"

using namespace ncs;
using namespace ncs::can;
using transport::header_of;
using transport::LinkMessage;
using transport::SampleKind;
using transport::SampleShape;

namespace {

constexpr std::int64_t kPeriod = 10'000'000;  // 10 ms
const SampleShape kCartPole{4, 1, 2};

AesKey test_key() {
  AesKey k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(0x10 + i);
  return k;
}

CanLinkConfig config(bool fd, CanProtection p, std::uint32_t base = 0x110) {
  CanLinkConfig c;
  c.fd = fd;
  c.protection = p;
  c.base_id = base;
  c.data_id = base;
  return c;
}

SensorSample sensor_sample(std::uint64_t k, double y0 = 0.125, double y1 = -1.5, double u = 7.25) {
  SensorSample s;
  s.header.k = k;
  s.header.t_ns = static_cast<std::int64_t>(k) * kPeriod;
  s.header.flags = kFlagSaturated | kFlagAlarm;
  s.y = Vector{{y0, y1}};
  s.u_applied = Vector{{u}};
  return s;
}

// The decoder's last completed sample, as the link's sample type.
template <class S>
const S& decoded(const Decoder& decoder) {
  return std::get<S>(decoder.sample().sample);
}

struct Pair {
  Encoder enc;
  Decoder dec;
  Pair(const CanLinkConfig& c, SampleKind kind, SampleShape shape = kCartPole)
      : enc(LinkLayout(c, kind, shape),
            c.protection == CanProtection::kSecoc ? std::optional(test_key()) : std::nullopt),
        dec(LinkLayout(c, kind, shape), kPeriod,
            c.protection == CanProtection::kSecoc ? std::optional(test_key()) : std::nullopt) {}
  // Feeds every frame, with the receiver's clock bound `now_ns` when given; returns the last
  // verdict.
  FrameVerdict feed(const std::vector<Frame>& frames,
                    std::optional<std::int64_t> now_ns = std::nullopt) {
    FrameVerdict v = FrameVerdict::kPartial;
    for (const auto& f : frames) v = dec.accept(f, now_ns);
    return v;
  }
};

}  // namespace

TEST(CanCodec, LayoutOfTheCartPoleLinks) {
  const auto c = config(false, CanProtection::kNone);
  EXPECT_EQ(LinkLayout(c, SampleKind::kSensor, kCartPole).frames(), 2);     // flags+y0 | y1 u
  EXPECT_EQ(LinkLayout(c, SampleKind::kEstimate, kCartPole).frames(), 3);   // flags+x0 | x1 x2 | x3
  EXPECT_EQ(LinkLayout(c, SampleKind::kActuation, kCartPole).frames(), 1);  // flags+u
  const auto fd = config(true, CanProtection::kNone);
  const LinkLayout est(fd, SampleKind::kEstimate, kCartPole);
  EXPECT_EQ(est.frames(), 1);
  EXPECT_EQ(est.length(0), 24);  // 8 + 4 * 4
  const LinkLayout big(fd, SampleKind::kEstimate, SampleShape{20, 1, 1});
  EXPECT_EQ(big.frames(), 2);
  EXPECT_EQ(big.length(0), 64);
  EXPECT_EQ(big.length(1), 32);  // 8 + 4 * 6 = 32
  EXPECT_THROW(LinkLayout(c, SampleKind::kEstimate, SampleShape{40, 1, 1}), std::invalid_argument);
}

TEST(CanCodec, ClassicRoundTripIsQuantisedToScale) {
  for (const auto p : {CanProtection::kNone, CanProtection::kE2e, CanProtection::kSecoc}) {
    Pair link(config(false, p), SampleKind::kSensor);
    const auto frames = link.enc.encode(sensor_sample(200, 0.1234, -1.5, 7.2506));
    ASSERT_EQ(frames.size(), 2u);
    EXPECT_EQ(frames[0].id, 0x110u);
    EXPECT_EQ(frames[1].id, 0x111u);
    EXPECT_EQ(frames[0].len, 8);
    EXPECT_EQ(frames[0].data[0], 200);
    ASSERT_EQ(link.feed(frames), FrameVerdict::kSample) << static_cast<int>(p);
    const auto& s = decoded<SensorSample>(link.dec);
    EXPECT_EQ(s.header.k, 200u);
    EXPECT_EQ(s.header.t_ns, 200 * kPeriod);
    EXPECT_EQ(s.header.flags, kFlagSaturated | kFlagAlarm);
    EXPECT_NEAR(s.y(0), 0.123, 1e-12);
    EXPECT_NEAR(s.y(1), -1.5, 1e-12);
    EXPECT_NEAR(s.u_applied(0), 7.251, 1e-12);
  }
}

TEST(CanCodec, FdRoundTripIsFloat32) {
  for (const auto p : {CanProtection::kNone, CanProtection::kE2e, CanProtection::kSecoc}) {
    Pair link(config(true, p, 0x1A0), SampleKind::kEstimate);
    EstimateSample s;
    s.header.k = 77;
    s.x_hat = Vector{{1.0 / 3.0, -2e5, 1e-7, 42.0}};
    const auto frames = link.enc.encode(s);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_TRUE(frames[0].fd);
    ASSERT_EQ(link.feed(frames), FrameVerdict::kSample);
    for (int i = 0; i < 4; ++i)
      EXPECT_EQ(decoded<EstimateSample>(link.dec).x_hat(i),
                static_cast<double>(static_cast<float>(s.x_hat(i))));
  }
}

RC_GTEST_PROP(CanCodec, ClassicRoundTripWithinHalfAStep,
              (std::int16_t r0, std::int16_t r1, std::uint32_t k)) {
  Pair link(config(false, CanProtection::kE2e), SampleKind::kSensor);
  const double scale = 1e-3;
  const double y0 = std::max<int>(r0, -32767) * scale + 0.0004,
               y1 = std::max<int>(r1, -32767) * scale;
  const auto frames = link.enc.encode(sensor_sample(k % 200, y0, y1, 1.0));
  RC_ASSERT(link.feed(frames) == FrameVerdict::kSample);
  RC_ASSERT(std::abs(decoded<SensorSample>(link.dec).y(0) - y0) <= scale / 2 + 1e-12);
  RC_ASSERT(std::abs(decoded<SensorSample>(link.dec).y(1) - y1) <= 1e-12);
}

TEST(CanCodec, Int16SaturatesAndReservesNaN) {
  bool saturated = false;
  EXPECT_EQ(encode_int16(1e9, 1e-3, saturated), 32767);
  EXPECT_TRUE(saturated);
  EXPECT_EQ(encode_int16(-1e9, 1e-3, saturated), -32767);  // never the NaN code
  EXPECT_TRUE(saturated);
  EXPECT_EQ(encode_int16(std::numeric_limits<double>::infinity(), 1e-3, saturated), 32767);
  EXPECT_TRUE(saturated);
  EXPECT_EQ(encode_int16(std::nan(""), 1e-3, saturated), kInt16Nan);
  EXPECT_FALSE(saturated);
  EXPECT_EQ(encode_int16(32.767, 1e-3, saturated), 32767);
  EXPECT_FALSE(saturated);
  EXPECT_TRUE(std::isnan(decode_int16(kInt16Nan, 1e-3)));
  EXPECT_DOUBLE_EQ(decode_int16(-32767, 1e-3), -32.767);

  // Through the codec: a saturated u arrives clipped and is counted at the sender; NaN is
  // encoded faithfully and the receiver refuses the sample as malformed.
  Pair link(config(false, CanProtection::kNone), SampleKind::kSensor);
  ASSERT_EQ(link.feed(link.enc.encode(sensor_sample(1, 0.0, 0.0, 99.0))), FrameVerdict::kSample);
  EXPECT_DOUBLE_EQ(decoded<SensorSample>(link.dec).u_applied(0), 32.767);
  EXPECT_EQ(link.enc.saturated(), 1u);
  EXPECT_EQ(link.feed(link.enc.encode(sensor_sample(2, std::nan(""), 0.0, 0.0))),
            FrameVerdict::kMalformed);
}

TEST(CanCodec, FdNaNSampleIsMalformed) {
  Pair link(config(true, CanProtection::kNone), SampleKind::kActuation);
  ActuationSample s;
  s.header.k = 5;
  s.u = Vector{{std::numeric_limits<double>::quiet_NaN()}};
  EXPECT_EQ(link.feed(link.enc.encode(s)), FrameVerdict::kMalformed);
}

TEST(CanCodec, ReconstructKNearestToReference) {
  EXPECT_EQ(reconstruct_k(5, -1), 5);
  EXPECT_EQ(reconstruct_k(0, 255), 256);    // wrap forward
  EXPECT_EQ(reconstruct_k(255, 256), 255);  // one back across the wrap
  EXPECT_EQ(reconstruct_k(3, 1000), 1027);  // 1000 = 3*256 + 232: +27
  EXPECT_EQ(reconstruct_k(200, 1000), 968);
  EXPECT_EQ(reconstruct_k(250, 3), 250);  // never negative
  for (std::int64_t ref = 0; ref < 5000; ref += 37)
    for (int d = -128; d <= 127; ++d)
      if (ref + d >= 0) {
        EXPECT_EQ(reconstruct_k(static_cast<std::uint8_t>((ref + d) & 0xFF), ref), ref + d);
      }
}

TEST(CanCodec, AFreshReceiverTakesTheFirstSeqAsK) {
  // Only the low 8 bits travel: a receiver that starts after sample 255 is 256·j behind and,
  // with secoc, cannot authenticate (docs/can.md: receivers start with the run).
  Pair link(config(false, CanProtection::kNone), SampleKind::kActuation);
  ActuationSample s;
  s.u = Vector{{1.0}};
  s.header.k = 300;
  ASSERT_EQ(link.feed(link.enc.encode(s)), FrameVerdict::kSample);
  EXPECT_EQ(header_of(link.dec.sample().sample).k, 44u);
  Pair secured(config(false, CanProtection::kSecoc), SampleKind::kActuation);
  EXPECT_EQ(secured.feed(secured.enc.encode(s)), FrameVerdict::kAuthFailed);
  // With its clock (here: sample 300's instant) the resync finds the full counter.
  EXPECT_EQ(secured.feed(secured.enc.encode(s), 300 * kPeriod), FrameVerdict::kSample);
  EXPECT_EQ(header_of(secured.dec.sample().sample).k, 300u);
  EXPECT_EQ(secured.dec.resyncs(), 1u);
}

TEST(CanCodec, CounterWrapsAroundOverManySamples) {
  for (const auto p : {CanProtection::kNone, CanProtection::kE2e, CanProtection::kSecoc}) {
    Pair link(config(false, p), SampleKind::kEstimate);
    for (std::uint64_t k = 0; k < 1000; k += (k % 7 == 0 ? 3 : 1)) {  // with gaps (lost samples)
      EstimateSample s;
      s.header.k = k;
      s.x_hat = Vector{{1.0, 2.0, 3.0, static_cast<double>(k % 30)}};
      ASSERT_EQ(link.feed(link.enc.encode(s)), FrameVerdict::kSample) << k;
      ASSERT_EQ(header_of(link.dec.sample().sample).k, k);
    }
  }
}

TEST(CanCodec, E2eRejectsCorruptionAndRepeats) {
  Pair link(config(false, CanProtection::kE2e), SampleKind::kActuation);
  ActuationSample s;
  s.header.k = 10;
  s.u = Vector{{1.5}};
  auto frames = link.enc.encode(s);
  // The CRC is CRC-8 SAE J1850 over data id (low, high), SEQ, then bytes 2..7.
  const std::uint8_t covered[] = {0x10,
                                  0x01,
                                  frames[0].data[0],
                                  frames[0].data[2],
                                  frames[0].data[3],
                                  frames[0].data[4],
                                  frames[0].data[5],
                                  frames[0].data[6],
                                  frames[0].data[7]};
  EXPECT_EQ(frames[0].data[1], crc8_sae_j1850(covered));
  for (std::size_t byte = 0; byte < 8; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      Frame bad = frames[0];
      bad.data[byte] ^= static_cast<std::uint8_t>(1u << bit);
      const auto v = link.dec.accept(bad);
      EXPECT_TRUE(v == FrameVerdict::kBadCrc || v == FrameVerdict::kMalformed)
          << byte << ":" << bit;
    }
  }
  EXPECT_EQ(link.feed(frames), FrameVerdict::kSample);
  EXPECT_EQ(link.feed(frames), FrameVerdict::kRepeated);  // same counter again
  // A different data id (another link's frames on this id) fails the CRC.
  auto other = config(false, CanProtection::kE2e);
  other.data_id = 0x222;
  Pair wrong(other, SampleKind::kActuation);
  s.header.k = 11;
  EXPECT_EQ(link.feed(wrong.enc.encode(s)), FrameVerdict::kBadCrc);
}

TEST(CanCodec, SecocRejectsForgeriesAndReplays) {
  Pair link(config(false, CanProtection::kSecoc), SampleKind::kSensor);
  std::vector<std::vector<Frame>> genuine;
  for (std::uint64_t k = 0; k < 300; ++k) {
    genuine.push_back(link.enc.encode(sensor_sample(k)));
    ASSERT_EQ(link.feed(genuine.back()), FrameVerdict::kSample);
  }
  // Replays of genuine frames: authentic, but not fresh.
  EXPECT_EQ(link.dec.accept(genuine[299][0]), FrameVerdict::kNotFresh);
  EXPECT_EQ(link.dec.accept(genuine[250][1]), FrameVerdict::kNotFresh);
  // A genuine frame of another key (an attacker with its own key) is forged.
  AesKey other_key = test_key();
  other_key[0] ^= 1;
  Encoder attacker(LinkLayout(config(false, CanProtection::kSecoc), SampleKind::kSensor, kCartPole),
                   other_key);
  EXPECT_EQ(link.dec.accept(attacker.encode(sensor_sample(300))[0]), FrameVerdict::kAuthFailed);
  // Random forgeries with plausible SEQ: P(one of 20000 passes a 24-bit MAC) = 0.12 %; the
  // seed is fixed, so this outcome is deterministic.
  std::mt19937 rng(7);
  int rejected = 0;
  for (int i = 0; i < 20000; ++i) {
    Frame f = genuine[0][static_cast<std::size_t>(i % 2)];
    for (std::size_t b = 1; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
    f.data[0] = static_cast<std::uint8_t>(300 + rng() % 100);
    if (link.dec.accept(f) == FrameVerdict::kAuthFailed) ++rejected;
  }
  EXPECT_EQ(rejected, 20000);
  // The receiver is not disturbed: the next genuine sample passes.
  EXPECT_EQ(link.feed(link.enc.encode(sensor_sample(300))), FrameVerdict::kSample);
  // A tampered payload byte fails even with the right MAC bytes.
  auto next = link.enc.encode(sensor_sample(301));
  next[1].data[5] ^= 0x01;
  EXPECT_EQ(link.dec.accept(next[0]), FrameVerdict::kPartial);
  EXPECT_EQ(link.dec.accept(next[1]), FrameVerdict::kAuthFailed);
}

TEST(CanCodec, SecocMacCoversFullFreshness) {
  // Two samples 256 apart have the same SEQ and payload; the MAC differs (full FV inside).
  Pair link(config(false, CanProtection::kSecoc), SampleKind::kActuation);
  ActuationSample s;
  s.u = Vector{{1.0}};
  s.header.k = 5;
  const auto a = link.enc.encode(s);
  s.header.k = 5 + 256;
  const auto b = link.enc.encode(s);
  EXPECT_EQ(a[0].data[0], b[0].data[0]);
  EXPECT_NE(std::vector<std::uint8_t>(a[0].data.begin() + 1, a[0].data.begin() + 4),
            std::vector<std::uint8_t>(b[0].data.begin() + 1, b[0].data.begin() + 4));
}

TEST(CanCodec, BadFramesAreClassified) {
  Pair link(config(false, CanProtection::kNone), SampleKind::kSensor);
  auto frames = link.enc.encode(sensor_sample(1));
  Frame f = frames[0];
  f.id = 0x112;  // in the block, but the sensor uses two ids
  EXPECT_EQ(link.dec.accept(f), FrameVerdict::kUnknownId);
  f.id = 0x300;
  EXPECT_EQ(link.dec.accept(f), FrameVerdict::kUnknownId);
  f = frames[0];
  f.len = 7;
  EXPECT_EQ(link.dec.accept(f), FrameVerdict::kWrongLength);
  f = frames[0];
  f.fd = true;
  EXPECT_EQ(link.dec.accept(f), FrameVerdict::kWrongLength);
  f = frames[0];
  f.data[2] = 1;  // AUTH bytes must be zero without protection
  EXPECT_EQ(link.dec.accept(f), FrameVerdict::kMalformed);
  f = frames[1];
  EXPECT_EQ(link.dec.accept(f), FrameVerdict::kPartial);
  // Actuation has one element: frame 0's e0 only; estimate's last frame pads with NaN code.
  Pair est(config(false, CanProtection::kNone), SampleKind::kEstimate);
  EstimateSample e;
  e.header.k = 4;
  e.x_hat = Vector{{1.0, 2.0, 3.0, 4.0}};
  auto ef = est.enc.encode(e);
  EXPECT_EQ(static_cast<std::int16_t>(ef[2].data[6] | (ef[2].data[7] << 8)), kInt16Nan);
  ef[2].data[7] = 0;  // padding 0x8000 -> 0x0000
  EXPECT_EQ(est.feed(ef), FrameVerdict::kMalformed);
}

TEST(CanCodec, IncompleteSamplesAreCountedWhenANewerOneStarts) {
  Pair link(config(false, CanProtection::kNone), SampleKind::kEstimate);
  EstimateSample e;
  e.x_hat = Vector{{1.0, 2.0, 3.0, 4.0}};
  e.header.k = 1;
  auto first = link.enc.encode(e);
  e.header.k = 2;
  auto second = link.enc.encode(e);
  EXPECT_EQ(link.dec.accept(first[0]), FrameVerdict::kPartial);
  EXPECT_EQ(link.dec.accept(first[1]), FrameVerdict::kPartial);
  EXPECT_EQ(link.feed(second), FrameVerdict::kSample);  // first[2] was lost
  EXPECT_EQ(link.dec.incomplete(), 1u);
  EXPECT_EQ(header_of(link.dec.sample().sample).k, 2u);
  // A duplicate of a whole sample (no protection) is delivered again, as LCM would.
  EXPECT_EQ(link.feed(second), FrameVerdict::kSample);
}

TEST(CanCodec, EncodeRefusesWrongSizes) {
  Encoder enc(LinkLayout(config(false, CanProtection::kNone), SampleKind::kSensor, kCartPole),
              std::nullopt);
  SensorSample s = sensor_sample(1);
  s.u_applied = Vector();
  EXPECT_THROW(enc.encode(s), std::invalid_argument);
  EXPECT_THROW(
      Encoder(LinkLayout(config(false, CanProtection::kSecoc), SampleKind::kSensor, kCartPole),
              std::nullopt),
      std::invalid_argument);
}

// ---- SecOC freshness resync (docs/can.md "Freshness resync") ----

namespace {

// The oracle for the resync candidates: every k in (last, latest] with the low bits seq,
// enumerated one by one, newest first, the first `max_count`.
std::vector<std::int64_t> candidates_by_enumeration(std::uint8_t seq, std::int64_t last,
                                                    std::int64_t latest, int max_count) {
  std::vector<std::int64_t> out;
  for (std::int64_t k = latest; k > last && k >= 0 && static_cast<int>(out.size()) < max_count; --k)
    if ((k & 0xFF) == seq) out.push_back(k);
  return out;
}

// Extra MAC checks the resync makes for a frame with low bits `seq` that fails the nearest
// value: the oracle's candidates other than the nearest one.
std::uint64_t extra_checks(std::uint8_t seq, std::int64_t last, std::int64_t latest) {
  const std::int64_t nearest = reconstruct_k(seq, last);
  std::uint64_t n = 0;
  for (const auto c : candidates_by_enumeration(seq, last, latest, kMaxResyncCandidates))
    if (c != nearest) ++n;
  return n;
}

// Feeds sample k of a secoc sensor link at the receiver clock bound (k + lead)·Ts, the way a
// receiver that opened its link `lead` samples before the run's start sees it.
FrameVerdict feed_at(Pair& link, std::uint64_t k, std::int64_t lead) {
  return link.feed(link.enc.encode(sensor_sample(k)),
                   (static_cast<std::int64_t>(k) + lead) * kPeriod);
}

}  // namespace

TEST(CanCodec, ResyncCandidatesAreTheValuesUpToTheClockNewestFirst) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20000; ++trial) {
    const auto seq = static_cast<std::uint8_t>(rng());
    const auto last = static_cast<std::int64_t>(rng() % 5000) - 1;  // -1: none accepted yet
    const auto latest = static_cast<std::int64_t>(rng() % 6000) - 2;
    const int max_count = 1 + static_cast<int>(rng() % kMaxResyncCandidates);
    std::int64_t got[kMaxResyncCandidates];
    const int n = resync_candidates(seq, last, latest, max_count, got);
    ASSERT_EQ(std::vector<std::int64_t>(got, got + n),
              candidates_by_enumeration(seq, last, latest, max_count))
        << "seq " << int{seq} << " last " << last << " latest " << latest;
  }
}

// The case: a 100 Hz SecOC link, 10 s (1000 samples) lost. Without the clock the
// receiver accepts none of the 700 samples after the outage; with it every one, the first one
// already, and the resync happens once per id (the sensor link has two).
TEST(CanCodec, SecocRecoversAfterATenSecondOutage) {
  const std::int64_t lead = 20;  // the receiver opened its link 0.2 s before the run's start
  Pair with_clock(config(false, CanProtection::kSecoc), SampleKind::kSensor);
  Pair without(config(false, CanProtection::kSecoc), SampleKind::kSensor);
  for (std::uint64_t k = 0; k < 200; ++k) {
    ASSERT_EQ(feed_at(with_clock, k, lead), FrameVerdict::kSample) << k;
    ASSERT_EQ(without.feed(without.enc.encode(sensor_sample(k))), FrameVerdict::kSample) << k;
  }
  int accepted = 0, accepted_without = 0;
  for (std::uint64_t k = 1200; k < 1900; ++k) {  // samples 200..1199 lost
    if (feed_at(with_clock, k, lead) == FrameVerdict::kSample &&
        header_of(with_clock.dec.sample().sample).k == k)
      ++accepted;
    else
      ADD_FAILURE() << "sample " << k << " refused after the outage";
    if (without.feed(without.enc.encode(sensor_sample(k))) == FrameVerdict::kSample)
      ++accepted_without;
  }
  EXPECT_EQ(accepted, 700);
  EXPECT_EQ(accepted_without, 0);  // the limit this resync removes
  EXPECT_EQ(with_clock.dec.resyncs(), 2u);
  // Frame 0 of sample 1200: candidates (199, 1221] newest first are 1200 itself (the nearest,
  // 944, is tried first and fails); frame 1 likewise: one extra MAC check each.
  EXPECT_EQ(with_clock.dec.resync_attempts(), 2u);
}

// The true limit: any outage length recovers at its first sample as long as the genuine
// counter lies within the 16 newest candidates below the receiver's clock bound, i.e. the
// bound (lead + kSampleClockSlack) is at most 16·256 − 1 samples ahead. Outages up to
// 10^6 samples (2.8 h at 100 Hz) are swept against leads on both sides of that limit.
TEST(CanCodec, SecocResyncReachesAnyOutageWithinTheClockLead) {
  constexpr std::int64_t kLimit = 256 * kMaxResyncCandidates - 1 - 1;  // largest lead: 4094
  for (const std::int64_t lead :
       {std::int64_t{0}, std::int64_t{1}, std::int64_t{127}, std::int64_t{128}, std::int64_t{255},
        std::int64_t{256}, std::int64_t{1000}, kLimit, kLimit + 1, std::int64_t{10000}}) {
    for (const std::uint64_t lost :
         {std::uint64_t{126}, std::uint64_t{127}, std::uint64_t{128}, std::uint64_t{255},
          std::uint64_t{256}, std::uint64_t{257}, std::uint64_t{1000}, std::uint64_t{4095},
          std::uint64_t{4096}, std::uint64_t{100000}, std::uint64_t{1000000}}) {
      Pair link(config(false, CanProtection::kSecoc), SampleKind::kActuation);
      ActuationSample s;
      s.u = Vector{{1.0}};
      // Past sample 255, where the nearest value has no "k is never negative" help.
      for (std::uint64_t k = 0; k < 1010; ++k) {
        s.header.k = k;
        ASSERT_EQ(link.feed(link.enc.encode(s), (static_cast<std::int64_t>(k) + lead) * kPeriod),
                  FrameVerdict::kSample);
      }
      s.header.k = 1010 + lost;
      const auto v =
          link.feed(link.enc.encode(s), (static_cast<std::int64_t>(s.header.k) + lead) * kPeriod);
      // Up to 126 lost the nearest value is right; beyond, only the resync within the lead.
      const bool expected = lost <= 126 || lead <= kLimit;
      EXPECT_EQ(v == FrameVerdict::kSample, expected) << "lead " << lead << ", " << lost << " lost";
      if (v == FrameVerdict::kSample) {
        EXPECT_EQ(header_of(link.dec.sample().sample).k, s.header.k);
      }
      EXPECT_LE(link.dec.resync_attempts(), static_cast<std::uint64_t>(kMaxResyncCandidates));
    }
  }
}

// After a resync the receiver is as strict as before: replays of frames from before and after
// the outage are refused, random forgeries all fail, and every extra MAC check a forgery
// caused is counted as the enumeration oracle predicts (so the forgery bound can be computed
// from the counters: P(some forgery passed) <= MACs checked · 2^-24).
TEST(CanCodec, ForgeriesAndReplaysAfterResyncStayRefused) {
  const std::int64_t lead = 20;
  Pair link(config(false, CanProtection::kSecoc), SampleKind::kSensor);
  std::vector<std::vector<Frame>> before, after;
  for (std::uint64_t k = 0; k < 300; ++k) {
    before.push_back(link.enc.encode(sensor_sample(k)));
    ASSERT_EQ(link.feed(before.back(), (static_cast<std::int64_t>(k) + lead) * kPeriod),
              FrameVerdict::kSample);
  }
  for (std::uint64_t k = 1300; k < 1310; ++k) {  // 1000 lost
    after.push_back(link.enc.encode(sensor_sample(k)));
    ASSERT_EQ(link.feed(after.back(), (static_cast<std::int64_t>(k) + lead) * kPeriod),
              FrameVerdict::kSample);
  }
  ASSERT_EQ(link.dec.resyncs(), 2u);
  const std::int64_t now = (1310 + lead) * kPeriod;  // the clock a while after sample 1309
  const std::int64_t latest = 1310 + lead + static_cast<std::int64_t>(kSampleClockSlack);
  std::uint64_t predicted = link.dec.resync_attempts();
  int accepted = 0, not_fresh = 0;
  for (const auto* frames : {&before, &after}) {
    for (const auto& sample : *frames) {
      for (const Frame& f : sample) {
        const auto v = link.dec.accept(f, now);
        if (v == FrameVerdict::kPartial || v == FrameVerdict::kSample) ++accepted;
        if (v == FrameVerdict::kNotFresh) ++not_fresh;
        if (v == FrameVerdict::kAuthFailed) predicted += extra_checks(f.data[0], 1309, latest);
      }
    }
  }
  EXPECT_EQ(accepted, 0);
  EXPECT_GE(not_fresh, 20);  // at least the 10 samples after the outage: authentic, not fresh
  std::mt19937 rng(5);
  int rejected = 0;
  const int forgeries = 20000;
  const std::uint64_t attempts_before = link.dec.resync_attempts();
  for (int i = 0; i < forgeries; ++i) {
    Frame f = after[0][static_cast<std::size_t>(i % 2)];
    for (std::size_t b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
    if (link.dec.accept(f, now) == FrameVerdict::kAuthFailed) ++rejected;
    predicted += extra_checks(f.data[0], 1309, latest);
  }
  // P(one of 20000 forgeries passes) = 20000 · 2^-24 = 0.12 % (the lead is under 128 samples,
  // so no extra candidate); the seed is fixed, so this outcome is deterministic.
  EXPECT_EQ(rejected, forgeries);
  EXPECT_EQ(link.dec.resync_attempts(), predicted);
  EXPECT_EQ(link.dec.resyncs(), 2u);
  const double checks =
      1.0 + static_cast<double>(link.dec.resync_attempts() - attempts_before) / forgeries;
  EXPECT_DOUBLE_EQ(checks, 1.0);
  std::printf("after resync, lead %lld samples: %.3f MAC checks per forged frame\n",
              static_cast<long long>(lead), checks);
  // The genuine stream goes on.
  EXPECT_EQ(feed_at(link, 1310, lead), FrameVerdict::kSample);
}

// During an outage the window between the last accepted value and the clock widens, and a
// forged frame costs more MAC checks, never more than 1 + kMaxResyncCandidates: measured at
// 10 s of silence on a 100 Hz link, at 41 s and at ten minutes; and with a lead of 200
// samples (2 s), where the window is wider than the nearest value reaches even without an
// outage.
TEST(CanCodec, ForgeryChanceDuringAnOutageIsBoundedByTheCandidateCap) {
  struct Case {
    std::int64_t silent, lead;
  };
  for (const Case c : {Case{0, 200}, Case{1000, 20}, Case{4100, 20}, Case{60000, 20}}) {
    Pair link(config(false, CanProtection::kSecoc), SampleKind::kSensor);
    for (std::uint64_t k = 0; k < 100; ++k)
      ASSERT_EQ(feed_at(link, k, c.lead), FrameVerdict::kSample);
    const std::int64_t now = (99 + c.silent + c.lead) * kPeriod;
    const std::int64_t latest = 99 + c.silent + c.lead + 1;
    std::mt19937 rng(static_cast<unsigned>(c.silent + 1));
    const int forgeries = 5000;
    int rejected = 0;
    std::uint64_t predicted = link.dec.resync_attempts();
    const std::uint64_t attempts_before = predicted;
    for (int i = 0; i < forgeries; ++i) {
      Frame f = link.enc.encode(sensor_sample(0))[static_cast<std::size_t>(i % 2)];
      for (std::size_t b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
      if (link.dec.accept(f, now) == FrameVerdict::kAuthFailed) ++rejected;
      predicted += extra_checks(f.data[0], 99, latest);
    }
    EXPECT_EQ(rejected, forgeries);
    EXPECT_EQ(link.dec.resync_attempts(), predicted);
    const double checks =
        1.0 + static_cast<double>(link.dec.resync_attempts() - attempts_before) / forgeries;
    EXPECT_LE(checks, 1.0 + kMaxResyncCandidates);
    std::printf(
        "%lld samples silent, lead %lld: %.2f MAC checks per forged frame, P(pass) <= %.3g\n",
        static_cast<long long>(c.silent), static_cast<long long>(c.lead), checks,
        checks * std::ldexp(1.0, -24));
  }
}

// What the docs say of links without a MAC: E2E cannot tell the candidates apart, so after
// 127 or more lost samples it refuses frames as repeated until the low bits come round, then
// takes k short by 256 (docs/can.md, docs/security.md: not resynced).
TEST(CanCodec, E2eAfterALongOutageTakesKShortByAMultipleOf256) {
  Pair link(config(false, CanProtection::kE2e), SampleKind::kActuation);
  ActuationSample s;
  s.u = Vector{{1.0}};
  for (std::uint64_t k = 0; k < 300; ++k) {
    s.header.k = k;
    ASSERT_EQ(link.feed(link.enc.encode(s), static_cast<std::int64_t>(k) * kPeriod),
              FrameVerdict::kSample);
  }
  int repeated = 0;
  for (std::uint64_t k = 300 + 1000; k < 300 + 1000 + 256; ++k) {  // 1000 lost
    s.header.k = k;
    const auto v = link.feed(link.enc.encode(s), static_cast<std::int64_t>(k) * kPeriod);
    if (v == FrameVerdict::kRepeated) {
      ++repeated;
      continue;
    }
    ASSERT_EQ(v, FrameVerdict::kSample) << k;
    EXPECT_EQ(header_of(link.dec.sample().sample).k, k - 1024) << k;
  }
  EXPECT_GT(repeated, 0);
  EXPECT_LE(repeated, 128);
}
