#pragma once
// The dynamic stuff bits of a bit sequence fed a byte at a time, most significant bit
// first: the one counting loop of the fast exact lengths of classical frames
// (frame_length.cpp) and CAN FD frames (fd_length.cpp). bitstuff.hpp and fd_bitstream.hpp
// hold the bit-by-bit reference encoders the tests check this against.
//
// The stuffing state between bytes is the value of the last bit on the wire (stuff bits
// included) and the length of its run, 1..4 (a run of five is cut at once by a stuff bit,
// which starts the next run): state = last_bit * 4 + (run - 1), 0..7.
//
// A byte maps every one of the 8 states to a next state, a number of stuff bits (0..2) and
// whether a stuff bit follows its last bit. The table holds that whole map per byte, so
// the lookup address depends on the data only, never on the state: the loads of all the
// bytes of a frame are independent, and the chain from one byte to the next is a shift
// and a mask (the state is carried as 6 x state, the bit offset of its field), not a
// dependent table load.
//   next   bits 6s..6s+5 hold 6 x (next state of state s)
//   extra  bits 6s..6s+1 hold the stuff bits of state s, bit 6s+2 whether one follows
//          the byte's last bit

#include <array>
#include <cstddef>
#include <cstdint>

namespace hil::can::detail {

struct StuffEntry {
  std::uint64_t next = 0;
  std::uint64_t extra = 0;
};

constexpr std::array<StuffEntry, 256> make_stuff_table() {
  std::array<StuffEntry, 256> t{};
  for (unsigned byte = 0; byte < 256; ++byte) {
    for (unsigned state = 0; state < 8; ++state) {
      unsigned last = state / 4;
      unsigned run = state % 4 + 1;
      unsigned stuffed = 0;
      unsigned trailing = 0;
      for (int i = 7; i >= 0; --i) {
        const unsigned bit = (byte >> i) & 1U;
        if (bit == last) {
          ++run;
        } else {
          last = bit;
          run = 1;
        }
        trailing = 0;
        if (run == 5) {  // the complement is inserted; it starts the next run
          ++stuffed;
          trailing = 1;
          last = 1 - last;
          run = 1;
        }
      }
      const unsigned next = last * 4 + run - 1;
      t[byte].next |= std::uint64_t{6U * next} << (6 * state);
      t[byte].extra |= std::uint64_t{stuffed | (trailing << 2)} << (6 * state);
    }
  }
  return t;
}

inline constexpr std::array<StuffEntry, 256> kStuffTable = make_stuff_table();

/// The stuffing state as the counting loop carries it: 6 x (last_bit * 4 + run - 1).
constexpr unsigned stuff_state(unsigned last_bit, unsigned run) { return 6U * (last_bit * 4U + run - 1U); }

/// Running count over bytes. `state` starts as stuff_state() of the bit before the first
/// byte; after feed(), `stuffed` holds the stuff bits of every byte fed and `trailing`
/// whether a stuff bit follows the last bit of the last byte fed (counted in `stuffed`).
struct StuffCounter {
  unsigned state;
  unsigned stuffed = 0;
  unsigned trailing = 0;

  void feed(std::uint8_t byte) {
    const StuffEntry& e = kStuffTable[byte];
    const auto x = static_cast<unsigned>(e.extra >> state);
    stuffed += x & 3U;
    trailing = (x >> 2) & 1U;
    state = static_cast<unsigned>(e.next >> state) & 63U;
  }
  void feed(const std::uint8_t* bytes, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) feed(bytes[k]);
  }
};

}  // namespace hil::can::detail
