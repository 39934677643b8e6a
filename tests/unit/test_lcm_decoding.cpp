// Decoding no datagram can break: the crashing heartbeat, and every message type
// under random corruption of a valid encoding (each case decoded from its own exact-size
// heap buffer, so a read past the datagram is a real out-of-bounds read under ASan).
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <cstdint>
#include <cstring>
#include <limits>
#include <ncs/actuation_t.hpp>
#include <ncs/attack_t.hpp>
#include <ncs/control_t.hpp>
#include <ncs/estimate_t.hpp>
#include <ncs/filter_step_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <ncs/residual_t.hpp>
#include <ncs/sensor_t.hpp>
#include <ncs/truth_t.hpp>
#include <vector>

#include "ncs/transport/lcm_bus.hpp"

namespace {

using ncs::transport::decode_datagram;

template <class Msg>
std::vector<std::uint8_t> encoded(const Msg& m) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(out.data(), 0, static_cast<int>(out.size())), static_cast<int>(out.size()));
  return out;
}

void put_be32(std::vector<std::uint8_t>& b, std::size_t at, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i)
    b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(u >> (24 - 8 * i));
}

ncs::heartbeat_t heartbeat() {
  ncs::heartbeat_t hb;
  hb.process = "plant";
  hb.pid = 42;
  hb.state = ncs::heartbeat_t::RUNNING;
  hb.sent_ns = 7;
  hb.ncounters = 2;
  hb.counter_name = {"samples", "deadline_misses"};
  hb.counter = {1000, 3};
  return hb;
}

ncs::residual_t residual() {
  ncs::residual_t r;
  r.k = 5;
  r.t_ns = 50;
  r.sent_ns = 9;
  r.z = 1.5;
  r.nr = 2;
  r.r = {0.1, -0.2};
  r.ndet = 2;
  r.detector = {"chi2", "cusum"};
  r.statistic = {1.5, 0.3};
  r.threshold = {9.21, 5.0};
  r.alarm = {0, 0};
  return r;
}

TEST(LcmDecoding, TheNegativeStringLengthHeartbeatIsRefusedNotACrash) {
  // The datagram: a heartbeat whose process-name length is INT32_MIN.
  auto bytes = encoded(heartbeat());
  put_be32(bytes, 8, std::numeric_limits<std::int32_t>::min());  // after the fingerprint
  ncs::heartbeat_t out;
  EXPECT_FALSE(decode_datagram(bytes.data(), bytes.size(), out));
  put_be32(bytes, 8, 0);  // zero: not even the terminating NUL
  EXPECT_FALSE(decode_datagram(bytes.data(), bytes.size(), out));
  put_be32(bytes, 8, -1);
  EXPECT_FALSE(decode_datagram(bytes.data(), bytes.size(), out));
}

TEST(LcmDecoding, EveryStringLengthIsBoundedIncludingInsideArrays) {
  // residual_t's detector names: the first name's length field made negative.
  const auto good = encoded(residual());
  ncs::residual_t out;
  ASSERT_TRUE(decode_datagram(good.data(), good.size(), out));
  EXPECT_EQ(out.detector[1], "cusum");
  // Fingerprint 8, k t_ns sent_ns 24, z 8, nr 2, r 16, ndet 2: the first name's length at 60.
  auto bad = good;
  put_be32(bad, 60, -5);
  EXPECT_FALSE(decode_datagram(bad.data(), bad.size(), out));
  ncs::attack_t a{};  // lcm-gen's types do not initialise their fields
  a.k = 1;
  a.sent_ns = 2;
  a.link = "sensor";
  a.active = 1;
  a.tampered = 0;
  a.action = ncs::attack_t::FORWARD;
  a.ndelta = 0;
  auto attack = encoded(a);
  put_be32(attack, 8 + 16, std::numeric_limits<std::int32_t>::min());  // after k, sent_ns
  EXPECT_FALSE(decode_datagram(attack.data(), attack.size(), a));
}

TEST(LcmDecoding, TruncatedPaddedAndForeignDatagramsAreRefused) {
  const auto good = encoded(heartbeat());
  ncs::heartbeat_t hb;
  ASSERT_TRUE(decode_datagram(good.data(), good.size(), hb));
  EXPECT_EQ(hb.counter_name[1], "deadline_misses");
  for (std::size_t n = 0; n < good.size(); ++n) {
    std::vector<std::uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_FALSE(decode_datagram(cut.data(), cut.size(), hb)) << n << " bytes";
  }
  auto padded = good;
  padded.push_back(0);
  EXPECT_FALSE(decode_datagram(padded.data(), padded.size(), hb));
  ncs::residual_t r;
  EXPECT_FALSE(decode_datagram(good.data(), good.size(), r));  // another type's fingerprint
}

// Overwrites 1..8 random bytes (length fields included) of a valid encoding and decodes
// from an exact-size copy: decoding may succeed or fail, but must return, and a message it
// accepts re-encodes to a datagram of the same size.
template <class Msg>
void corrupt_and_decode(const Msg& valid) {
  const auto bytes = encoded(valid);
  auto damaged = bytes;
  const auto edits = *rc::gen::inRange(1, 9);
  for (int i = 0; i < edits; ++i) {
    const auto at = *rc::gen::inRange<std::size_t>(8, bytes.size());  // keep the fingerprint
    damaged[at] = *rc::gen::arbitrary<std::uint8_t>();
  }
  const auto keep = *rc::gen::inRange<std::size_t>(0, damaged.size() + 1);
  auto* exact = new std::uint8_t[keep == 0 ? 1 : keep];
  std::memcpy(exact, damaged.data(), keep);
  Msg out;
  const bool ok = decode_datagram(exact, keep, out);
  delete[] exact;
  if (ok) RC_ASSERT(static_cast<std::size_t>(out.getEncodedSize()) == keep);
}

RC_GTEST_PROP(LcmDecoding, CorruptHeartbeatsNeverCrash, ()) { corrupt_and_decode(heartbeat()); }
RC_GTEST_PROP(LcmDecoding, CorruptResidualsNeverCrash, ()) { corrupt_and_decode(residual()); }
RC_GTEST_PROP(LcmDecoding, CorruptAttacksNeverCrash, ()) {
  ncs::attack_t a{};
  a.k = 3;
  a.sent_ns = 4;
  a.active = 1;
  a.tampered = 1;
  a.action = ncs::attack_t::SPOOF;
  a.link = "actuation";
  a.ndelta = 1;
  a.delta = {0.5};
  corrupt_and_decode(a);
}
RC_GTEST_PROP(LcmDecoding, CorruptSamplesNeverCrash, ()) {
  ncs::sensor_t s{};
  s.ny = 2;
  s.y = {1.0, 2.0};
  s.nu = 1;
  s.u_applied = {0.5};
  corrupt_and_decode(s);
  ncs::estimate_t e{};
  e.nx = 2;
  e.x_hat = {1.0, 2.0};
  corrupt_and_decode(e);
  ncs::actuation_t u{};
  u.nu = 1;
  u.u = {3.0};
  corrupt_and_decode(u);
  ncs::truth_t t{};
  t.nx = 1;
  t.x = {1.0};
  t.nu = 1;
  t.u_applied = {0.0};
  t.ny = 1;
  t.y = {1.0};
  corrupt_and_decode(t);
  ncs::filter_step_t f{};
  f.nx = 2;
  f.x_prior = {1.0, 2.0};
  f.x_post = {1.0, 2.0};
  corrupt_and_decode(f);
  corrupt_and_decode(ncs::control_t{});
}

}  // namespace
