// Length of a CAN frame on the wire in bits [bit times], so a bandwidth cap can model the bus.
// Counts SOF to the end of EOF plus the 3-bit interframe space; base (11-bit) format.
// CAN FD is timed at the nominal bit rate throughout (no bit-rate switch modelled).
#pragma once

#include <cstdint>

#include "ncs/can/frame.hpp"

namespace ncs::can {

enum class Stuffing {
  kNone,       ///< no stuff bits (the lower bound; 111 bits for 8 classic bytes)
  kWorstCase,  ///< the most stuff bits any content can need (135 bits for 8 classic bytes)
  kExact,      ///< the stuff bits this frame's id and data need (CRC computed for classic)
};

/// Bits on the wire of `frame`, including the interframe space [bit times].
std::uint32_t frame_bits(const Frame& frame, Stuffing stuffing);

/// Bits for a frame of `data_bytes` bytes without knowing its content (kExact not allowed).
std::uint32_t frame_bits(std::size_t data_bytes, bool fd, Stuffing stuffing);

/// CRC-15 of classic CAN (polynomial 0x4599) over `count` bits, MSB first.
std::uint16_t crc15_can(const std::uint8_t* bits, std::size_t count);

}  // namespace ncs::can
