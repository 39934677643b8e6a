#include "ncs/can/crc8.hpp"

#include <array>

namespace ncs::can {

namespace {

constexpr std::array<std::uint8_t, 256> make_table() {
  std::array<std::uint8_t, 256> table{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned crc = i;
    for (int bit = 0; bit < 8; ++bit) crc = (crc & 0x80u) ? ((crc << 1) ^ 0x1Du) : (crc << 1);
    table[i] = static_cast<std::uint8_t>(crc);
  }
  return table;
}

constexpr auto kTable = make_table();

std::uint8_t raw_update(std::uint8_t reg, std::span<const std::uint8_t> bytes) {
  for (const std::uint8_t b : bytes) reg = kTable[static_cast<std::uint8_t>(reg ^ b)];
  return reg;
}

}  // namespace

std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) {
  return static_cast<std::uint8_t>(raw_update(0xFF, bytes) ^ 0xFF);
}

std::uint8_t crc8_sae_j1850_update(std::uint8_t crc, std::span<const std::uint8_t> bytes) {
  // AUTOSAR Crc_CalculateCRC8 with IsFirstCall = false: undo the final XOR, go on, redo it.
  return static_cast<std::uint8_t>(raw_update(static_cast<std::uint8_t>(crc ^ 0xFF), bytes) ^ 0xFF);
}

}  // namespace ncs::can
