#pragma once
// The exact length of a classical frame (frame_bits_exact()) for one sender that loads
// frame after frame into the same place, measured from where the new frame differs from
// the last one: a node's message keeps its identifier and DLC and mostly changes a few
// bytes (a counter, one signal), and a payload that repeats costs a compare.
//
// The memo keeps, for the last frame measured, its header (identifier, IDE, RTR, DLC), its
// data bytes, the stuffing state and the stuff bits so far after the header and after each
// data byte (stuff_count.hpp), and its CRC-15. For a frame with the same header:
//   * the CRC is linear in the message (crc15.hpp): the old CRC with each changed byte's
//     part taken out and the new byte's put in, one table load per changed byte;
//   * the stuff bits up to the first changed byte are the old count; the counter goes on
//     from the state kept there over the remaining data bytes and the CRC.
// Any other frame is measured in full, with the states kept for the next. The header is the
// one frame_length.cpp's exact_bits lays out (classical_header.hpp), the CRC's layout is
// its too (one pad bit after the CRC); tests/can/test_exact_bits_memo.cpp holds every result equal to the bit-by-bit
// reference encode_frame() and to frame_bits_exact().
//
// Written by hand: no library keeps a CAN frame's stuffing state per byte.

#include <cstdint>

#include "can/frame.hpp"

namespace hil::can {

class ExactBitsMemo {
 public:
  /// frame_bits_exact(frame): exact bits SOF through the intermission. Throws
  /// std::invalid_argument as frame_bits_exact() does (error frames, CAN FD frames, DLC
  /// above 15); the memo is unchanged then.
  int bits(const Frame& frame);

  /// Frames measured from a kept state (same header as the last one), and of those the
  /// ones whose data repeated; for tests and profiles.
  std::uint64_t resumed() const { return resumed_; }
  std::uint64_t repeated() const { return repeated_; }

 private:
  int measure_all(const Frame& frame);
  int finish_from(unsigned first);

  static constexpr std::uint64_t kNoHeader = ~std::uint64_t{0};
  std::uint64_t header_ = kNoHeader;  // the last frame's identifier, IDE, RTR and DLC (header_of())
  std::uint64_t data_ = 0;            // its data, byte k in bits 8k..8k+7 (bytes past n_ zero)
  std::uint8_t n_ = 0;                // data bytes on the wire
  // After the header and after data byte k (index k + 1): the counter's state (8 x state)
  // and the stuff bits so far.
  std::uint8_t state_[9] = {};
  std::uint8_t stuffed_[9] = {};
  std::uint16_t crc_ = 0;
  int bits_ = 0;
  int unstuffed_ = 0;           // bits SOF..CRC without stuff bits
  std::uint64_t resumed_ = 0;
  std::uint64_t repeated_ = 0;
};

}  // namespace hil::can
