#pragma once
// How many bits a CAN FD frame holds the bus, SOF through the 3-bit intermission, and how
// they split between the nominal and the data bit rate (fd_bitstream.hpp has the field
// order, the stuffing rules and the phase convention). Three modes, as for classical
// frames (frame_length.hpp):
//   exact       dynamic stuff bits of the real SOF..data sequence, plus the fixed-form
//               CRC field: ISO 4 stuff count bits + CRC-17/21 + 6/7 fixed stuff bits
//               (non-ISO: CRC-17/21 + 5/6 fixed stuff bits), plus 13 tail bits;
//   worst_case  the Linux kernel's include/linux/can/length.h, can_frame_bits(true, eff,
//               true, true, n): L + (L - 1) / 4 stuffed header and data (L = 22 or 41
//               bits + 8n), CRC field 28 (CRC-17) or 33 (CRC-21) bits with the CRC
//               delimiter, 9 footer bits, 3 intermission;
//   no_stuffing the same without dynamic stuff bits (can_frame_bits(true, eff, false,
//               true, n)); fixed stuff bits are always there.
// The length does not depend on the CRC value: after the data field every bit position is
// fixed. So the exact length needs only the dynamic stuff count, which a byte-wise state
// machine gives (no CRC, no allocation).

#include <cstdint>

#include "can/fd_bitstream.hpp"
#include "can/frame.hpp"
#include "can/frame_length.hpp"
#include "can/stuff_count.hpp"

