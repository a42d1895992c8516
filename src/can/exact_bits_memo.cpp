#include "can/exact_bits_memo.hpp"

#include <array>
#include <bit>
#include <cstddef>
#include <cstring>

#include "can/classical_header.hpp"
#include "can/crc15.hpp"
#include "can/frame_length.hpp"
#include "can/stuff_count.hpp"

namespace hil::can {
namespace {

// The first `n` data bytes as one word, byte k in bits 8k..8k+7, the rest zero.
std::uint64_t data_word(const std::uint8_t* data, unsigned n) {
  std::uint64_t w;
  std::memcpy(&w, data, 8);
  if constexpr (std::endian::native == std::endian::big) w = __builtin_bswap64(w);
  return n >= 8 ? w : w & ((std::uint64_t{1} << (8 * n)) - 1);
}

// Identifier, IDE, kind (data or remote here) and DLC as one word: a frame is measured
// from the kept state when its word equals the last frame's. Read as the frame's first
// seven bytes, where Frame keeps these four fields (one load, not four); never all ones
// (kNoHeader).
static_assert(offsetof(Frame, id) == 0 && sizeof(Frame::id) == 4 && offsetof(Frame, extended) == 4 &&
                  offsetof(Frame, kind) == 5 && sizeof(FrameKind) == 1 && offsetof(Frame, dlc) == 6 &&
                  offsetof(Frame, data) == 7,
              "header_of() reads the identifier, IDE, kind and DLC as the first 7 bytes");
std::uint64_t header_of(const Frame& frame) {
  std::uint64_t w;
  std::memcpy(&w, &frame, 8);  // the 8th byte, data[0], is masked off
  if constexpr (std::endian::native == std::endian::big) w = __builtin_bswap64(w);
  return w & 0x00FFFFFFFFFFFFFFULL;
}

}  // namespace

// Inlined into bits(): a call's saved registers cost as much as the few bytes it counts.
[[gnu::always_inline]] inline int ExactBitsMemo::finish_from(unsigned first) {
  detail::StuffCounter stuff{state_[first]};
  stuff.stuffed = stuffed_[first];
  const std::uint64_t data = data_;
  for (unsigned k = first; k < n_; ++k) {
    stuff.feed(static_cast<std::uint8_t>(data >> (8 * k)));
    state_[k + 1] = static_cast<std::uint8_t>(stuff.state);
    stuffed_[k + 1] = static_cast<std::uint8_t>(stuff.stuffed);
  }
  const std::array<std::uint8_t, 2> tail = detail::crc15_wire_bytes(crc_);
  stuff.feed(tail.data(), tail.size());
  bits_ = unstuffed_ + 8 * n_ + static_cast<int>(stuff.stuffed) + kFixedTailBits + kIntermissionBits;
  return bits_;
}

int ExactBitsMemo::bits(const Frame& frame) {
  // What frame_bits_exact() refuses, it refuses with its own message.
  if (frame.kind == FrameKind::error || frame.fdf || frame.dlc > kMaxDlcCode) return frame_bits_exact(frame);
  if (header_of(frame) != header_) return measure_all(frame);
  ++resumed_;
  // One word each for the new and the kept data, so that the changed bytes, the CRC's
  // update and the kept data take a few word operations and no loop over the bytes.
  const std::uint64_t now = data_word(frame.data.data(), n_);
  std::uint64_t diff = now ^ data_;
  if (diff == 0) {
    ++repeated_;
    return bits_;
  }
  const unsigned first = static_cast<unsigned>(std::countr_zero(diff)) / 8;
  unsigned crc = crc_;
  const std::uint64_t old = data_;
  do {  // each changed byte
    const unsigned shift = static_cast<unsigned>(std::countr_zero(diff)) & ~7U;
    diff &= ~(std::uint64_t{0xFF} << shift);
    const std::size_t d = n_ - 1U - shift / 8;
    crc ^= detail::kCrc15Span[d][(old >> shift) & 0xFFU] ^ detail::kCrc15Span[d][(now >> shift) & 0xFFU];
  } while (diff != 0);
  data_ = now;
  crc_ = static_cast<std::uint16_t>(crc);
  return finish_from(first);
}

int ExactBitsMemo::measure_all(const Frame& frame) {
  const bool remote = frame.kind == FrameKind::remote;
  const unsigned n = remote ? 0U : static_cast<unsigned>(classical_dlc_to_length(frame.dlc));
  const unsigned rtr = remote ? 1U : 0U;
  std::uint8_t buf[16];
  const detail::ClassicalHeader h = detail::classical_header(frame, rtr, buf);
  const unsigned header = h.bytes;
  const unsigned prefix_mask = h.prefix_mask;
  unstuffed_ = h.unstuffed;
  data_ = data_word(frame.data.data(), n);
  // Byte k of the word is data byte k (the order data_word() reads them in).
  for (unsigned k = 0; k < 8; ++k) buf[header + k] = static_cast<std::uint8_t>(data_ >> (8 * k));

  detail::StuffCounter stuff{detail::stuff_state(1, 1)};
  stuff.feed(buf, header);
  state_[0] = static_cast<std::uint8_t>(stuff.state);
  stuffed_[0] = static_cast<std::uint8_t>(stuff.stuffed);
  buf[0] = static_cast<std::uint8_t>(buf[0] & prefix_mask);
  crc_ = crc15_short(buf, header + n);

  header_ = header_of(frame);
  n_ = static_cast<std::uint8_t>(n);
  return finish_from(0);
}

}  // namespace hil::can
