#include "can/cansend.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>

#include <array>
#include <random>
#include <span>
#include <string>

#include <fmt/format.h>

#include "can/error_frame.hpp"
#include "can/trace_error.hpp"

namespace hil::can {
namespace {

// Expects parse_cansend(text) to fail at 1-based `column` with a message containing `what`.
void expect_error(const std::string& text, std::uint64_t column, const std::string& what) {
  try {
    parse_cansend(text);
    ADD_FAILURE() << "'" << text << "' parsed, expected an error at column " << column;
  } catch (const TraceParseError& e) {
    EXPECT_EQ(e.line(), 1U) << text;
    EXPECT_EQ(e.column(), column) << text << ": " << e.what();
    EXPECT_NE(e.message().find(what), std::string::npos) << text << ": " << e.what();
  }
}

TEST(Cansend, StandardDataFrame) {
  const Frame f = parse_cansend("123#DEADBEEF");
  EXPECT_EQ(f.id, 0x123U);
  EXPECT_FALSE(f.extended);
  EXPECT_TRUE(f.is_data());
  ASSERT_EQ(f.dlc, 4);
  EXPECT_EQ(f.data[0], 0xDE);
  EXPECT_EQ(f.data[1], 0xAD);
  EXPECT_EQ(f.data[2], 0xBE);
  EXPECT_EQ(f.data[3], 0xEF);
  EXPECT_EQ(f.data[4], 0);  // bytes beyond dlc stay zero
}

TEST(Cansend, SeparatorsAndLowerCaseAsCansendAcceptsThem) {
  // lib.h: "123#11.22.33.44.55.66.77.88" and "123#11.2233.44556677.88" are both 8 bytes.
  const Frame a = parse_cansend("123#11.22.33.44.55.66.77.88");
  const Frame b = parse_cansend("123#11.2233.44556677.88");
  const Frame c = parse_cansend("123#1122334455667788");
  EXPECT_EQ(a, c);
  EXPECT_EQ(b, c);
  EXPECT_EQ(c.dlc, 8);
  EXPECT_EQ(c.data[7], 0x88);
  EXPECT_EQ(parse_cansend("1a2#deadbeef"), parse_cansend("1A2#DEADBEEF"));
  EXPECT_EQ(parse_cansend("123#DE."), parse_cansend("123#DE"));  // trailing '.' as lib.c
}

TEST(Cansend, EmptyDataFrame) {
  const Frame f = parse_cansend("7FF#");
  EXPECT_EQ(f.id, 0x7FFU);
  EXPECT_EQ(f.dlc, 0);
  EXPECT_TRUE(f.is_data());
}

TEST(Cansend, EightDigitsMeanExtended) {
  // lib.c: 8 digits without CAN_ERR_FLAG set CAN_EFF_FLAG.
  const Frame f = parse_cansend("12345678#0102");
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x12345678U);
  EXPECT_EQ(f.dlc, 2);
  // An extended identifier below 0x800 is still extended when written with 8 digits.
  const Frame g = parse_cansend("00000123#");
  EXPECT_TRUE(g.extended);
  EXPECT_EQ(g.id, 0x123U);
  EXPECT_EQ(format_cansend(g), "00000123#");
}

TEST(Cansend, RemoteFrames) {
  const Frame r = parse_cansend("123#R");
  EXPECT_TRUE(r.is_remote());
  EXPECT_EQ(r.dlc, 0);
  EXPECT_TRUE(r.payload().empty());
  const Frame r5 = parse_cansend("123#R5");
  EXPECT_TRUE(r5.is_remote());
  EXPECT_EQ(r5.dlc, 5);
  EXPECT_TRUE(r5.payload().empty());
  const Frame lower = parse_cansend("7A1#r");
  EXPECT_TRUE(lower.is_remote());
  const Frame ext = parse_cansend("1FFFFFFF#R8");
  EXPECT_TRUE(ext.extended && ext.is_remote());
  EXPECT_EQ(ext.dlc, 8);
  // sprint_canframe writes "R" for length 0 and "R<len>" otherwise.
  EXPECT_EQ(format_cansend(parse_cansend("123#R0")), "123#R");
  EXPECT_EQ(format_cansend(r5), "123#R5");
  EXPECT_EQ(format_cansend(ext), "1FFFFFFF#R8");
}

TEST(Cansend, ErrorFrameWithProtocolViolationAndCounters) {
  // 0x20000288 = CAN_ERR_FLAG | CAN_ERR_CNT (0x200) | CAN_ERR_BUSERROR (0x80) | CAN_ERR_PROT (0x08).
  // data[2] = 0x84 = CAN_ERR_PROT_TX | CAN_ERR_PROT_STUFF, data[3] = 0x0A = CAN_ERR_PROT_LOC_DATA,
  // data[6] = TEC 8, data[7] = REC 0.
  const Frame f = parse_cansend("20000288#0000840A00000800");
  ASSERT_TRUE(f.is_error());
  EXPECT_FALSE(f.extended);
  EXPECT_EQ(f.id, CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT);
  EXPECT_EQ(f.dlc, 8);
  const ErrorInfo info = ErrorInfo::from_frame(f);
  EXPECT_EQ(info.protocol_type, CAN_ERR_PROT_TX | CAN_ERR_PROT_STUFF);
  EXPECT_EQ(info.protocol_location, CAN_ERR_PROT_LOC_DATA);
  EXPECT_EQ(info.tx_error_count, 8);
  EXPECT_EQ(info.rx_error_count, 0);
  EXPECT_TRUE(info.has_counters());
  EXPECT_EQ(f.socketcan_id(), 0x20000288U);
  EXPECT_EQ(format_cansend(f), "20000288#0000840A00000800");
}

TEST(Cansend, FormatMatchesSprintCanframe) {
  // %03X / %08X upper case, no separators.
  EXPECT_EQ(format_cansend(Frame::make_data(0x1, std::array<std::uint8_t, 2>{0x0a, 0xff})), "001#0AFF");
  EXPECT_EQ(format_cansend(Frame::make_data(0x18DA01F1, std::array<std::uint8_t, 1>{0x03}, true)),
            "18DA01F1#03");
  EXPECT_EQ(format_cansend(Frame::make_remote(0x7E0, 0)), "7E0#R");
  EXPECT_EQ(format_cansend(Frame::make_error(CAN_ERR_BUSOFF, {})), "20000040#0000000000000000");
}

TEST(Cansend, EveryByteValueAtEveryPositionAndLengthIsItsTwoUpperCaseDigits) {
  // The data bytes come from a table of digit pairs: against printf's %02X for each.
  for (std::uint8_t len = 0; len <= 8; ++len) {
    for (int v = 0; v < 256; ++v) {
      std::array<std::uint8_t, 8> data{};
      for (std::uint8_t i = 0; i < len; ++i) data[i] = static_cast<std::uint8_t>(v + 37 * i);
      std::string want = "7A5#";
      for (std::uint8_t i = 0; i < len; ++i) want += fmt::format("{:02X}", data[i]);
      EXPECT_EQ(format_cansend(Frame::make_data(0x7A5, std::span(data.data(), len))), want);
      want.replace(0, 3, "1ABCDEF5");
      EXPECT_EQ(format_cansend(Frame::make_data(0x1ABCDEF5, std::span(data.data(), len), true)), want);
    }
  }
  // Bytes beyond the DLC are zero in a Frame; a frame's len8 DLC writes its suffix after the 8 bytes.
  Frame f = Frame::make_data(0x10, std::array<std::uint8_t, 8>{1, 2, 3, 4, 5, 6, 7, 0xFE});
  f.dlc = 0xC;
  EXPECT_EQ(format_cansend(f), "010#01020304050607FE_C");
}

TEST(Cansend, RoundTripsEveryShape) {
  for (const char* text : {"000#", "7FF#0102030405060708", "00000000#", "1FFFFFFF#FF", "123#R",
                           "123#R8", "20000080#0000000000000000", "20000004#00080000"}) {
    EXPECT_EQ(format_cansend(parse_cansend(text)), text);
  }
}

TEST(Cansend, Errors) {
  expect_error("G23#00", 1, "expected a hex CAN identifier");
  expect_error("123DEADBEEF", 12, "expected '#' after the identifier");  // 11 hex digits, no '#'
  expect_error("12#00", 1, "3 hex digits (standard) or 8 (extended)");
  expect_error("1234#00", 1, "3 hex digits (standard) or 8 (extended)");
  expect_error("123456789#00", 1, "3 hex digits (standard) or 8 (extended)");
  expect_error("800#00", 1, "standard identifier above 7FF");
  expect_error("80000000#00", 1, "extended identifier above 1FFFFFFF");
  expect_error("123#DEADBEEG", 12, "found 'G'");
  expect_error("123#DEADBEEG", 12, "second hex digit");
  expect_error("123#1", 6, "second hex digit");
  expect_error("123#11..22", 8, "expected a hex digit in the data");
  // Columns 5..20 hold 8 bytes; the 9th byte starts at column 21.
  expect_error("123#112233445566778899", 21, "more than 8 data bytes");
  expect_error("123#R9", 6, "remote frame length digit 0..8");
  expect_error("123#R12", 7, "unexpected character after the remote frame");
  expect_error("20000080#R", 10, "an error frame cannot be a remote frame");
  expect_error("123##", 6, "expected the CAN FD flags digit after '##'");
  expect_error("123##G00", 6, "expected the CAN FD flags digit");
  expect_error("123##100112", 12, "second hex digit");
  expect_error("20000080##100", 10, "an error frame cannot be a CAN FD frame");
  expect_error("123##1" + std::string(130, '0'), 135, "more than 64 data bytes (CAN FD)");
  expect_error("123#1122334455667788_8", 22, "DLC digit 9..F after '_'");
  expect_error("123#R8_", 8, "DLC digit 9..F after '_'");
  expect_error("123#11_9", 7, "only follow 8 data bytes");
  expect_error("", 1, "expected a hex CAN identifier");
}

// candump -8 (len8_dlc): a classical DLC 9..15 after exactly 8 bytes ("R8_F" for remote).
TEST(Cansend, Len8DlcSuffixReadAndWritten) {
  const Frame f = parse_cansend("123#1122334455667788_C");
  EXPECT_EQ(f.dlc, 12);
  EXPECT_FALSE(f.is_fd());
  EXPECT_EQ(f.payload().size(), 8U);
  EXPECT_EQ(f.data[7], 0x88);
  EXPECT_EQ(format_cansend(f), "123#1122334455667788_C");
  const Frame r = parse_cansend("12345678#R8_F");
  EXPECT_TRUE(r.is_remote());
  EXPECT_EQ(r.dlc, 15);
  EXPECT_EQ(format_cansend(r), "12345678#R8_F");
}

TEST(Cansend, ErrorTextNamesOriginLineAndColumn) {
  try {
    parse_cansend("123#XY", "--frame");
    FAIL();
  } catch (const TraceParseError& e) {
    EXPECT_STREQ(e.what(), "--frame:1:5: error: expected a hex digit in the data, found 'X'");
  }
}

}  // namespace
}  // namespace hil::can

