#include "can/exact_bits_memo.hpp"

#include <gtest/gtest.h>

#include <array>
#include <random>
#include <vector>

#include "can/bitstuff.hpp"
#include "can/error_frame.hpp"
#include "can/frame_length.hpp"

namespace hil::can {
namespace {

int reference_bits(const Frame& f) { return encode_frame(f).stuffed_size + kFixedTailBits + kIntermissionBits; }

// A byte with long runs often (0x00, 0xFF), else any.
std::uint8_t random_byte(std::mt19937_64& rng) {
  const std::uint64_t r = rng();
  switch (r & 3U) {
    case 0: return 0x00;
    case 1: return 0xFF;
    default: return static_cast<std::uint8_t>(r >> 8);
  }
}

// A new header: standard or extended, data or remote, DLC 0..15.
Frame random_header_frame(std::mt19937_64& rng) {
  const std::uint64_t r = rng();
  const bool extended = (r & 1U) != 0;
  const bool remote = (r & 6U) == 0;
  const auto dlc = static_cast<std::uint8_t>((r >> 3) % 16);
  std::uint32_t id = static_cast<std::uint32_t>(r >> 8);
  switch ((r >> 40) & 3U) {
    case 0: id = 0; break;
    case 1: id = 0xFFFFFFFFU; break;
    default: break;
  }
  id &= extended ? kMaxExtendedId : kMaxStandardId;
  if (remote) return Frame::make_remote(id, static_cast<std::uint8_t>(dlc % 9), extended);
  std::array<std::uint8_t, 8> bytes{};
  const std::size_t n = classical_dlc_to_length(dlc);
  for (std::size_t i = 0; i < n; ++i) bytes[i] = random_byte(rng);
  return Frame::make_data_dlc(id, dlc, std::span<const std::uint8_t>(bytes.data(), n), extended);
}

// The next frame a sender loads: mostly the same header with a few bytes changed (a
// counter, a signal), sometimes the same frame, sometimes another header.
Frame next_frame(const Frame& last, std::mt19937_64& rng) {
  const std::uint64_t r = rng() % 16;
  if (r == 0) return random_header_frame(rng);
  Frame f = last;
  if (r == 1) return f;  // the payload repeats
  const std::size_t n = f.data_length();
  if (n == 0) return f;
  const int changes = 1 + static_cast<int>(rng() % 3);
  for (int c = 0; c < changes; ++c) {
    const std::size_t k = rng() % 4 == 0 ? rng() % n : n - 1 - rng() % std::min<std::size_t>(n, 2);
    f.data[k] = rng() % 2 == 0 ? static_cast<std::uint8_t>(f.data[k] + 1) : random_byte(rng);
  }
  return f;
}

TEST(ExactBitsMemo, EqualsTheBitByBitReferenceOverSendersThatChangeAFewBytes) {
  std::mt19937_64 rng(20261215);
  std::array<ExactBitsMemo, 8> memos;  // eight senders, interleaved
  std::array<Frame, 8> last;
  for (auto& f : last) f = random_header_frame(rng);
  for (int i = 0; i < 400'000; ++i) {
    const std::size_t s = rng() % memos.size();
    last[s] = next_frame(last[s], rng);
    const Frame& f = last[s];
    const int got = memos[s].bits(f);
    ASSERT_EQ(got, reference_bits(f)) << "step " << i << " id 0x" << std::hex << f.id;
    ASSERT_EQ(got, frame_bits_exact(f));
  }
  // Most frames were measured from a kept state, some with a repeated payload.
  std::uint64_t resumed = 0;
  std::uint64_t repeated = 0;
  for (const auto& m : memos) {
    resumed += m.resumed();
    repeated += m.repeated();
  }
  EXPECT_GT(resumed, 300'000U);
  EXPECT_GT(repeated, 20'000U);
}

// The failing side: the kept length is not the answer once a byte changed. A memo that
// returned its last result for the same header (or kept the CRC or the stuff count of the
// old bytes) would miss these, and the comparison above would catch it.
TEST(ExactBitsMemo, AChangedByteChangesTheLengthOftenEnoughToCatchAStaleMemo) {
  std::mt19937_64 rng(20261216);
  ExactBitsMemo memo;
  Frame f = Frame::make_data(0x123, std::array<std::uint8_t, 8>{0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x00});
  int last = memo.bits(f);
  int changed = 0;
  for (int i = 0; i < 1000; ++i) {
    ++f.data[7];
    if (f.data[7] == 0) f.data[6] = random_byte(rng);
    const int now = memo.bits(f);
    ASSERT_EQ(now, reference_bits(f));
    changed += now != last ? 1 : 0;
    last = now;
  }
  EXPECT_GT(changed, 200);
  EXPECT_EQ(memo.resumed(), 1000U);
  EXPECT_EQ(memo.repeated(), 0U);
}

// The header is compared as one word of the frame's identifier, IDE, kind and DLC: a frame
// that differs from the last in one of them only, with the same data bytes, is measured
// afresh. A word that left one of them out would resume from the other header's states.
TEST(ExactBitsMemo, AFrameDifferingOnlyInIdeRtrDlcOrAnIdentifierBitIsMeasuredAfresh) {
  const std::array<std::uint8_t, 8> bytes{0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  const Frame base = Frame::make_data(0x7F0, bytes);
  std::vector<Frame> others;
  Frame f = base;
  f.extended = true;
  others.push_back(f);
  f = base;
  f.kind = FrameKind::remote;
  others.push_back(f);
  f = base;
  f.dlc = 7;
  others.push_back(f);
  // Identifiers one bit away from the base's whose length differs (so that a stale memo's
  // answer would be wrong), the lowest bit first.
  for (unsigned bit = 0; bit < 11; ++bit) {
    f = base;
    f.id = base.id ^ (1U << bit);
    if (frame_bits_exact(f) != frame_bits_exact(base)) others.push_back(f);
  }
  ASSERT_GE(others.size(), 5U);
  for (const Frame& other : others) {
    ASSERT_NE(frame_bits_exact(other), frame_bits_exact(base)) << "id 0x" << std::hex << other.id;
    ExactBitsMemo memo;
    EXPECT_EQ(memo.bits(base), frame_bits_exact(base));
    EXPECT_EQ(memo.bits(other), reference_bits(other)) << "id 0x" << std::hex << other.id;
    EXPECT_EQ(memo.bits(base), reference_bits(base));
    EXPECT_EQ(memo.resumed(), 0U);
  }
}

TEST(ExactBitsMemo, RefusesWhatFrameBitsExactRefusesAndStaysUsable) {
  ExactBitsMemo memo;
  const Frame ok = Frame::make_data(0x100, std::array<std::uint8_t, 2>{0xAA, 0x00});
  EXPECT_EQ(memo.bits(ok), frame_bits_exact(ok));
  EXPECT_THROW(memo.bits(Frame::make_fd(0x100, std::array<std::uint8_t, 8>{})), std::invalid_argument);
  EXPECT_THROW(memo.bits(Frame::make_error(CAN_ERR_BUSOFF, {})), std::invalid_argument);
  EXPECT_EQ(memo.bits(ok), frame_bits_exact(ok));
  EXPECT_EQ(memo.repeated(), 1U);
}

}  // namespace
}  // namespace hil::can
