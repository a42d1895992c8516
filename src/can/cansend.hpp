#pragma once
// The compact frame syntax of can-utils (cansend, candump -L, canplayer), as parsed by
// parse_canframe() and written by sprint_canframe() in can-utils' lib.c:
//
//   123#DEADBEEF      standard data frame: exactly 3 hex digits, then '#', 0..8 bytes
//   123#DE.AD.BE.EF   an optional '.' may precede each byte (cansend accepts it)
//   12345678#0102     extended: exactly 8 hex digits (CAN_EFF_FLAG is implied)
//   123#R  123#R5     remote frame, optional requested length digit 0..8
//   20000080#00...    8 digits with CAN_ERR_FLAG (0x20000000): an error frame
//   123##1DEADBEEF    CAN FD: "##", one hex digit of canfd_frame flags (CANFD_BRS 1,
//                     CANFD_ESI 2, CANFD_FDF 4), 0..64 bytes (optional '.' before each);
//                     a length between the FD lengths is padded with zeros to the next
//                     one (DLC), as the kernel pads the frame it sends
//
// Rejected with a located error: other identifier widths, identifiers out of range
// (3 digits above 0x7FF, 8 digits above 0x1FFFFFFF without the error flag), bad hex,
// a lone hex digit, more than 8 data bytes (64 for CAN FD), remote error frames, error
// frames in CAN FD syntax. The len8_dlc suffix ("..._9" / "R8_F": a classical DLC 9..15
// with 8 data bytes, candump -8) is read and written; '_' with fewer than 8 bytes or a
// digit below 9 is an error.
//
// Hand-written rather than a library: no Debian package parses this syntax, and the
// candump reader needs it allocation-free.

#include <cstddef>
#include <string>
#include <string_view>

#include "can/frame.hpp"

namespace hil::can {

/// Parses one frame in cansend syntax. Throws TraceParseError (can/trace_error.hpp) naming
/// `origin`, line 1 and the 1-based column of the problem.
Frame parse_cansend(std::string_view text, std::string_view origin = "<frame>");

/// The longest text format_cansend() writes: "12345678##F" + 128 hex digits (CAN FD).
inline constexpr std::size_t kMaxCansendChars = 139;

/// Writes `frame` exactly as sprint_canframe() does without separators (upper-case hex,
/// 3 or 8 identifier digits, "R"/"R<len>" for remote frames, "##<flags><data>" for CAN FD
/// with CANFD_FDF, CANFD_BRS and CANFD_ESI in the flags digit, as candump writes what the
/// kernel hands it: Debian's 6.1 sets CANFD_FDF, so "##5" for a BRS frame). Returns the length; `out`
/// must hold kMaxCansendChars characters. Not NUL-terminated.
std::size_t format_cansend(const Frame& frame, char* out);
std::string format_cansend(const Frame& frame);

namespace detail {

/// Where and why a frame text did not parse. `message` is a static string; `found`
/// is the offending character, or 0 at the end of the text.
struct FrameSyntaxError {
  std::size_t offset = 0;  // 0-based offset into the parsed text
  const char* message = nullptr;
  char found = 0;
  bool show_found = false;
  bool unsupported_fd = false;  // a CAN FD frame ("##"): the caller may choose to skip it
};

/// Parses one frame starting at `begin`; the frame ends at `end` or at the first blank
/// (' ', '\t', '\r', '\n'). Returns where it ended, or nullptr after filling `error`
/// (`out` is then unspecified).
/// No allocation, no exceptions: the candump reader's inner loop.
const char* parse_frame_text(const char* begin, const char* end, Frame& out, FrameSyntaxError& error);

/// CAN FD payloads are decoded 32 digits at a time with AVX2 where the processor has it
/// (x86-64), else 16 at a time with SSE2 or 8 without: the same frames and errors.
bool hex_avx2_available();
/// Turns the AVX2 path on (where available) or off, for tests that compare the paths;
/// returns whether it was on. Not thread-safe: call it while no frame is parsed.
bool use_hex_avx2(bool on);

/// The message text of a FrameSyntaxError ("expected a hex digit, found 'G'").
std::string describe(const FrameSyntaxError& error);

}  // namespace detail

}  // namespace hil::can
