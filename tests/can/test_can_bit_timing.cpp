// The frame bit-length model against ISO 11898-1 field sizes and REFERENCE.md §5.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <string>

#include "ncs/can/bit_timing.hpp"
#include "ncs/core/impaired_link.hpp"

using namespace ncs::can;

TEST(BitTiming, ClassicEightBytesIs111To135Bits) {
  EXPECT_EQ(frame_bits(8, false, Stuffing::kNone), 111u);
  EXPECT_EQ(frame_bits(8, false, Stuffing::kWorstCase), 135u);
  EXPECT_EQ(frame_bits(0, false, Stuffing::kNone), 47u);
  EXPECT_EQ(frame_bits(0, false, Stuffing::kWorstCase), 55u);
}

TEST(BitTiming, FdFieldSizes) {
  // 22 header bits + data + stuff count 4 + CRC-17/21 + fixed stuff bits 6/7 + 13 trailer.
  EXPECT_EQ(frame_bits(8, true, Stuffing::kNone), 22u + 64 + 4 + 17 + 6 + 13);
  EXPECT_EQ(frame_bits(64, true, Stuffing::kNone), 22u + 512 + 4 + 21 + 7 + 13);
  EXPECT_EQ(frame_bits(64, true, Stuffing::kWorstCase),
            22u + 512 + (22 + 512 - 1) / 4 + 4 + 21 + 7 + 13);
  EXPECT_THROW(frame_bits(9, true, Stuffing::kNone), std::invalid_argument);
  EXPECT_THROW(frame_bits(9, false, Stuffing::kNone), std::invalid_argument);
}

TEST(BitTiming, Crc15CatalogueCheckValue) {
  // CRC-15/CAN of "123456789" is 0x059E.
  const std::string s = "123456789";
  std::vector<std::uint8_t> bits;
  for (const char c : s)
    for (int i = 7; i >= 0; --i) bits.push_back(static_cast<std::uint8_t>((c >> i) & 1));
  EXPECT_EQ(crc15_can(bits.data(), bits.size()), 0x059E);
}

TEST(BitTiming, ExactStuffingOfAllZeroFrame) {
  // id 0, DLC 8, data zero: SOF..r0 are 15 dominant bits (3 stuff bits, one per 5 since each
  // stuff bit is recessive), DLC 1000, then 3 + 2 zeros (1 stuff bit) and 62 zeros (12): 16,
  // plus 0..4 in the 15-bit CRC.
  Frame f;
  f.id = 0;
  f.len = 8;
  const auto bits = frame_bits(f, Stuffing::kExact);
  EXPECT_GE(bits, 111u + 16u);
  EXPECT_LE(bits, 111u + 16u + 4u);
}

TEST(BitTiming, ExactStuffingOfAlternatingBitsIsMinimal) {
  Frame f;
  f.id = 0x555;  // 101 0101 0101
  f.len = 8;
  for (auto& b : f.data) b = 0x55;
  const auto bits = frame_bits(f, Stuffing::kExact);
  EXPECT_LE(bits, 111u + 4u);  // only the header zeros and the CRC can make runs of five
  EXPECT_GE(bits, 111u);
}

RC_GTEST_PROP(BitTiming, ExactLiesBetweenNoneAndWorstCase,
              (std::uint16_t id, std::uint8_t len, bool fd)) {
  Frame f;
  f.id = id & 0x7FF;
  f.fd = fd;
  f.len = fd ? fd_length_for(len % 65) : static_cast<std::uint8_t>(len % 9);
  for (std::size_t i = 0; i < f.len; ++i) f.data[i] = *rc::gen::arbitrary<std::uint8_t>();
  const auto exact = frame_bits(f, Stuffing::kExact);
  RC_ASSERT(exact >= frame_bits(f, Stuffing::kNone));
  RC_ASSERT(exact <= frame_bits(f, Stuffing::kWorstCase));
}

// REFERENCE.md §5: 500 kbit/s carries about 3,700-4,500 8-byte frames a second. Through the
// project's link rate cap (ImpairedLink), offering far more than the bus can take.
TEST(BitTiming, RateCapAt500kbitMatchesReference) {
  for (const auto stuffing : {Stuffing::kNone, Stuffing::kWorstCase}) {
    ncs::ImpairmentConfig cfg;
    cfg.rate_bps = 500'000;
    ncs::ImpairedLink link(cfg, 1, "can");
    const auto bits = frame_bits(8, false, stuffing);
    std::int64_t last = 0;
    const int frames = 10'000;
    for (int i = 0; i < frames; ++i)
      last = link.offer_bits(i * 10'000, bits).delivery_ns[0];  // 100 kframe/s offered
    const double rate = frames / (static_cast<double>(last) * 1e-9);
    const double expected = stuffing == Stuffing::kNone ? 4505.0 : 3704.0;
    EXPECT_NEAR(rate, expected, 0.10 * expected);
    EXPECT_GE(rate, 3700 * 0.9);
    EXPECT_LE(rate, 4500 * 1.1);
  }
}
