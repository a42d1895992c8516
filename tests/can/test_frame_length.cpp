#include "can/frame_length.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "bit_strings.hpp"
#include "can/bitstuff.hpp"
#include "can/error_frame.hpp"
#include "can/stuff_count.hpp"

namespace hil::can {
namespace {

TEST(FrameLength, WorstCaseMatchesDavisFormula) {
  // Davis et al. 2007 eq. 15: 8n + g + 13 + floor((g + 8n - 1) / 4), g = 34 or 54:
  // n = 0: 34 + 13 + floor(33/4) = 55; each byte adds 8 + 2 = 10 (8n/4 = 2n exactly).
  for (int n = 0; n <= 8; ++n) {
    EXPECT_EQ(frame_bits_worst_case(false, n), 55 + 10 * n);
    EXPECT_EQ(frame_bits_worst_case(true, n), 80 + 10 * n);
    EXPECT_EQ(frame_bits_no_stuffing(false, n), 47 + 8 * n);
    EXPECT_EQ(frame_bits_no_stuffing(true, n), 67 + 8 * n);
  }
}

TEST(FrameLength, ExactCountsOfHandWorkedFrames) {
  // Stuffed SOF..CRC (test_bitstuff.cpp derives each) + 13 fixed bits.
  const std::array<std::uint8_t, 8> zeros{};
  const std::array<std::uint8_t, 8> ones{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  const std::array<std::uint8_t, 8> aa{0xAA, 0xAA, 0xAA, 0xAA, 0xAA, 0xAA, 0xAA, 0xAA};
  const std::array<std::uint8_t, 8> beef{0xDE, 0xAD, 0xBE, 0xEF, 0x00, 0x11, 0x22, 0x33};
  const std::array<std::uint8_t, 8> seq{1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x000, {})), 34 + 6 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x7FF, {})), 34 + 3 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x123, zeros)), 98 + 14 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x123, ones)), 98 + 13 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x2AA, aa)), 98 + 0 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x123, beef)), 98 + 3 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_data(0x18FEF100, seq, true)), 118 + 12 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_remote(0x7FF, 0)), 34 + 3 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_remote(0x123, 8)), 34 + 1 + 13);
  EXPECT_EQ(frame_bits_exact(Frame::make_remote(0x1FFFFFFF, 0, true)), 54 + 7 + 13);
}

TEST(FrameLength, ModesUseTheBytesOnTheWire) {
  const std::array<std::uint8_t, 3> d{1, 2, 3};
  const Frame data = Frame::make_data(0x100, d);
  EXPECT_EQ(frame_bits(data, LengthMode::worst_case), 55 + 30);
  EXPECT_EQ(frame_bits(data, LengthMode::no_stuffing), 47 + 24);
  EXPECT_EQ(frame_bits(data, LengthMode::exact), frame_bits_exact(data));
  // A remote frame requesting 8 bytes carries none: n = 0.
  const Frame remote = Frame::make_remote(0x100, 8, true);
  EXPECT_EQ(frame_bits(remote, LengthMode::worst_case), 80);
  EXPECT_EQ(frame_bits(remote, LengthMode::no_stuffing), 67);
  EXPECT_THROW(frame_bits(Frame::make_error(CAN_ERR_BUSOFF, {}), LengthMode::exact),
               std::invalid_argument);
  EXPECT_THROW(frame_bits_exact(Frame::make_error(CAN_ERR_BUSOFF, {})), std::invalid_argument);
}

TEST(FrameLength, CanbusloadCountsRemoteDlcAsData) {
  // canframelen.c copies can_dlc data bytes into its bitmap even for RTR frames, so
  // canbusload charges a remote frame with DLC 8 like 8 zero data bytes, RTR bit set:
  //   0 | 00100100011 | 1 0 0 | 1000 | 64 zeros | CRC, stuffed (by the string model).
  const Frame remote = Frame::make_remote(0x123, 8);
  const std::string bits =
      test::strip("0 00100100011 1 0 0 1000") + std::string(64, '0');
  const std::string wire = test::stuff(bits + test::crc_by_long_division(bits));
  EXPECT_EQ(canbusload_frame_bits(remote, LengthMode::exact),
            static_cast<int>(wire.size()) + 13);
  EXPECT_NE(canbusload_frame_bits(remote, LengthMode::exact), frame_bits_exact(remote));
  EXPECT_EQ(canbusload_frame_bits(remote, LengthMode::worst_case), 55 + 80);
  EXPECT_EQ(canbusload_frame_bits(remote, LengthMode::no_stuffing), 47 + 64);
  // Everything else is the same figure.
  const Frame r0 = Frame::make_remote(0x123, 0);
  EXPECT_EQ(canbusload_frame_bits(r0, LengthMode::exact), frame_bits_exact(r0));
  const std::array<std::uint8_t, 2> d{0xF0, 0x0F};
  const Frame data = Frame::make_data(0x1234567, d, true);
  for (LengthMode m : {LengthMode::exact, LengthMode::worst_case, LengthMode::no_stuffing}) {
    EXPECT_EQ(canbusload_frame_bits(data, m), frame_bits(data, m));
  }
}

