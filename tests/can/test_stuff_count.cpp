// The byte-wise stuff counter shared by the fast exact lengths, against the bit-by-bit
// stuffing rule of bitstuff.hpp (count_stuff_bits), and the parallel CRC-15 of short
// messages against the byte-serial one.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "can/bitstuff.hpp"
#include "can/crc15.hpp"
#include "can/stuff_count.hpp"

namespace hil::can {
namespace {

// The bits a reference count sees: a prefix that leaves the state (last, run) without a
// stuff bit (the complement, then `run` copies of `last`), then the bytes MSB first.
std::vector<std::uint8_t> bits_of(unsigned last, unsigned run, const std::vector<std::uint8_t>& bytes) {
  std::vector<std::uint8_t> bits{static_cast<std::uint8_t>(1U - last)};
  for (unsigned i = 0; i < run; ++i) bits.push_back(static_cast<std::uint8_t>(last));
  for (std::uint8_t b : bytes)
    for (int i = 7; i >= 0; --i) bits.push_back(static_cast<std::uint8_t>((b >> i) & 1U));
  return bits;
}

TEST(StuffCount, EqualsTheBitByBitRuleFromEveryState) {
  std::mt19937_64 rng(20261215);
  for (int trial = 0; trial < 200'000; ++trial) {
    const unsigned last = static_cast<unsigned>(rng() & 1U);
    const unsigned run = static_cast<unsigned>(rng() % 4) + 1;
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(rng() % 12) + 1);
    const std::uint64_t style = rng();
    for (std::size_t k = 0; k < bytes.size(); ++k) {  // runs of zeros and ones, and noise
      const unsigned s = (style >> (2 * k)) & 3U;
      bytes[k] = s == 0 ? 0x00 : s == 1 ? 0xFF : static_cast<std::uint8_t>(rng());
    }
    detail::StuffCounter counter{detail::stuff_state(last, run)};
    counter.feed(bytes.data(), bytes.size());
    const std::vector<std::uint8_t> bits = bits_of(last, run, bytes);
    const int all = count_stuff_bits(bits);
    const int before_last = count_stuff_bits(std::span<const std::uint8_t>(bits.data(), bits.size() - 1));
    ASSERT_EQ(static_cast<int>(counter.stuffed), all) << "trial " << trial;
    ASSERT_EQ(static_cast<int>(counter.trailing()), all - before_last) << "trial " << trial;
  }
}

// StuffSteps (one byte at a time, for straight-line callers) is feed()'s count: the same
// stuff bits and state from every state, for runs of 0..12 bytes, with enough differing
// counts for agreement to mean something.
TEST(StuffCount, StepsCountAsTheLoopDoes) {
  std::mt19937_64 rng(20261219);
  std::vector<int> lengths_seen(13, 0);
  int stuffed_counts[16] = {};
  for (int trial = 0; trial < 200'000; ++trial) {
    const unsigned state = detail::stuff_state(static_cast<unsigned>(rng() & 1U), static_cast<unsigned>(rng() % 4) + 1);
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(rng() % 13));
    const std::uint64_t style = rng();
    for (std::size_t k = 0; k < bytes.size(); ++k) {
      const unsigned s = (style >> (2 * k)) & 3U;
      bytes[k] = s == 0 ? 0x00 : s == 1 ? 0xFF : static_cast<std::uint8_t>(rng());
    }
    detail::StuffCounter loop{state};
    loop.feed(bytes.data(), bytes.size());
    detail::StuffSteps steps{state};
    for (const std::uint8_t b : bytes) steps.step(b);
    ASSERT_EQ(steps.stuffed(), loop.stuffed) << "trial " << trial;
    ASSERT_EQ(steps.state(), loop.state) << "trial " << trial;
    ++lengths_seen[bytes.size()];
    ++stuffed_counts[std::min(loop.stuffed, 15U)];
  }
  for (const int seen : lengths_seen) EXPECT_GT(seen, 10'000);
  int distinct = 0;
  for (const int c : stuffed_counts) distinct += c > 100 ? 1 : 0;
  EXPECT_GE(distinct, 8);
}

TEST(StuffCount, HandCountedRuns) {
  // From (0, run 1) after a dominant SOF: 0000 completes five zeros (one stuff bit, a
  // recessive one that starts a run), then 1111 completes five ones with it (another,
  // after the byte's last bit).
  detail::StuffCounter a{detail::stuff_state(0, 1)};
  a.feed(0x0F);
  EXPECT_EQ(a.stuffed, 2U);
  EXPECT_EQ(a.trailing(), 1U);
  // 0000 0111: the stuff bit after the fifth zero, then 0 111 leaves (1, run 3).
  detail::StuffCounter d{detail::stuff_state(0, 1)};
  d.feed(0x07);
  EXPECT_EQ(d.stuffed, 1U);
  EXPECT_EQ(d.trailing(), 0U);
  EXPECT_EQ(d.state, detail::stuff_state(1, 3));
  // 01010101 from (1, run 1) leaves (1, run 1) and stuffs nothing.
  detail::StuffCounter b{detail::stuff_state(1, 1)};
  b.feed(0x55);
  EXPECT_EQ(b.stuffed, 0U);
  EXPECT_EQ(b.state, detail::stuff_state(1, 1));
  // A fifth recessive bit as the byte's last bit: a stuff bit follows it.
  detail::StuffCounter c{detail::stuff_state(0, 1)};
  c.feed(0x1F);
  EXPECT_EQ(c.stuffed, 1U);
  EXPECT_EQ(c.trailing(), 1U);
}

TEST(Crc15Short, EqualsTheSerialCrcOfEveryLength) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20'000; ++trial) {
    std::uint8_t bytes[16];
    for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(rng());
    const std::size_t n = static_cast<std::size_t>(rng() % 16) + 1;
    ASSERT_EQ(crc15_short(bytes, n), crc15_bytes(std::span<const std::uint8_t>(bytes, n))) << "trial " << trial;
  }
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc15_short(check, sizeof check), 0x059E);
}

}  // namespace
}  // namespace hil::can
