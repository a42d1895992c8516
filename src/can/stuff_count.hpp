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
// A byte maps every one of the 8 states to a next state and a number of stuff bits (0..2).
// The table holds that whole map per byte in one 64-bit word, a byte per state: the lookup
// address depends on the data only, never on the state, so the loads of all the bytes of
// a frame are independent. The state is carried as 8 x state, the bit offset of its
// byte, and each byte of the word holds 8 x (next state) in its bits 3..5 and the stuff
// bits in bits 6..7: the word shifted right by the state is the next state's offset in
// its low 6 bits (a shift count is taken mod 64, so the chain from one byte to the next is
// one shift) and the stuff bits above them.
// Whether a stuff bit follows the last bit fed needs no table: it does exactly when the
// last bit on the wire (the state's) is not the last bit of the data.

#include <array>
#include <cstddef>
#include <cstdint>

namespace hil::can::detail {

constexpr std::array<std::uint64_t, 256> make_stuff_table() {
  std::array<std::uint64_t, 256> t{};
  for (unsigned byte = 0; byte < 256; ++byte) {
    for (unsigned state = 0; state < 8; ++state) {
      unsigned last = state / 4;
      unsigned run = state % 4 + 1;
      unsigned stuffed = 0;
      for (int i = 7; i >= 0; --i) {
        const unsigned bit = (byte >> i) & 1U;
        if (bit == last) {
          ++run;
        } else {
          last = bit;
          run = 1;
        }
        if (run == 5) {  // the complement is inserted; it starts the next run
          ++stuffed;
          last = 1 - last;
          run = 1;
        }
      }
      const unsigned next = last * 4 + run - 1;
      t[byte] |= std::uint64_t{(8U * next) | (stuffed << 6)} << (8 * state);
    }
  }
  return t;
}

inline constexpr std::array<std::uint64_t, 256> kStuffTable = make_stuff_table();

/// The stuffing state as the counting loop carries it: 8 x (last_bit * 4 + run - 1).
constexpr unsigned stuff_state(unsigned last_bit, unsigned run) { return 8U * (last_bit * 4U + run - 1U); }

/// Running count over bytes. `state` starts as stuff_state() of the bit before the first
/// byte; after feed(), `stuffed` holds the stuff bits of every byte fed and trailing()
/// whether a stuff bit follows the last bit of the last byte fed (counted in `stuffed`).
struct StuffCounter {
  unsigned state;
  unsigned stuffed = 0;
  unsigned last_bit = 0;  // of the last byte fed

  void feed(std::uint8_t byte) { feed(&byte, 1); }
  void feed(const std::uint8_t* bytes, std::size_t n) {
    if (n == 0) return;
    std::uint64_t x = state;
    std::uint64_t s = 0;  // 64 x the stuff bits: their two bits summed in place
#pragma GCC unroll 4
    for (std::size_t k = 0; k < n; ++k) {
      x = kStuffTable[bytes[k]] >> (x & 63U);
      s += x & 0xC0U;
    }
    state = static_cast<unsigned>(x) & 63U;
    stuffed += static_cast<unsigned>(s >> 6);
    last_bit = bytes[n - 1] & 1U;
  }
  unsigned trailing() const { return ((state >> 5) ^ last_bit) & 1U; }
};

/// feed()'s step for a caller that feeds bytes one at a time in straight-line code (a
/// classical frame's data and CRC, whose count changes from frame to frame, after one jump
/// on the count instead of a loop): the same state and stuff bits as feed() of those bytes.
struct StuffSteps {
  std::uint64_t x;      // 8 x state in the low 6 bits, as StuffCounter::state
  std::uint64_t s = 0;  // 64 x the stuff bits
  [[gnu::always_inline]] void step(std::uint8_t byte) {
    x = kStuffTable[byte] >> (x & 63U);
    s += x & 0xC0U;
  }
  unsigned state() const { return static_cast<unsigned>(x) & 63U; }
  unsigned stuffed() const { return static_cast<unsigned>(s >> 6); }
};

#if defined(__x86_64__) && !defined(__BMI2__)
#define HIL_CAN_STUFF_BMI2 1
/// Whether this processor has BMI1 and BMI2 (read once, when the program starts): the
/// exact lengths then take their counting loop compiled for it (fd_length.cpp,
/// frame_length.cpp), whose chain from byte to byte is one SHRX, one instruction and one
/// cycle, where the baseline's shift by CL takes more.
extern const bool kStuffBmi2;
#endif

/// Whether the exact lengths take their counting loop compiled for BMI2 on this processor
/// (false where that build does not exist: not x86-64, or the baseline has BMI2 already).
inline bool stuff_bmi2_available() {
#if defined(HIL_CAN_STUFF_BMI2)
  return kStuffBmi2;
#else
  return false;
#endif
}

}  // namespace hil::can::detail