namespace hil::can {

/// Bits of a frame at the nominal and at the data bit rate.
struct PhaseBits {
  int nominal = 0;
  int data = 0;
  int total() const { return nominal + data; }
  friend bool operator==(const PhaseBits&, const PhaseBits&) = default;
};

/// Unstuffed bits SOF..end of data: 22 + 8n (base), 41 + 8n (extended).
constexpr int fd_header_data_bits(bool extended, int data_bytes) {
  return (extended ? 41 : 22) + 8 * data_bytes;
}

/// Bits SOF..BRS without stuff bits: 17 (base), 36 (extended).
constexpr int fd_arbitration_bits(bool extended) { return extended ? 36 : 17; }

/// Bits after the data field up to the last CRC bit (stuff count, CRC sequence, fixed
/// stuff bits): ISO 27 (CRC-17) or 32 (CRC-21); non-ISO 22 or 27.
constexpr int fd_crc_field_bits(int data_bytes, FdFormat format = FdFormat::iso) {
  const bool crc21 = data_bytes > 16;
  return format == FdFormat::iso ? (crc21 ? 4 + 21 + 7 : 4 + 17 + 6)
                                 : (crc21 ? 21 + 6 : 17 + 5);
}

constexpr int fd_frame_bits_no_stuffing(bool extended, int data_bytes,
                                        FdFormat format = FdFormat::iso) {
  return fd_header_data_bits(extended, data_bytes) + fd_crc_field_bits(data_bytes, format) +
         kFdTailBits;
}

constexpr int fd_frame_bits_worst_case(bool extended, int data_bytes,
                                       FdFormat format = FdFormat::iso) {
  const int l = fd_header_data_bits(extended, data_bytes);
  return l + (l - 1) / 4 + fd_crc_field_bits(data_bytes, format) + kFdTailBits;
}

/// Bits per phase of a CAN FD frame of `data_bytes` bytes in worst case (`worst`) or
/// without stuffing: SOF..BRS worst-case stuffed (17 + 4 or 36 + 8 bits) or unstuffed in
/// the nominal phase, as fd_frame_bits() splits them.
constexpr PhaseBits fd_frame_bits_fixed(bool extended, int data_bytes, bool brs, bool worst,
                                        FdFormat format = FdFormat::iso) {
  const int total = worst ? fd_frame_bits_worst_case(extended, data_bytes, format)
                          : fd_frame_bits_no_stuffing(extended, data_bytes, format);
  if (!brs) return {total, 0};
  const int a = fd_arbitration_bits(extended);
  const int nominal = (worst ? a + (a - 1) / 4 : a) + kFdTailBits;
  return {nominal, total - nominal};
}

namespace detail {

// ---------------------------------------------------------------------------------------
// Fast exact length. Only the dynamic stuff bits SOF..data vary; they are counted by a
// state machine over bytes of the unstuffed bits after SOF, laid out so that the data
// bytes stay whole:
//   extended  the 40 bits after SOF are 5 bytes: ID28..21 | ID20..18 SRR IDE ID17..15 |
//             ID14..7 | ID6..0 RRS | FDF res BRS ESI DLC3..0, then the data bytes;
//             the run starts as (0, 1) after the dominant SOF.
//   base      the 21 bits after SOF are ID10..6 | ID5..0 RRS IDE | FDF res BRS ESI DLC;
//             the first 5 are fed as the byte 110 ID10..ID6 starting from the state
//             (1, 1): the prefix 1 1 0 leaves (0, 1) with no stuff bit, as SOF does.
// The stuff bits SOF..BRS (nominal phase) are those of the bytes through RRS (extended)
// or IDE (base): FDF after a dominant RRS/IDE or its stuff bit, the dominant res and BRS
// can never complete a run of five. The counting loop is the one of classical frames
// (stuff_count.hpp); its trailing() says whether a stuff bit follows the last data
// bit, which is not sent there.
// ---------------------------------------------------------------------------------------

struct FdStuffCount {
  int nominal;  // stuff bits SOF..BRS
  int total;    // dynamic stuff bits SOF..data
};

// The counting itself, for count_fd_stuff() to compile twice: for any x86-64 (or other)
// processor, and with BMI2, whose shift by a register (SHRX) takes one instruction and
// one cycle where the baseline's shift by CL takes more: the bytes' chain through the
// stuffing state is the loop's critical path.
[[gnu::always_inline]] inline FdStuffCount count_fd_stuff_portable(const Frame& frame, unsigned n) {
  std::uint8_t h[5];
  unsigned header;
  unsigned state;
  const unsigned ctrl = 0x80U | (frame.brs ? 0x20U : 0U) | (frame.esi ? 0x10U : 0U) |
                        (frame.dlc & 0xFU);  // FDF=1 res=0 BRS ESI DLC
  if (frame.extended) {
    const std::uint32_t base = (frame.id >> 18) & 0x7FFU;
    const std::uint32_t ext = frame.id & 0x3FFFFU;
    h[0] = static_cast<std::uint8_t>(base >> 3);
    h[1] = static_cast<std::uint8_t>(((base & 7U) << 5) | (3U << 3) | (ext >> 15));
    h[2] = static_cast<std::uint8_t>(ext >> 7);
    h[3] = static_cast<std::uint8_t>((ext & 0x7FU) << 1);  // RRS = 0
    h[4] = static_cast<std::uint8_t>(ctrl);
    header = 5;
    state = detail::stuff_state(0, 1);
  } else {
    const std::uint32_t id = frame.id & 0x7FFU;
    h[0] = static_cast<std::uint8_t>(0xC0U | (id >> 6));    // 110 ID10..ID6
    h[1] = static_cast<std::uint8_t>((id & 0x3FU) << 2);  // ID5..ID0 RRS=0 IDE=0
    h[2] = static_cast<std::uint8_t>(ctrl);
    header = 3;
    state = detail::stuff_state(1, 1);
  }
  detail::StuffCounter stuff{state};
  stuff.feed(h, header - 1);
  const unsigned nominal = stuff.stuffed;
  stuff.feed(h[header - 1]);
  stuff.feed(frame.data.data(), n);
  // No dynamic stuff bit after the last bit before the stuff count.
  return {static_cast<int>(nominal), static_cast<int>(stuff.stuffed - stuff.trailing())};
}

#if defined(HIL_CAN_STUFF_BMI2)
/// count_fd_stuff_portable() compiled for processors with BMI1 and BMI2 (fd_length.cpp);
/// call it only where stuff_bmi2_available() (stuff_count.hpp).
FdStuffCount count_fd_stuff_bmi2(const Frame& frame, unsigned n);
#endif

/// The dynamic stuff bits of a CAN FD frame with `n` data bytes: the BMI2 build of the
/// count where the processor has it, the portable one otherwise (the same figures:
/// tests/can/test_fd_length.cpp compares them).
inline FdStuffCount count_fd_stuff(const Frame& frame, unsigned n) {
#if defined(HIL_CAN_STUFF_BMI2)
  if (kStuffBmi2) return count_fd_stuff_bmi2(frame, n);
#endif
  return count_fd_stuff_portable(frame, n);
}

}  // namespace detail

/// fd_frame_bits_exact() of a frame known to be a CAN FD data frame, inline: the
/// analyzer's per-frame path.
inline PhaseBits fd_data_frame_bits_exact(const Frame& frame, FdFormat format = FdFormat::iso) {
  const unsigned n = fd_dlc_to_length(frame.dlc);
  const detail::FdStuffCount s = detail::count_fd_stuff(frame, n);
  const int total = fd_header_data_bits(frame.extended, static_cast<int>(n)) + s.total +
                    fd_crc_field_bits(static_cast<int>(n), format) + kFdTailBits;
  if (!frame.brs) return {total, 0};
  const int nominal = fd_arbitration_bits(frame.extended) + s.nominal + kFdTailBits;
  return {nominal, total - nominal};
}

/// Exact bits of a CAN FD frame per phase. Table-driven; equal to encode_fd_frame()'s
/// nominal_bits and data_bits for every frame. Throws std::invalid_argument for a frame
/// that is not CAN FD.
PhaseBits fd_frame_bits_exact(const Frame& frame, FdFormat format = FdFormat::iso);

/// Bits of a CAN FD frame per phase in `mode`. Worst case and no stuffing split as the
/// exact length does, with SOF..BRS worst-case stuffed (17 + 4 or 36 + 8 bits) or unstuffed.
PhaseBits fd_frame_bits(const Frame& frame, LengthMode mode, FdFormat format = FdFormat::iso);

/// Any data or remote frame, classical or CAN FD, per phase: a classical frame is nominal
/// throughout (frame_bits()). Throws std::invalid_argument for error frames.
PhaseBits frame_phase_bits(const Frame& frame, LengthMode mode, FdFormat format = FdFormat::iso);

/// Parses "iso" or "non-iso"; throws std::invalid_argument otherwise.
FdFormat parse_fd_format(const char* name);
const char* to_string(FdFormat format);

}  // namespace hil::can
