#pragma once
// Byte-wise CRC-15/CAN (generator x^15+x^14+x^10+x^8+x^7+x^4+x^3+1, 0x4599, initial value
// 0, no reflection, no final XOR). crc15() in bitstuff.hpp is the bit-serial reference of
// ISO 11898-1; this table version feeds whole bytes, most significant bit first, for
// the fast exact frame length. Check value over ASCII "123456789": 0x059E.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace hil::can {

namespace detail {
constexpr std::array<std::uint16_t, 256> make_crc15_table() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned byte = 0; byte < 256; ++byte) {
    unsigned crc = byte << 7;  // the byte aligned with the top of the 15-bit register
    for (int i = 0; i < 8; ++i) crc = (crc & 0x4000U) ? ((crc << 1) ^ 0x4599U) : (crc << 1);
    t[byte] = static_cast<std::uint16_t>(crc & 0x7FFFU);
  }
  return t;
}
inline constexpr std::array<std::uint16_t, 256> kCrc15Table = make_crc15_table();
}  // namespace detail

/// The CRC register after shifting in the 8 bits of `byte`, MSB first.
constexpr unsigned crc15_update(unsigned crc, std::uint8_t byte) {
  return (detail::kCrc15Table[((crc >> 7) ^ byte) & 0xFFU] ^ (crc << 8)) & 0x7FFFU;
}

namespace detail {
inline constexpr std::size_t kCrc15SpanBytes = 16;
// kCrc15Span[d][b]: the CRC-15 of byte b followed by d zero bytes (register from 0).
constexpr std::array<std::array<std::uint16_t, 256>, kCrc15SpanBytes> make_crc15_span_tables() {
  std::array<std::array<std::uint16_t, 256>, kCrc15SpanBytes> t{};
  for (unsigned byte = 0; byte < 256; ++byte) {
    unsigned crc = crc15_update(0, static_cast<std::uint8_t>(byte));
    for (std::size_t d = 0; d < kCrc15SpanBytes; ++d) {
      t[d][byte] = static_cast<std::uint16_t>(crc);
      crc = crc15_update(crc, 0);
    }
  }
  return t;
}
inline constexpr std::array<std::array<std::uint16_t, 256>, kCrc15SpanBytes> kCrc15Span = make_crc15_span_tables();
}  // namespace detail

/// CRC-15/CAN of at most 16 whole bytes, MSB first, register from 0. The CRC is linear in
/// the message: it is the XOR of each byte's CRC followed by as many zero bytes as come
/// after it, so every byte is one independent table load (no chain from byte to byte).
/// Equal to crc15_bytes() of the same bytes.
constexpr std::uint16_t crc15_short(const std::uint8_t* bytes, std::size_t n) {
  unsigned crc = 0;
  for (std::size_t k = 0; k < n; ++k) crc ^= detail::kCrc15Span[n - 1 - k][bytes[k]];
  return static_cast<std::uint16_t>(crc);
}

/// CRC-15/CAN over whole bytes, MSB first, continuing from `crc`.
constexpr std::uint16_t crc15_bytes(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0) {
  unsigned c = crc & 0x7FFFU;
  for (std::uint8_t b : bytes) c = crc15_update(c, b);
  return static_cast<std::uint16_t>(c);
}

}  // namespace hil::can
