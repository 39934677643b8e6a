// The one SplitMix64 behind every seed: its published first output, and the values the three
// former copies gave (derive_seed, the watermark's counter bits, the MEWMA path seeds), so the
// random streams of every run stay bit-identical.
#include <gtest/gtest.h>

#include "ncs/core/random.hpp"
#include "ncs/core/splitmix.hpp"
#include "ncs/core/watermark.hpp"

using ncs::derive_seed;
using ncs::kGoldenGamma;
using ncs::mix64;
using ncs::splitmix64;

TEST(Seeding, SplitMix64FromZeroGivesThePublishedFirstOutput) {
  static_assert(splitmix64(0) == 0xe220a8397b1dcdafull);
  EXPECT_EQ(splitmix64(0), 0xe220a8397b1dcdafull);
}

TEST(Seeding, DeriveSeedKeepsItsValues) {
  EXPECT_EQ(derive_seed(1, "plant.noise"), 0x0714178fdae438e3ull);
  EXPECT_EQ(derive_seed(42, ""), 0x0fdce4e87e609476ull);
  EXPECT_EQ(derive_seed(0, "attacker"), 0x26dc3fba0b369f00ull);
}

TEST(Seeding, TheWatermarkKeepsItsExcitation) {
  // e_3 for seed 7, σ = 0.5, two inputs: Box–Muller on the counter bits, to the bit.
  const ncs::Vector e = ncs::WatermarkGenerator(7, 0.5, 2).excitation(3);
  ASSERT_EQ(e.size(), 2);
  EXPECT_EQ(e(0), 0x1.70fe4097954a0p-2);
  EXPECT_EQ(e(1), 0x1.5ef86a1f8268cp-2);
}

TEST(Seeding, TheMewmaPathSeedsKeepTheirValues) {
  // The MEWMA calibration's seed of path 5 (estimator/src/detectors.cpp).
  EXPECT_EQ(mix64(0x6d65776d61ull ^ (5 * kGoldenGamma)), 0x4e31a35ff5810cd4ull);
}
