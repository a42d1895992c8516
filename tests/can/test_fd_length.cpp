#include "can/fd_length.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "can/fd_bitstream.hpp"
#include "fd_random.hpp"

namespace hil::can {
namespace {

TEST(FdLength, WorstCaseAndNoStuffingAreTheKernels) {
  // include/linux/can/length.h: header 22 / 41 bits, CRC field 28 (CRC-17) or 33 (CRC-21)
  // with the delimiter, footer 9, intermission 3; worst case stuffs L into L + (L-1)/4.
  EXPECT_EQ(fd_frame_bits_no_stuffing(false, 0), 22 + 28 + 9 + 3);
  EXPECT_EQ(fd_frame_bits_no_stuffing(false, 16), 22 + 128 + 28 + 9 + 3);
  EXPECT_EQ(fd_frame_bits_no_stuffing(false, 20), 22 + 160 + 33 + 9 + 3);
  EXPECT_EQ(fd_frame_bits_no_stuffing(true, 64), 41 + 512 + 33 + 9 + 3);
  EXPECT_EQ(fd_frame_bits_worst_case(false, 0), 22 + 21 / 4 + 28 + 12);
  EXPECT_EQ(fd_frame_bits_worst_case(true, 64), 553 + 552 / 4 + 33 + 12);
  EXPECT_EQ(fd_frame_bits_worst_case(false, 12), 118 + 117 / 4 + 28 + 12);
  // Non-ISO: no stuff count (4 bits) and one fixed stuff bit fewer.
  EXPECT_EQ(fd_frame_bits_no_stuffing(false, 8, FdFormat::non_iso),
            fd_frame_bits_no_stuffing(false, 8) - 5);
  EXPECT_EQ(fd_frame_bits_no_stuffing(false, 32, FdFormat::non_iso),
            fd_frame_bits_no_stuffing(false, 32) - 5);
}

TEST(FdLength, PhasesOfTheModes) {
  const std::array<std::uint8_t, 8> d{};
  const Frame brs = Frame::make_fd(0x100, d, false, true);
  const Frame plain = Frame::make_fd(0x100, d, false, false);
  // No stuffing: nominal SOF..BRS 17 bits + 13 tail, the rest at the data rate.
  EXPECT_EQ(fd_frame_bits(brs, LengthMode::no_stuffing), (PhaseBits{30, 22 + 64 + 27 - 17}));
  EXPECT_EQ(fd_frame_bits(plain, LengthMode::no_stuffing), (PhaseBits{22 + 64 + 27 + 13, 0}));
  const PhaseBits w = fd_frame_bits(brs, LengthMode::worst_case);
  EXPECT_EQ(w.nominal, 17 + 4 + 13);
  EXPECT_EQ(w.total(), fd_frame_bits_worst_case(false, 8));
  const Frame ext = Frame::make_fd(0x100, d, true, true);
  EXPECT_EQ(fd_frame_bits(ext, LengthMode::worst_case).nominal, 36 + 8 + 13);
  // Classical frames are nominal throughout.
  const Frame c = Frame::make_data(0x100, d);
  EXPECT_EQ(frame_phase_bits(c, LengthMode::exact), (PhaseBits{frame_bits_exact(c), 0}));
  EXPECT_THROW(fd_frame_bits_exact(c), std::invalid_argument);
  EXPECT_THROW(frame_phase_bits(Frame::make_error(0x40, {}), LengthMode::exact), std::invalid_argument);
}

TEST(FdLength, FastExactEqualsReferenceOnAMillionRandomFrames) {
  std::mt19937_64 rng(20261217);
  int min_bits = 10000;
  int max_bits = 0;
  for (int i = 0; i < 1'000'000; ++i) {
    const Frame f = test::random_fd_frame(rng);
    const FdFormat format = (i & 1) ? FdFormat::non_iso : FdFormat::iso;
    const EncodedFdFrame e = encode_fd_frame(f, format);
    const PhaseBits fast = fd_frame_bits_exact(f, format);
    ASSERT_EQ(fast, (PhaseBits{e.nominal_bits, e.data_bits})) << "frame " << i << " id 0x" << std::hex << f.id;
    const int n = static_cast<int>(f.payload().size());
    ASSERT_GE(fast.total(), fd_frame_bits_no_stuffing(f.extended, n, format));
    ASSERT_LE(fast.total(), fd_frame_bits_worst_case(f.extended, n, format));
    ASSERT_EQ(frame_phase_bits(f, LengthMode::exact, format), fast);
    min_bits = std::min(min_bits, fast.total());
    max_bits = std::max(max_bits, fast.total());
  }
  EXPECT_EQ(min_bits, fd_frame_bits_no_stuffing(false, 0, FdFormat::non_iso));
  EXPECT_GE(max_bits, 650);
}

// The stuff count is compiled twice (fd_length.hpp): for any processor and, on x86-64,
// for BMI2, taken where the processor has it. Both must give the reference encoder's
// stuff bits on every frame; and the figure they agree on must be one that a changed
// payload changes, or agreeing would show nothing.
TEST(FdLength, TheStuffCountOfEveryBuildIsTheReferencesOne) {
  std::mt19937_64 rng(20261216);
  int changed = 0;
  const bool bmi2 = detail::stuff_bmi2_available();
  for (int i = 0; i < 200'000; ++i) {
    const Frame f = test::random_fd_frame(rng);
    const auto n = static_cast<unsigned>(f.payload().size());
    const detail::FdStuffCount portable = detail::count_fd_stuff_portable(f, n);
    const EncodedFdFrame e = encode_fd_frame(f, FdFormat::iso);
    const int fixed = fd_frame_bits_no_stuffing(f.extended, static_cast<int>(n));
    ASSERT_EQ(portable.total, e.nominal_bits + e.data_bits - fixed) << "frame " << i;
#if defined(HIL_CAN_STUFF_BMI2)
    if (bmi2) {
      const detail::FdStuffCount fast = detail::count_fd_stuff_bmi2(f, n);
      ASSERT_EQ(fast.total, portable.total) << "frame " << i;
      ASSERT_EQ(fast.nominal, portable.nominal) << "frame " << i;
    }
#endif
    if (n > 0) {
      Frame g = f;
      g.data[n - 1] ^= 0x5A;
      if (detail::count_fd_stuff_portable(g, n).total != portable.total) ++changed;
    }
  }
  EXPECT_GT(changed, 10'000);
  if (!bmi2) GTEST_SKIP() << "this processor has no BMI2: only the portable count was checked";
}

TEST(FdLength, ParseAndNameFormats) {
  EXPECT_EQ(parse_fd_format("iso"), FdFormat::iso);
  EXPECT_EQ(parse_fd_format("non-iso"), FdFormat::non_iso);
  EXPECT_STREQ(to_string(FdFormat::non_iso), "non-iso");
  EXPECT_THROW(parse_fd_format("bosch"), std::invalid_argument);
}

}  // namespace
}  // namespace hil::can
