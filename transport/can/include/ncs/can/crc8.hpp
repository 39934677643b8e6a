// CRC-8 SAE J1850 (polynomial 0x1D, start 0xFF, final XOR 0xFF), the CRC of AUTOSAR E2E P1.
#pragma once

#include <cstdint>
#include <span>

namespace ncs::can {

/// CRC-8 SAE J1850 of `bytes`; the check value of "123456789" is 0x4B.
std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes);

/// Continues a CRC: pass the previous result as `crc` (the start value is folded in).
std::uint8_t crc8_sae_j1850_update(std::uint8_t crc, std::span<const std::uint8_t> bytes);

}  // namespace ncs::can
