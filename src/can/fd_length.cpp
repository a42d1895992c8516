#include "can/fd_length.hpp"

#include <array>
#include <cstring>
#include <stdexcept>
#include <string>

#include "can/stuff_count.hpp"

namespace hil::can {
namespace {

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

struct StuffCount {
  int nominal;  // stuff bits SOF..BRS
  int total;    // dynamic stuff bits SOF..data
};

inline StuffCount count_fd_stuff(const Frame& frame, unsigned n) {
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

}  // namespace

PhaseBits fd_frame_bits_exact(const Frame& frame, FdFormat format) {
  if (!frame.is_fd() || !frame.is_data()) throw std::invalid_argument("not a CAN FD data frame");
  const unsigned n = fd_dlc_to_length(frame.dlc);
  const StuffCount s = count_fd_stuff(frame, n);
  const int total = fd_header_data_bits(frame.extended, static_cast<int>(n)) + s.total +
                    fd_crc_field_bits(static_cast<int>(n), format) + kFdTailBits;
  if (!frame.brs) return {total, 0};
  const int nominal = fd_arbitration_bits(frame.extended) + s.nominal + kFdTailBits;
  return {nominal, total - nominal};
}

PhaseBits fd_frame_bits(const Frame& frame, LengthMode mode, FdFormat format) {
  if (mode == LengthMode::exact) return fd_frame_bits_exact(frame, format);
  if (!frame.is_fd() || !frame.is_data()) throw std::invalid_argument("not a CAN FD data frame");
  return fd_frame_bits_fixed(frame.extended, fd_dlc_to_length(frame.dlc), frame.brs,
                             mode == LengthMode::worst_case, format);
}

PhaseBits frame_phase_bits(const Frame& frame, LengthMode mode, FdFormat format) {
  if (frame.is_fd()) return fd_frame_bits(frame, mode, format);
  return {frame_bits(frame, mode), 0};
}

FdFormat parse_fd_format(const char* name) {
  if (std::strcmp(name, "iso") == 0) return FdFormat::iso;
  if (std::strcmp(name, "non-iso") == 0) return FdFormat::non_iso;
  throw std::invalid_argument(std::string("unknown CAN FD format '") + name +
                              "': expected iso or non-iso");
}

const char* to_string(FdFormat format) {
  return format == FdFormat::iso ? "iso" : "non-iso";
}

}  // namespace hil::can
