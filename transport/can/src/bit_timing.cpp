#include "ncs/can/bit_timing.hpp"

#include <stdexcept>
#include <vector>

namespace ncs::can {

namespace {

// Fields that are never stuffed, after the CRC sequence: delimiter, ACK slot and delimiter,
// EOF, interframe space.
constexpr std::uint32_t kTrailerBits = 1 + 2 + 7 + 3;
constexpr std::uint32_t kClassicHeaderBits = 1 + 11 + 1 + 1 + 1 + 4;         // SOF..DLC
constexpr std::uint32_t kFdHeaderBits = 1 + 11 + 1 + 1 + 1 + 1 + 1 + 1 + 4;  // SOF..DLC

std::uint8_t fd_dlc(std::size_t len) {
  if (len <= 8) return static_cast<std::uint8_t>(len);
  constexpr std::uint8_t kLengths[] = {12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t i = 0; i < 7; ++i)
    if (kLengths[i] == len) return static_cast<std::uint8_t>(9 + i);
  throw std::invalid_argument("not a CAN FD data length");
}

void push_bits(std::vector<std::uint8_t>& bits, std::uint32_t value, int count) {
  for (int i = count - 1; i >= 0; --i) bits.push_back(static_cast<std::uint8_t>((value >> i) & 1u));
}

// Stuff bits the transmitter inserts into `bits`: after five equal bits the complement; the
// stuff bit itself starts the next run.
std::uint32_t count_stuff_bits(const std::vector<std::uint8_t>& bits) {
  std::uint32_t stuffed = 0;
  int run = 0;
  std::uint8_t last = 2;
  for (const std::uint8_t b : bits) {
    if (b == last) {
      ++run;
    } else {
      last = b;
      run = 1;
    }
    if (run == 5) {
      ++stuffed;
      last = static_cast<std::uint8_t>(!b);
      run = 1;
    }
  }
  return stuffed;
}

std::uint32_t fd_crc_field_bits(std::size_t len) {
  // Stuff count (3 bits Gray + parity), CRC-17 or CRC-21, and the fixed stuff bits: one before
  // the stuff count and one after every 4 bits of the field.
  return len <= 16 ? 4 + 17 + 6 : 4 + 21 + 7;
}

}  // namespace

std::uint8_t fd_length_for(std::size_t bytes) {
  if (bytes <= 8) return static_cast<std::uint8_t>(bytes);
  for (const std::uint8_t len : {12, 16, 20, 24, 32, 48, 64})
    if (bytes <= len) return len;
  throw std::invalid_argument("more than 64 bytes do not fit a CAN FD frame");
}

bool is_valid_fd_length(std::size_t bytes) {
  return bytes <= 8 || bytes == 12 || bytes == 16 || bytes == 20 || bytes == 24 || bytes == 32 ||
         bytes == 48 || bytes == 64;
}

std::uint16_t crc15_can(const std::uint8_t* bits, std::size_t count) {
  std::uint16_t crc = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const bool next = (bits[i] != 0) != ((crc >> 14) & 1u);
    crc = static_cast<std::uint16_t>((crc << 1) & 0x7FFF);
    if (next) crc ^= 0x4599;
  }
  return crc;
}

std::uint32_t frame_bits(std::size_t data_bytes, bool fd, Stuffing stuffing) {
  if (stuffing == Stuffing::kExact)
    throw std::invalid_argument("frame_bits: exact stuffing needs the frame's content");
  if (fd ? !is_valid_fd_length(data_bytes) : data_bytes > kClassicMaxData)
    throw std::invalid_argument("frame_bits: invalid data length");
  const auto data_bits = static_cast<std::uint32_t>(8 * data_bytes);
  // Worst case: the first stuff bit after 5 bits, then one every 4 (each stuff bit opens a run).
  if (!fd) {
    const std::uint32_t stuffable = kClassicHeaderBits + data_bits + 15;
    const std::uint32_t stuff = stuffing == Stuffing::kWorstCase ? (stuffable - 1) / 4 : 0;
    return stuffable + stuff + kTrailerBits;
  }
  const std::uint32_t stuffable = kFdHeaderBits + data_bits;  // dynamic stuffing ends at data
  const std::uint32_t stuff = stuffing == Stuffing::kWorstCase ? (stuffable - 1) / 4 : 0;
  return stuffable + stuff + fd_crc_field_bits(data_bytes) + kTrailerBits;
}

std::uint32_t frame_bits(const Frame& frame, Stuffing stuffing) {
  if (stuffing != Stuffing::kExact) return frame_bits(frame.len, frame.fd, stuffing);
  if (frame.id > kMaxStandardId) throw std::invalid_argument("frame_bits: not an 11-bit id");
  std::vector<std::uint8_t> bits;
  bits.reserve(kFdHeaderBits + 8 * kFdMaxData + 16);
  bits.push_back(0);  // SOF (dominant)
  push_bits(bits, frame.id, 11);
  if (!frame.fd) {
    if (frame.len > kClassicMaxData) throw std::invalid_argument("frame_bits: classic len > 8");
    push_bits(bits, 0, 3);  // RTR, IDE, r0: dominant for a base-format data frame
    push_bits(bits, frame.len, 4);
  } else {
    // RRS, IDE dominant; FDF recessive; res dominant; BRS dominant (no switch); ESI dominant.
    push_bits(bits, 0b001000, 6);
    push_bits(bits, fd_dlc(frame.len), 4);
  }
  for (std::size_t i = 0; i < frame.len; ++i) push_bits(bits, frame.data[i], 8);
  if (!frame.fd) {
    push_bits(bits, crc15_can(bits.data(), bits.size()), 15);  // stuffing covers the CRC too
    return static_cast<std::uint32_t>(bits.size()) + count_stuff_bits(bits) + kTrailerBits;
  }
  return static_cast<std::uint32_t>(bits.size()) + count_stuff_bits(bits) +
         fd_crc_field_bits(frame.len) + kTrailerBits;
}

}  // namespace ncs::can
