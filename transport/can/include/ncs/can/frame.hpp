// One CAN or CAN FD data frame as the codec sees it (independent of <linux/can.h>).
#pragma once

#include <array>
#include <cstdint>
#include <span>

namespace ncs::can {

inline constexpr std::uint32_t kMaxStandardId = 0x7FF;  ///< 11-bit identifiers only
inline constexpr std::size_t kClassicMaxData = 8;       ///< bytes
inline constexpr std::size_t kFdMaxData = 64;           ///< bytes

struct Frame {
  std::uint32_t id = 0;  ///< 11-bit identifier
  bool fd = false;       ///< CAN FD (FDF set); otherwise classic
  std::uint8_t len =
      0;  ///< data bytes: 0..8 classic, a valid FD length (0..8,12,16,20,24,32,48,64)
  std::array<std::uint8_t, kFdMaxData> data{};

  [[nodiscard]] std::span<const std::uint8_t> payload() const { return {data.data(), len}; }
};

/// Smallest valid CAN FD data length >= `bytes` (bytes <= 64).
std::uint8_t fd_length_for(std::size_t bytes);
/// True for 0..8, 12, 16, 20, 24, 32, 48, 64.
bool is_valid_fd_length(std::size_t bytes);

}  // namespace ncs::can
