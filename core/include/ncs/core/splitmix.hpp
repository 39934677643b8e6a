// SplitMix64 (Steele, Lea and Flood, 2014): the one mixing function every seed derivation uses.
#pragma once

#include <cstdint>

namespace ncs {

/// The golden-ratio increment of SplitMix64's state, 2^64 / φ.
inline constexpr std::uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ull;

/// SplitMix64's finaliser: a bijection of 64-bit words in which every output bit depends on
/// every input bit, so nearby seeds give unrelated streams.
constexpr std::uint64_t mix64(std::uint64_t z) noexcept {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/// The output of one SplitMix64 step from state `x`: mix64(x + kGoldenGamma).
constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept { return mix64(x + kGoldenGamma); }

}  // namespace ncs
