// CRC-8 SAE J1850 through Boost.CRC (header-only), instead of a table of our own.
#include "ncs/can/crc8.hpp"

#include <boost/crc.hpp>

namespace ncs::can {

namespace {

// Polynomial 0x1D, initial register 0xFF, final XOR 0xFF, neither input nor output reflected.
using Crc8SaeJ1850 = boost::crc_optimal<8, 0x1D, 0xFF, 0xFF, false, false>;

std::uint8_t compute(Crc8SaeJ1850 crc, std::span<const std::uint8_t> bytes) {
  crc.process_bytes(bytes.data(), bytes.size());
  return static_cast<std::uint8_t>(crc.checksum());
}

}  // namespace

std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) {
  return compute(Crc8SaeJ1850{}, bytes);
}

std::uint8_t crc8_sae_j1850_update(std::uint8_t crc, std::span<const std::uint8_t> bytes) {
  // AUTOSAR Crc_CalculateCRC8 with IsFirstCall = false: undo the final XOR, go on, redo it.
  return compute(Crc8SaeJ1850(static_cast<std::uint8_t>(crc ^ 0xFF)), bytes);
}

}  // namespace ncs::can
