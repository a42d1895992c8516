#include "can/exact_bits_memo.hpp"

#include <bit>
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

}  // namespace

int ExactBitsMemo::bits(const Frame& frame) {
  // What frame_bits_exact() refuses, it refuses with its own message.
  if (frame.kind == FrameKind::error || frame.fdf || frame.dlc > kMaxDlcCode) return frame_bits_exact(frame);
  const bool remote = frame.kind == FrameKind::remote;
  if (!valid_ || frame.id != id_ || frame.extended != extended_ || remote != remote_ || frame.dlc != dlc_) {
    return measure_all(frame);
  }
  ++resumed_;
  const std::uint64_t now = data_word(frame.data.data(), n_);
  std::uint64_t old;
  std::memcpy(&old, data_, 8);
  if constexpr (std::endian::native == std::endian::big) old = __builtin_bswap64(old);
  std::uint64_t diff = now ^ old;
  if (diff == 0) {
    ++repeated_;
    return bits_;
  }
  const unsigned first = static_cast<unsigned>(std::countr_zero(diff)) / 8;
  unsigned crc = crc_;
  while (diff != 0) {  // each changed byte
    const unsigned k = static_cast<unsigned>(std::countr_zero(diff)) / 8;
    diff &= ~(std::uint64_t{0xFF} << (8 * k));
    const std::size_t d = n_ - 1U - k;
    crc ^= detail::kCrc15Span[d][data_[k]] ^ detail::kCrc15Span[d][frame.data[k]];
    data_[k] = frame.data[k];
  }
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
  std::memset(data_, 0, sizeof data_);
  std::memcpy(data_, frame.data.data(), n);
  std::memcpy(buf + header, data_, 8);

  detail::StuffCounter stuff{detail::stuff_state(1, 1)};
  stuff.feed(buf, header);
  state_[0] = static_cast<std::uint8_t>(stuff.state);
  stuffed_[0] = static_cast<std::uint8_t>(stuff.stuffed);
  buf[0] = static_cast<std::uint8_t>(buf[0] & prefix_mask);
  crc_ = crc15_short(buf, header + n);

  valid_ = true;
  id_ = frame.id;
  extended_ = frame.extended;
  remote_ = remote;
  dlc_ = frame.dlc;
  n_ = static_cast<std::uint8_t>(n);
  return finish_from(0);
}

int ExactBitsMemo::finish_from(unsigned first) {
  detail::StuffCounter stuff{state_[first]};
  stuff.stuffed = stuffed_[first];
  for (unsigned k = first; k < n_; ++k) {
    stuff.feed(data_[k]);
    state_[k + 1] = static_cast<std::uint8_t>(stuff.state);
    stuffed_[k + 1] = static_cast<std::uint8_t>(stuff.stuffed);
  }
  const unsigned crc = crc_;
  stuff.feed(static_cast<std::uint8_t>(crc >> 7));
  stuff.feed(static_cast<std::uint8_t>(((crc & 0x7FU) << 1) | (~crc & 1U)));  // + the pad bit
  bits_ = unstuffed_ + 8 * n_ + static_cast<int>(stuff.stuffed) + kFixedTailBits + kIntermissionBits;
  return bits_;
}

}  // namespace hil::can