TEST(FrameLength, ParseAndNameModes) {
  for (LengthMode m : {LengthMode::exact, LengthMode::worst_case, LengthMode::no_stuffing}) {
    EXPECT_EQ(parse_length_mode(to_string(m)), m);
  }
  EXPECT_STREQ(to_string(LengthMode::worst_case), "worst-case");
  EXPECT_THROW(parse_length_mode("exactly"), std::invalid_argument);
}

TEST(FrameLength, ClassicalDlcAbove8SendsTheDlcWith8Bytes) {
  const std::array<std::uint8_t, 8> d{0x00, 0xFF, 0x12, 0x34, 0x56, 0x78, 0x9A, 0xBC};
  for (std::uint8_t dlc = 9; dlc <= 15; ++dlc) {
    const Frame f = Frame::make_data_dlc(0x2A5, dlc, d);
    const EncodedFrame e = encode_frame(f);
    // The 4 DLC bits on the wire are the DLC, not the byte count.
    std::uint32_t dlc_bits = 0;
    for (int i = 0; i < e.stuffed_size; ++i) {
      if (e.fields[i] == FrameField::dlc && !e.is_stuff_bit[i]) dlc_bits = dlc_bits << 1 | e.bits[i];
    }
    EXPECT_EQ(dlc_bits, dlc);
    EXPECT_EQ(e.unstuffed_size, 19 + 64 + 15);
    EXPECT_EQ(frame_bits_exact(f), e.stuffed_size + kFixedTailBits + kIntermissionBits);
    EXPECT_EQ(frame_bits(f, LengthMode::no_stuffing), frame_bits_no_stuffing(false, 8));
    EXPECT_EQ(frame_bits(f, LengthMode::worst_case), frame_bits_worst_case(false, 8));
  }
}

TEST(FrameLength, ClassicalFunctionsRefuseFdFrames) {
  const std::array<std::uint8_t, 8> d{};
  const Frame f = Frame::make_fd(0x123, d);
  EXPECT_THROW(frame_bits_exact(f), std::invalid_argument);
  EXPECT_THROW(frame_bits(f, LengthMode::worst_case), std::invalid_argument);
  EXPECT_THROW(encode_frame(f), std::invalid_argument);
}

// A random frame of any kind; data drawn so that long runs (0x00, 0xFF) are common.
Frame random_frame(std::mt19937_64& rng) {
  const std::uint64_t r = rng();
  const bool extended = (r & 1U) != 0;
  const bool remote = (r & 6U) == 0;  // one in four
  const auto dlc = static_cast<std::uint8_t>((r >> 3) % 9);
  std::uint32_t id = static_cast<std::uint32_t>(r >> 8);
  switch ((r >> 40) & 3U) {  // identifiers with long runs too
    case 0: id = 0; break;
    case 1: id = 0xFFFFFFFFU; break;
    default: break;
  }
  id &= extended ? kMaxExtendedId : kMaxStandardId;
  if (remote) return Frame::make_remote(id, dlc, extended);
  std::array<std::uint8_t, 8> bytes{};
  const std::uint64_t d = rng();
  const std::uint64_t style = rng();
  for (int i = 0; i < dlc; ++i) {
    switch ((style >> (2 * i)) & 3U) {
      case 0: bytes[i] = 0x00; break;
      case 1: bytes[i] = 0xFF; break;
      default: bytes[i] = static_cast<std::uint8_t>(d >> (8 * i)); break;
    }
  }
  return Frame::make_data(id, std::span<const std::uint8_t>(bytes.data(), dlc), extended);
}

