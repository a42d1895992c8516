#pragma once
// How many bits a frame holds the bus, SOF through the 3-bit intermission, in the three
// modes of can-utils' canbusload (canframelen.c), so figures can be checked against it:
//   exact       the real stuffed sequence (bitstuff.hpp) plus 13 fixed-form bits
//               (CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 intermission);
//   worst_case  8n + 47 + floor((34 + 8n - 1) / 4) = 55 + 10n for 11-bit identifiers,
//               8n + 67 + floor((54 + 8n - 1) / 4) = 80 + 10n for 29-bit
//               (Davis, Burns, Bril, Lukkien 2007, "Controller Area Network (CAN)
//               schedulability analysis: Refuted, revisited and revised", eq. 15);
//   no_stuffing 47 + 8n and 67 + 8n.
// n is the number of data bytes on the wire: 0 for remote frames.

#include <cstdint>

#include "can/frame.hpp"

namespace hil::can {

enum class LengthMode : std::uint8_t { exact, worst_case, no_stuffing };

/// Bits after the CRC that are never stuffed: CRC delimiter, ACK slot, ACK delimiter, EOF.
inline constexpr int kFixedTailBits = 1 + 1 + 1 + 7;
inline constexpr int kIntermissionBits = 3;

/// Bus time of an active error signal as the bus sees it: 6-bit error flag, up to 6 bits
/// of superposed flags from other nodes, 8-bit delimiter; then the intermission.
inline constexpr int kErrorFlagBits = 6;
inline constexpr int kErrorDelimiterBits = 8;
inline constexpr int kMaxErrorSuperpositionBits = 6;

constexpr int frame_bits_no_stuffing(bool extended, int data_bytes) {
  return (extended ? 67 : 47) + 8 * data_bytes;
}

constexpr int frame_bits_worst_case(bool extended, int data_bytes) {
  return extended ? 8 * data_bytes + 67 + (54 + 8 * data_bytes - 1) / 4
                  : 8 * data_bytes + 47 + (34 + 8 * data_bytes - 1) / 4;
}

/// Exact bits of a data or remote frame including the intermission. Table-driven (CRC-15 by
/// byte tables, stuff bits by the byte-wise counter of stuff_count.hpp), no allocation; equal to
/// encode_frame(frame).stuffed_size + 13 for every frame. A classical DLC 9..15 is sent in
/// the DLC field with 8 data bytes. Throws std::invalid_argument for error frames and CAN
/// FD frames.
int frame_bits_exact(const Frame& frame);

/// What frame_bits_exact() takes from a classical frame's header (identifier, IDE, RTR,
/// DLC) alone: the stuffing state after the header, the header's share of the CRC-15 (the
/// CRC is linear in the message, crc15.hpp), and every bit of the frame but the stuff bits
/// of its data and CRC. Frames of one header differ only in their data bytes, so a caller
/// that keeps one per header (a sender's identifier and DLC) measures a frame from its data
/// alone: frame_bits_exact(exact_header(f), f.data.data()) == frame_bits_exact(f).
struct ExactHeader {
  std::uint16_t crc = 0;        // CRC-15 of the header followed by data_bytes zero bytes
  std::uint8_t state = 0;       // the stuff counter's state after the header (stuff_count.hpp)
  std::uint8_t data_bytes = 0;  // on the wire: 0 for a remote frame, 8 for DLC 9..15
  std::uint8_t known_bits = 0;  // the frame's bits but the stuff bits after the header; 0: not set
};
/// Throws std::invalid_argument as frame_bits_exact() does (error frames, CAN FD frames,
/// DLC above 15).
ExactHeader exact_header(const Frame& frame);
/// frame_bits_exact() of the frame with header `header` and the data bytes
/// data[0..header.data_bytes).
int frame_bits_exact(const ExactHeader& header, const std::uint8_t* data);

namespace detail {
/// frame_bits_exact() through the counting loop compiled for any processor, whichever
/// frame_bits_exact() takes (for tests that compare the two builds).
int frame_bits_exact_portable(const Frame& frame);
int frame_bits_exact_portable(const ExactHeader& header, const std::uint8_t* data);
}  // namespace detail

/// Bits of a classical data or remote frame in `mode`; throws std::invalid_argument for
/// error frames and CAN FD frames.
int frame_bits(const Frame& frame, LengthMode mode);

/// The figure can-utils' canbusload (canframelen.c, 2020.11 and later) computes. Equal to
/// frame_bits() except for remote frames with DLC > 0: canbusload counts DLC data bytes
/// for them (as zeros, with the RTR bit set) although a remote frame carries no data
/// field. Use it only to compare figures with canbusload.
int canbusload_frame_bits(const Frame& frame, LengthMode mode);

/// Parses "exact", "worst-case" or "no-stuffing"; throws std::invalid_argument otherwise.
LengthMode parse_length_mode(const char* name);
const char* to_string(LengthMode mode);

}  // namespace hil::can
