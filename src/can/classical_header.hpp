#pragma once
// Internal to src/can: the header of a classical frame as the table-driven exact length
// lays it out (frame_length.cpp's exact_bits and ExactBitsMemo share it): prefix bits that
// leave the stuff counter in the state after the dominant SOF, then SOF..DLC, ending on a
// byte boundary; and the CRC with its pad bit, the bytes fed after the data.

#include <array>
#include <cstdint>

#include "can/frame.hpp"

namespace hil::can::detail {

struct ClassicalHeader {
  unsigned bytes;        // bytes before the data (3 base, 5 extended)
  unsigned prefix_mask;  // the bits of the first byte that the CRC covers
  int unstuffed;         // bits SOF..CRC without the data and without stuff bits
};

/// Writes the header of `frame` (RTR bit `rtr`) into buf[0..bytes).
inline ClassicalHeader classical_header(const Frame& frame, unsigned rtr, std::uint8_t* buf) {
  if (frame.extended) {
    const std::uint32_t base = (frame.id >> 18) & 0x7FFU;
    const std::uint32_t ext = frame.id & 0x3FFFFU;
    buf[0] = static_cast<std::uint8_t>(0x80U | (base >> 5));  // 10 ID28..ID23
    buf[1] = static_cast<std::uint8_t>(((base & 0x1FU) << 3) | (3U << 1) | (ext >> 17));
    buf[2] = static_cast<std::uint8_t>(ext >> 9);
    buf[3] = static_cast<std::uint8_t>(ext >> 1);
    buf[4] = static_cast<std::uint8_t>(((ext & 1U) << 7) | (rtr << 6) | frame.dlc);
    return {5, 0x3FU, 1 + 38 + 15};
  }
  const std::uint32_t id = frame.id & 0x7FFU;
  buf[0] = static_cast<std::uint8_t>(0xA8U | (id >> 9));  // 101010 ID10..ID9
  buf[1] = static_cast<std::uint8_t>(id >> 1);
  buf[2] = static_cast<std::uint8_t>(((id & 1U) << 7) | (rtr << 6) | frame.dlc);
  return {3, 0x03U, 1 + 18 + 15};
}

/// The 15 CRC bits and one pad bit, the complement of the last CRC bit, as the two bytes the
/// stuff counter is fed after the data: the pad bit never completes a run of five, so it
/// adds no stuff bit of its own (frame_length.cpp).
constexpr std::array<std::uint8_t, 2> crc15_wire_bytes(unsigned crc) {
  return {static_cast<std::uint8_t>(crc >> 7), static_cast<std::uint8_t>(((crc & 0x7FU) << 1) | (~crc & 1U))};
}

}  // namespace hil::can::detail