TEST(FrameLength, FastExactEqualsReferenceOnAMillionRandomFrames) {
  std::mt19937_64 rng(20260101);
  int min_bits = 1000;
  int max_bits = 0;
  for (int i = 0; i < 1'000'000; ++i) {
    const Frame f = random_frame(rng);
    const EncodedFrame e = encode_frame(f);
    const int reference = e.stuffed_size + kFixedTailBits + kIntermissionBits;
    const int fast = frame_bits_exact(f);
    ASSERT_EQ(fast, reference) << "frame " << i << " id 0x" << std::hex << f.id;
    const int n = static_cast<int>(f.payload().size());
    ASSERT_GE(fast, frame_bits_no_stuffing(f.extended, n));
    ASSERT_LE(fast, frame_bits_worst_case(f.extended, n));
    min_bits = std::min(min_bits, fast);
    max_bits = std::max(max_bits, fast);
  }
  // The sample must reach both ends: a stuff-free remote frame and long stuffed frames.
  EXPECT_EQ(min_bits, 47);
  EXPECT_GE(max_bits, 150);
}

// frame_bits_exact() takes its counting loop compiled for BMI2 where the processor has it
// (stuff_count.hpp): the loop compiled for any processor must give the same length on
// every frame, and the reference encoder's; a changed byte must change the length often
// enough that agreeing shows something.
TEST(FrameLength, TheExactLengthOfEveryBuildIsTheReferencesOne) {
  std::mt19937_64 rng(20261216);
  int changed = 0;
  for (int i = 0; i < 200'000; ++i) {
    const Frame f = random_frame(rng);
    const int portable = detail::frame_bits_exact_portable(f);
    ASSERT_EQ(portable, encode_frame(f).stuffed_size + kFixedTailBits + kIntermissionBits) << "frame " << i;
    ASSERT_EQ(frame_bits_exact(f), portable) << "frame " << i;
    const std::size_t n = f.payload().size();
    if (f.is_data() && n > 0) {
      Frame g = f;
      g.data[n - 1] ^= 0x0F;
      if (detail::frame_bits_exact_portable(g) != portable) ++changed;
    }
  }
  EXPECT_GT(changed, 10'000);
  if (!detail::stuff_bmi2_available()) GTEST_SKIP() << "no BMI2: the portable loop compared with itself";
}

// A header kept from one frame measures every frame of that header from its data alone:
// equal to frame_bits_exact() (both builds of the loop) and to the reference encoder, for
// headers of every stuffing state and data of every kind.
TEST(FrameLength, TheLengthFromAKeptHeaderIsTheFramesOwn) {
  std::mt19937_64 rng(20261217);
  std::array<int, 8> states{};  // headers seen ending in each stuffing state
  int remote = 0, long_dlc = 0, differs_from_first = 0;
  for (int i = 0; i < 200'000; ++i) {
    Frame first = random_frame(rng);
    if (i % 8 == 0 && first.is_data() && first.dlc == 8) {  // DLC 9..15 carry 8 bytes too
      first.dlc = static_cast<std::uint8_t>(9 + i / 8 % 7);
      ++long_dlc;
    }
    const ExactHeader header = exact_header(first);
    ++states[header.state / 8U];
    if (first.is_remote()) ++remote;
    ASSERT_EQ(header.data_bytes, first.data_length());
    // A later frame of the same header, other data.
    Frame next = random_frame(rng);
    next.id = first.id;
    next.extended = first.extended;
    next.kind = first.kind;
    next.dlc = first.dlc;
    if (first.is_remote()) next.data = first.data;
    for (const Frame& f : {first, next}) {
      const int reference = encode_frame(f).stuffed_size + kFixedTailBits + kIntermissionBits;
      ASSERT_EQ(frame_bits_exact(header, f.data.data()), reference) << "frame " << i;
      ASSERT_EQ(detail::frame_bits_exact_portable(header, f.data.data()), reference) << "frame " << i;
    }
    if (frame_bits_exact(next) != frame_bits_exact(first)) ++differs_from_first;
  }
  for (const int seen : states) EXPECT_GT(seen, 1000);
  EXPECT_GT(remote, 20'000);
  EXPECT_GT(long_dlc, 1500);
  EXPECT_GT(differs_from_first, 50'000);
}

TEST(FrameLength, AHeaderIsRefusedAsTheFrameIs) {
  const std::array<std::uint8_t, 8> d{};
  EXPECT_THROW(exact_header(Frame::make_fd(0x123, d)), std::invalid_argument);
  EXPECT_THROW(exact_header(Frame::make_error(CAN_ERR_PROT, d)), std::invalid_argument);
  Frame f = Frame::make_data(0x123, d);
  f.dlc = 16;
  EXPECT_THROW(exact_header(f), std::invalid_argument);
}

}  // namespace
}  // namespace hil::can
