#include "can/frame_length.hpp"

#include <array>
#include <cstring>
#include <stdexcept>
#include <string>

#include "can/classical_header.hpp"
#include "can/crc15.hpp"
#include "can/stuff_count.hpp"

namespace hil::can {
namespace {

// ---------------------------------------------------------------------------------------
// Fast exact length. encode_frame() is the readable bit-by-bit reference; this path gives
// the same count with byte tables and no per-call allocation (tests/can/test_frame_length
// compares the two on a million random frames).
//
// Stuffing runs from the bit after SOF to the last CRC bit. Those bits are fed to the
// shared stuff counter (stuff_count.hpp) as whole bytes, behind a few prefix bits chosen
// so that the header ends on a byte boundary and the data bytes are fed as they are:
//   standard  prefix 101010, then ID10..ID0 RTR IDE r0 DLC3..DLC0: 3 bytes
//   extended  prefix 10, then ID28..ID18 SRR IDE ID17..ID0 RTR r1 r0 DLC3..DLC0: 5 bytes
// Fed from the state (1, run 1), either prefix ends in (0, run 1) without a stuff bit,
// which is the state after the dominant SOF. Then the data bytes, then the 15 CRC bits and
// one pad bit, the complement of the last CRC bit: it never completes a run of five (not
// even behind a stuff bit after the last CRC bit, which is counted).
//
// The CRC-15 covers SOF..data. With the prefix bits cleared, the header bytes hold SOF..DLC
// behind 5 zero bits (standard) or 1 (extended), and zeros in front of a CRC that starts
// from 0 do not change it; crc15_short() takes the bytes in parallel.
// ---------------------------------------------------------------------------------------

// Exact bits with the RTR bit `rtr` and `n` data bytes from `data`; compiled twice, as
// exact_bits() for any processor and exact_bits_bmi2() (stuff_count.hpp).
[[gnu::always_inline]] inline int exact_bits_portable(const Frame& frame, unsigned rtr, unsigned n,
                                                      const std::uint8_t* data) {
  if (frame.is_error()) throw std::invalid_argument("error frames have no bit sequence");
  if (frame.dlc > kMaxDlcCode) throw std::invalid_argument("DLC above 15");
  if (n > kMaxDlc) throw std::invalid_argument("more than 8 data bytes in a classical frame");

  std::uint8_t buf[16];  // header (3 or 5 bytes) + 8 data bytes
  const detail::ClassicalHeader h = detail::classical_header(frame, rtr, buf);
  const unsigned header = h.bytes;
  const unsigned prefix_mask = h.prefix_mask;
  const int unstuffed = h.unstuffed;  // bits SOF..CRC without the data
  std::memcpy(buf + header, data, 8);  // bytes past n are unused
  const unsigned end = header + n;

  detail::StuffCounter stuff{detail::stuff_state(1, 1)};
  stuff.feed(buf, end);
  buf[0] = static_cast<std::uint8_t>(buf[0] & prefix_mask);
  const std::array<std::uint8_t, 2> tail = detail::crc15_wire_bytes(crc15_short(buf, end));
  stuff.feed(tail[0]);
  stuff.feed(tail[1]);
  return unstuffed + 8 * static_cast<int>(n) + static_cast<int>(stuff.stuffed) + kFixedTailBits +
         kIntermissionBits;
}

#if defined(HIL_CAN_STUFF_BMI2)
__attribute__((target("bmi,bmi2"))) int exact_bits_bmi2(const Frame& frame, unsigned rtr, unsigned n,
                                                        const std::uint8_t* data) {
  return exact_bits_portable(frame, rtr, n, data);
}
#endif

int exact_bits(const Frame& frame, unsigned rtr, unsigned n, const std::uint8_t* data) {
#if defined(HIL_CAN_STUFF_BMI2)
  if (detail::kStuffBmi2) return exact_bits_bmi2(frame, rtr, n, data);
#endif
  return exact_bits_portable(frame, rtr, n, data);
}

// The bits after the header, as exact_bits_portable counts them: each data byte is one
// load of its share of the CRC and one step of the stuff counter, in straight-line code
// after one jump on the count, then the CRC with its pad bit. Compiled twice as well.
[[gnu::always_inline]] inline int bits_after_header_portable(const ExactHeader& h, const std::uint8_t* data) {
  const std::uint8_t* end = data + h.data_bytes;
  unsigned crc = h.crc;
  detail::StuffSteps stuff{h.state};
  const auto byte = [&](std::ptrdiff_t k) {  // the k-th data byte from the end
    crc ^= detail::kCrc15Span[static_cast<std::size_t>(k - 1)][end[-k]];
    stuff.step(end[-k]);
  };
  switch (h.data_bytes) {
    case 8: byte(8); [[fallthrough]];
    case 7: byte(7); [[fallthrough]];
    case 6: byte(6); [[fallthrough]];
    case 5: byte(5); [[fallthrough]];
    case 4: byte(4); [[fallthrough]];
    case 3: byte(3); [[fallthrough]];
    case 2: byte(2); [[fallthrough]];
    case 1: byte(1); [[fallthrough]];
    default: break;  // exact_header() keeps at most 8
  }
  const std::array<std::uint8_t, 2> tail = detail::crc15_wire_bytes(crc);
  stuff.step(tail[0]);
  stuff.step(tail[1]);
  return h.known_bits + static_cast<int>(stuff.stuffed());
}

#if defined(HIL_CAN_STUFF_BMI2)
__attribute__((target("bmi,bmi2"))) int bits_after_header_bmi2(const ExactHeader& h, const std::uint8_t* data) {
  return bits_after_header_portable(h, data);
}
#endif

constexpr std::array<std::uint8_t, 8> kZeroBytes{};

}  // namespace

namespace detail {

int frame_bits_exact_portable(const Frame& frame) {
  if (frame.is_fd()) throw std::invalid_argument("CAN FD frame: use fd_frame_bits");
  return exact_bits_portable(frame, frame.is_remote() ? 1U : 0U, static_cast<unsigned>(frame.data_length()),
                             frame.data.data());
}

int frame_bits_exact_portable(const ExactHeader& header, const std::uint8_t* data) {
  return bits_after_header_portable(header, data);
}

}  // namespace detail

ExactHeader exact_header(const Frame& frame) {
  if (frame.is_fd()) throw std::invalid_argument("CAN FD frame: use fd_frame_bits");
  if (frame.is_error()) throw std::invalid_argument("error frames have no bit sequence");
  if (frame.dlc > kMaxDlcCode) throw std::invalid_argument("DLC above 15");
  const bool remote = frame.is_remote();
  const auto n = static_cast<unsigned>(frame.data_length());
  std::uint8_t buf[16] = {};  // the header, then n zero bytes for its share of the CRC
  const detail::ClassicalHeader h = detail::classical_header(frame, remote ? 1U : 0U, buf);
  detail::StuffCounter stuff{detail::stuff_state(1, 1)};
  stuff.feed(buf, h.bytes);
  buf[0] = static_cast<std::uint8_t>(buf[0] & h.prefix_mask);
  ExactHeader out;
  out.crc = crc15_short(buf, h.bytes + n);
  out.state = static_cast<std::uint8_t>(stuff.state);
  out.data_bytes = static_cast<std::uint8_t>(n);
  out.known_bits = static_cast<std::uint8_t>(h.unstuffed + 8 * static_cast<int>(n) + static_cast<int>(stuff.stuffed) +
                                             kFixedTailBits + kIntermissionBits);
  return out;
}

int frame_bits_exact(const ExactHeader& header, const std::uint8_t* data) {
#if defined(HIL_CAN_STUFF_BMI2)
  if (detail::kStuffBmi2) return bits_after_header_bmi2(header, data);
#endif
  return bits_after_header_portable(header, data);
}

int frame_bits_exact(const Frame& frame) {
  const bool remote = frame.is_remote();
  if (frame.is_fd()) throw std::invalid_argument("CAN FD frame: use fd_frame_bits");
  return exact_bits(frame, remote ? 1U : 0U, static_cast<unsigned>(frame.data_length()),
                    frame.data.data());
}

int frame_bits(const Frame& frame, LengthMode mode) {
  if (frame.is_error()) throw std::invalid_argument("error frames have no frame length");
  if (frame.is_fd()) throw std::invalid_argument("CAN FD frame: use fd_frame_bits");
  const int data_bytes = static_cast<int>(frame.payload().size());
  switch (mode) {
    case LengthMode::exact: return frame_bits_exact(frame);
    case LengthMode::worst_case: return frame_bits_worst_case(frame.extended, data_bytes);
    case LengthMode::no_stuffing: return frame_bits_no_stuffing(frame.extended, data_bytes);
  }
  throw std::invalid_argument("unknown length mode");
}

int canbusload_frame_bits(const Frame& frame, LengthMode mode) {
  if (!frame.is_remote()) return frame_bits(frame, mode);
  // canbusload (canframelen.c) counts can_dlc data bytes for a remote frame too, as if
  // they were on the wire (the kernel hands them over as zeros), RTR bit still set.
  switch (mode) {
    case LengthMode::exact:
      return exact_bits(frame, 1U, classical_dlc_to_length(frame.dlc), kZeroBytes.data());
    case LengthMode::worst_case:
      return frame_bits_worst_case(frame.extended, classical_dlc_to_length(frame.dlc));
    case LengthMode::no_stuffing:
      return frame_bits_no_stuffing(frame.extended, classical_dlc_to_length(frame.dlc));
  }
  throw std::invalid_argument("unknown length mode");
}

LengthMode parse_length_mode(const char* name) {
  if (std::strcmp(name, "exact") == 0) return LengthMode::exact;
  if (std::strcmp(name, "worst-case") == 0) return LengthMode::worst_case;
  if (std::strcmp(name, "no-stuffing") == 0) return LengthMode::no_stuffing;
  throw std::invalid_argument(std::string("unknown length mode '") + name +
                              "': expected exact, worst-case or no-stuffing");
}

const char* to_string(LengthMode mode) {
  switch (mode) {
    case LengthMode::exact: return "exact";
    case LengthMode::worst_case: return "worst-case";
    case LengthMode::no_stuffing: return "no-stuffing";
  }
  return "unknown";
}

}  // namespace hil::can