namespace hil::can {
namespace {

TEST(Cansend, EveryByteValueInEveryPositionUpperAndLowerCase) {
  const char* hex_upper = "0123456789ABCDEF";
  const char* hex_lower = "0123456789abcdef";
  for (int value = 0; value < 256; ++value) {
    for (int pos = 0; pos < 8; ++pos) {
      std::string upper = "123#";
      std::string lower = "123#";
      for (int k = 0; k < 8; ++k) {
        const int b = k == pos ? value : (k * 37 + 11) & 0xFF;
        upper += hex_upper[b >> 4];
        upper += hex_upper[b & 0xF];
        lower += hex_lower[b >> 4];
        lower += hex_lower[b & 0xF];
      }
      const Frame f = parse_cansend(lower);
      ASSERT_EQ(f.dlc, 8);
      ASSERT_EQ(f.data[static_cast<std::size_t>(pos)], value) << lower;
      ASSERT_EQ(format_cansend(f), upper);
    }
  }
}

TEST(Cansend, EveryNonHexCharacterInEveryPositionIsReported) {
  for (int c = 1; c < 256; ++c) {
    const char ch = static_cast<char>(c);
    if (std::string_view("0123456789ABCDEFabcdef").find(ch) != std::string_view::npos) continue;
    if (ch == '.' || ch == '_' || ch == ' ' || ch == '\t' || ch == '\r') continue;
    for (std::size_t pos = 0; pos < 16; ++pos) {
      // Right after the '#', "##" means CAN FD and 'R' a remote frame (tested above).
      if (pos == 0 && (ch == '#' || ch == 'R' || ch == 'r')) continue;
      std::string text = "123#0011223344556677";
      text[4 + pos] = ch;
      try {
        parse_cansend(text);
        ADD_FAILURE() << "accepted byte " << c << " at " << pos;
      } catch (const TraceParseError& e) {
        ASSERT_EQ(e.column(), 5 + pos) << "byte " << c << ": " << e.what();
      }
    }
  }
}

// The data of a 64-byte CAN FD frame is read 16 digits at a time (8 at a time, then one
// byte at a time, at its end): every byte value in every position, digits of both cases.
TEST(Cansend, CanFdPayloadEveryByteValueInEveryPositionBothCases) {
  const char* hex_upper = "0123456789ABCDEF";
  const char* hex_lower = "0123456789abcdef";
  for (int value = 0; value < 256; ++value) {
    for (std::size_t pos = 0; pos < 64; ++pos) {
      std::string mixed = "123##1";
      std::string upper = "123##5";
      std::array<std::uint8_t, 64> bytes{};
      for (std::size_t k = 0; k < 64; ++k) {
        bytes[k] = static_cast<std::uint8_t>(k == pos ? value : (k * 37 + 11) & 0xFF);
        const char* digits = (k + static_cast<std::size_t>(value)) % 3 == 0 ? hex_lower : hex_upper;
        mixed += digits[bytes[k] >> 4];
        mixed += hex_lower[bytes[k] & 0xF];
        upper += hex_upper[bytes[k] >> 4];
        upper += hex_upper[bytes[k] & 0xF];
      }
      const Frame f = parse_cansend(mixed);
      ASSERT_EQ(f, Frame::make_fd(0x123, bytes, false, true)) << mixed;
      ASSERT_EQ(format_cansend(f), upper);
    }
  }
}

// Every character that is no hex digit, in every position of a 64-byte payload, is
// reported at its column: the characters next to the digit ranges ('/', ':', '@', 'G',
// '`', 'g') and those with the top bit set included.
TEST(Cansend, CanFdPayloadEveryNonHexCharacterInEveryPositionIsReported) {
  std::string hex;
  for (int k = 0; k < 64; ++k) hex += fmt::format("{:02X}", (k * 37 + 11) & 0xFF);
  for (int c = 1; c < 256; ++c) {
    const char ch = static_cast<char>(c);
    if (std::string_view("0123456789ABCDEFabcdef").find(ch) != std::string_view::npos) continue;
    if (ch == '.' || ch == ' ' || ch == '\t' || ch == '\r') continue;  // a separator, the end
    for (std::size_t pos = 0; pos < hex.size(); ++pos) {
      std::string text = "123##1" + hex;
      text[6 + pos] = ch;
      try {
        parse_cansend(text);
        ADD_FAILURE() << "accepted byte " << c << " at " << pos;
      } catch (const TraceParseError& e) {
        ASSERT_EQ(e.column(), 7 + pos) << "byte " << c << ": " << e.what();
      }
    }
  }
}

// The parser reads a payload 16 hex digits at a time from a buffer that goes on after the
// line (a candump log's next lines): a chunk whose digits end at a blank ends the payload
// there, whatever follows. Every length of both formats, with every end of a frame the
// syntax has, with and without the next line behind it; the bytes after the payload are
// zero, and the frame ends where the blank is.
TEST(Cansend, PayloadsOfEveryLengthEndAtTheBlankAfterThemWhateverFollows) {
  const std::string after_line = "\n(0000000001.000000) can0 7FF##F" + std::string(128, 'A') + "\n";
  for (const bool fd : {true, false}) {
    for (std::size_t n = 0; n <= (fd ? 64U : 8U); ++n) {
      std::array<std::uint8_t, 64> bytes{};
      std::string hex;
      for (std::size_t k = 0; k < n; ++k) {
        bytes[k] = static_cast<std::uint8_t>((k * 53 + 7) & 0xFF);
        hex += fmt::format("{:02x}", bytes[k]);
      }
      for (const std::string end : {"", " R", "\t", "\r"}) {
        for (const bool more : {true, false}) {
          const std::string text = (fd ? "123##1" : "123#") + hex + end + (more ? after_line : "\n");
          Frame f;
          detail::FrameSyntaxError error;
          const char* stop = detail::parse_frame_text(text.data(), text.data() + text.size() - 1, f, error);
          ASSERT_NE(stop, nullptr) << text;
          EXPECT_EQ(static_cast<std::size_t>(stop - text.data()), (fd ? 6 : 4) + 2 * n) << text;
          EXPECT_EQ(f.fdf, fd);
          EXPECT_EQ(f.dlc, fd ? fd_length_to_dlc(n) : n) << text;
          EXPECT_EQ(f.data, bytes) << text;  // the padding and the rest zero
        }
      }
      // The failing side: one digit fewer, the last byte lacks its second digit.
      if (n > 0) {
        const std::string text = (fd ? "123##1" : "123#") + hex.substr(0, 2 * n - 1) + " " + after_line;
        Frame f;
        detail::FrameSyntaxError error;
        EXPECT_EQ(detail::parse_frame_text(text.data(), text.data() + text.size() - 1, f, error), nullptr) << text;
        EXPECT_EQ(error.offset, (fd ? 6 : 4) + 2 * n - 1) << text;
        EXPECT_STREQ(error.message, "expected the second hex digit of a data byte") << text;
      }
    }
  }
}

// CAN FD payloads are decoded 32 digits at a time with AVX2 where the processor has it:
// random '##' frames, well-formed and spoilt (a separator, a bad or missing digit, too
// many bytes, text after them), each in a buffer that goes on, must give the same frame,
// end or error with the AVX2 path and without it. The frames differ from one another, so
// a path that read a chunk wrong would not agree by chance.
TEST(Cansend, FdPayloadsReadTheSameWithAndWithoutAvx2) {
  std::mt19937_64 rng(20261216);
  const char* const kHexDigits = "0123456789ABCDEFabcdef";
  int errors = 0, frames = 0;
  for (int i = 0; i < 100'000; ++i) {
    const std::uint64_t r = rng();
    std::string text = (r & 1U) ? "12345678##" : "7FF##";
    text += kHexDigits[(r >> 1) % 16];
    const std::size_t digits = (r >> 8) % 140;  // up to 70 bytes, odd counts included
    for (std::size_t k = 0; k < digits; ++k) text += kHexDigits[rng() % 22];
    switch ((r >> 16) % 8) {
      case 0: {  // a bad character somewhere in the payload
        const std::size_t at = text.size() - digits + (digits ? rng() % digits : 0);
        if (at < text.size()) text[at] = "G.x_#-"[rng() % 6];
        break;
      }
      case 1: text += "."; break;  // a separator at the end
      case 2: text += "Z"; break;  // text right after the payload
      default: break;
    }
    text += "\t \r\n"[(r >> 24) % 4];
    text += std::string((r >> 26) % 80, '0') + "\n";
    const char* end = text.data() + text.size() - 1;
    Frame with, without;
    detail::FrameSyntaxError e_with, e_without;
    const bool before = detail::use_hex_avx2(true);
    const char* stop_with = detail::parse_frame_text(text.data(), end, with, e_with);
    detail::use_hex_avx2(false);
    const char* stop_without = detail::parse_frame_text(text.data(), end, without, e_without);
    detail::use_hex_avx2(before);
    ASSERT_EQ(stop_with, stop_without) << text;
    if (stop_with == nullptr) {
      ++errors;
      ASSERT_EQ(e_with.offset, e_without.offset) << text;
      ASSERT_STREQ(e_with.message, e_without.message) << text;
    } else {
      ++frames;
      ASSERT_EQ(with, without) << text;
    }
  }
  EXPECT_GT(errors, 10'000);
  EXPECT_GT(frames, 10'000);
  if (!detail::hex_avx2_available()) GTEST_SKIP() << "this processor has no AVX2: one path compared with itself";
}

// Separators and identifiers of 3 and 8 digits in a buffer that goes on: read as the
// short texts are.
TEST(Cansend, SeparatorsAndBothIdentifierWidthsInALongBuffer) {
  const std::string tail = " " + std::string(64, '0') + "\n";
  for (const std::string frame : {"123##1DE.AD.BE.EF", "12345678##0.01.02.03.04.05.06.07.08.09.0A.0B.0C",
                                   "7FF#11.22.33", "1FFFFFFF#.01.02.03.04.05.06.07.08", "20000080#0000000000000000"}) {
    const std::string text = frame + tail;
    Frame f;
    detail::FrameSyntaxError error;
    const char* stop = detail::parse_frame_text(text.data(), text.data() + text.size() - 1, f, error);
    ASSERT_NE(stop, nullptr) << frame;
    EXPECT_EQ(static_cast<std::size_t>(stop - text.data()), frame.size());
    EXPECT_EQ(f, parse_cansend(frame)) << frame;
  }
  // The failing side: widths of 4 and 7 digits before '#'.
  for (const std::string frame : {"1234#00", "1234567#00", "123#0G"}) {
    const std::string text = frame + tail;
    Frame f;
    detail::FrameSyntaxError error;
    EXPECT_EQ(detail::parse_frame_text(text.data(), text.data() + text.size() - 1, f, error), nullptr) << frame;
  }
}

TEST(Cansend, CanFdFramesWithTheirFlagsDigit) {
  std::array<std::uint8_t, 12> twelve{};
  twelve[0] = 0xDE;
  twelve[11] = 0x01;
  // flags 5 = CANFD_FDF | CANFD_BRS, as candump prints a received BRS frame.
  EXPECT_EQ(parse_cansend("123##5DE0000000000000000000001"), Frame::make_fd(0x123, twelve, false, true));
  EXPECT_EQ(parse_cansend("12345678##2"), Frame::make_fd(0x12345678, std::span<const std::uint8_t>{}, true, false, true));
  EXPECT_EQ(parse_cansend("123##0DE.AD"), Frame::make_fd(0x123, std::array<std::uint8_t, 2>{0xDE, 0xAD}));
  // 10 bytes are no FD length: padded with zeros to 12 (DLC 9).
  const Frame padded = parse_cansend("123##100112233445566778899");
  EXPECT_EQ(padded.dlc, 9);
  EXPECT_EQ(padded.payload().size(), 12U);
  EXPECT_EQ(padded.data[9], 0x99);
  EXPECT_EQ(padded.data[10], 0);
  // Written back as candump writes it on kernels that set CANFD_FDF (4).
  EXPECT_EQ(format_cansend(Frame::make_fd(0x123, twelve, false, true)), "123##5DE0000000000000000000001");
  EXPECT_EQ(format_cansend(Frame::make_fd(0x1FFFFFFF, std::span<const std::uint8_t>{}, true, false, true)),
            "1FFFFFFF##6");
  std::array<std::uint8_t, 64> full{};
  full.fill(0xAB);
  const Frame big = Frame::make_fd(0x1FFFFFFF, full, true, true, true);
  const std::string text = format_cansend(big);
  EXPECT_EQ(text.size(), kMaxCansendChars);
  EXPECT_EQ(parse_cansend(text), big);
}

}  // namespace
}  // namespace hil::can
