#include "can/signal_codec.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

namespace hil::can {
namespace {

std::uint64_t low_mask(unsigned length) {
  return length >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << length) - 1U);
}

// Big-endian linear position (bit 0 = MSB of byte 0) of a Motorola signal's MSB.
unsigned motorola_msb(const Signal& s) { return (s.start_bit / 8U) * 8U + (7U - s.start_bit % 8U); }

void check_fits(const Signal& s, std::size_t payload_size) {
  const int needed = s.bytes_needed();
  if (static_cast<std::size_t>(needed) > payload_size)
    throw std::invalid_argument(fmt::format("signal '{}' needs {} payload bytes, the frame has {}",
                                            s.name, needed, payload_size));
  if (needed > 8)
    throw std::invalid_argument(fmt::format("signal '{}' lies beyond the first 8 bytes: the codec decodes classical payloads only",
                                            s.name));
}

std::array<std::uint8_t, 8> padded(std::span<const std::uint8_t> payload) {
  std::array<std::uint8_t, 8> buf{};
  std::copy_n(payload.begin(), std::min<std::size_t>(payload.size(), 8), buf.begin());
  return buf;
}

std::uint64_t load_le(const std::array<std::uint8_t, 8>& b) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[static_cast<std::size_t>(i)];
  return v;
}
std::uint64_t load_be(const std::array<std::uint8_t, 8>& b) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < 8; ++i) v = (v << 8) | b[i];
  return v;
}
void store_le(std::uint64_t v, std::array<std::uint8_t, 8>& b) {
  for (std::size_t i = 0; i < 8; ++i) b[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void store_be(std::uint64_t v, std::array<std::uint8_t, 8>& b) {
  for (std::size_t i = 0; i < 8; ++i) b[i] = static_cast<std::uint8_t>(v >> (56 - 8 * i));
}

std::int64_t sign_extend(std::uint64_t bits, unsigned length) {
  if (length >= 64) return static_cast<std::int64_t>(bits);
  const std::uint64_t sign = std::uint64_t{1} << (length - 1U);
  return static_cast<std::int64_t>((bits ^ sign) - sign);
}

// A signal is present if it is not multiplexed, or its value matches the multiplexor's.
bool present(const Signal& s, bool have_mux, std::uint64_t mux_bits) {
  return !s.multiplexer_value || (have_mux && *s.multiplexer_value == mux_bits);
}

const Signal* top_multiplexor(const Message& m) {
  for (const auto& s : m.signals)
    if (s.is_multiplexor && !s.multiplexer_value) return &s;
  return nullptr;
}

}  // namespace

std::uint64_t payload_word(std::span<const std::uint8_t> payload) {
  std::uint64_t v = 0;
  std::memcpy(&v, payload.data(), std::min<std::size_t>(payload.size(), 8));
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap64(v);
  return v;
}

std::uint64_t bits_of_word(const Signal& signal, std::uint64_t word) {
  const std::uint64_t mask = low_mask(signal.length);
  if (signal.byte_order == ByteOrder::intel) return (word >> signal.start_bit) & mask;
  const unsigned shift = 64U - motorola_msb(signal) - signal.length;
  return (__builtin_bswap64(word) >> shift) & mask;
}

std::uint64_t read_bits(const Signal& signal, std::span<const std::uint8_t> payload) {
  check_fits(signal, payload.size());
  return bits_of_word(signal, payload_word(payload));
}

void write_bits(const Signal& signal, std::uint64_t bits, std::span<std::uint8_t> payload) {
  check_fits(signal, payload.size());
  auto buf = padded(payload);
  const std::uint64_t mask = low_mask(signal.length);
  bits &= mask;
  if (signal.byte_order == ByteOrder::intel) {
    std::uint64_t v = load_le(buf);
    v = (v & ~(mask << signal.start_bit)) | (bits << signal.start_bit);
    store_le(v, buf);
  } else {
    const unsigned shift = 64U - motorola_msb(signal) - signal.length;
    std::uint64_t v = load_be(buf);
    v = (v & ~(mask << shift)) | (bits << shift);
    store_be(v, buf);
  }
  std::copy_n(buf.begin(), std::min<std::size_t>(payload.size(), 8), payload.begin());
}

namespace {
// 2^n, as std::ldexp(1.0, n) gives it: the shift is exact for 0 <= n < 64.
double pow2(int n) { return n >= 0 && n < 64 ? static_cast<double>(std::uint64_t{1} << n) : std::ldexp(1.0, n); }
}  // namespace

double raw_min(const Signal& s) {
  return s.is_signed ? -pow2(s.length - 1) : 0.0;
}
double raw_max(const Signal& s) {
  return s.is_signed ? pow2(s.length - 1) - 1.0 : pow2(s.length) - 1.0;
}

double bits_to_physical(const Signal& s, std::uint64_t bits) {
  double raw = 0;
  switch (s.value_type) {
    case SignalValueType::float32: {
      const auto b32 = static_cast<std::uint32_t>(bits);
      float f = 0;
      std::memcpy(&f, &b32, sizeof f);
      raw = static_cast<double>(f);
      break;
    }
    case SignalValueType::float64:
      std::memcpy(&raw, &bits, sizeof raw);
      break;
    case SignalValueType::integer:
      raw = s.is_signed ? static_cast<double>(sign_extend(bits, s.length)) : static_cast<double>(bits);
      break;
  }
  return raw * s.factor + s.offset;
}

SignalValue decode_signal(const Signal& s, std::span<const std::uint8_t> payload) {
  SignalValue v;
  v.bits = read_bits(s, payload);
  if (s.value_type == SignalValueType::integer)
    v.raw = s.is_signed ? sign_extend(v.bits, s.length) : static_cast<std::int64_t>(v.bits);
  v.physical = bits_to_physical(s, v.bits);
  return v;
}

std::uint64_t physical_to_bits(const Signal& s, double physical, const EncodeOptions& options) {
  const bool clamp = options.out_of_range == OutOfRange::clamp;
  if (std::isnan(physical)) throw EncodeError(fmt::format("signal '{}': value is NaN", s.name));
  if (std::isinf(physical) && !clamp)
    throw EncodeError(fmt::format("signal '{}': value is infinite", s.name));
  if (s.has_range()) {
    const double tol = std::fabs(s.factor) * 1e-6;
    if (clamp) {
      physical = std::clamp(physical, s.minimum, s.maximum);
    } else if (physical < s.minimum - tol || physical > s.maximum + tol) {
      throw EncodeError(fmt::format("signal '{}': {} is outside [{}, {}] {}", s.name, physical,
                                    s.minimum, s.maximum, s.unit));
    }
  }
  const double scaled = (physical - s.offset) / s.factor;
  if (s.value_type == SignalValueType::float32) {
    float f = static_cast<float>(std::clamp(scaled, -static_cast<double>(std::numeric_limits<float>::max()),
                                            static_cast<double>(std::numeric_limits<float>::max())));
    if (!clamp && std::fabs(scaled) > static_cast<double>(std::numeric_limits<float>::max()))
      throw EncodeError(fmt::format("signal '{}': {} does not fit a float", s.name, physical));
    std::uint32_t b32 = 0;
    std::memcpy(&b32, &f, sizeof b32);
    return b32;
  }
  if (s.value_type == SignalValueType::float64) {
    double d = clamp ? std::clamp(scaled, -std::numeric_limits<double>::max(),
                                  std::numeric_limits<double>::max())
                     : scaled;
    std::uint64_t b = 0;
    std::memcpy(&b, &d, sizeof b);
    return b;
  }
  // Ties to even, as Python's round(): nearbyint in the default rounding mode.
  double r = std::nearbyint(scaled);
  const double lo = raw_min(s);
  const double hi_excl = s.is_signed ? pow2(s.length - 1) : pow2(s.length);
  if (r < lo || r >= hi_excl) {
    if (!clamp)
      throw EncodeError(fmt::format("signal '{}': raw value {} of {} does not fit {} {} bits", s.name,
                                    r, physical, s.is_signed ? "signed" : "unsigned", s.length));
    const std::uint64_t mask = low_mask(s.length);
    if (r < lo) return s.is_signed ? (std::uint64_t{1} << (s.length - 1U)) & mask : 0;
    return s.is_signed ? (mask >> 1U) : mask;
  }
  if (s.is_signed) return static_cast<std::uint64_t>(static_cast<std::int64_t>(r)) & low_mask(s.length);
  return static_cast<std::uint64_t>(r);
}

void encode_signal(const Signal& s, double physical, std::span<std::uint8_t> payload,
                   const EncodeOptions& options) {
  write_bits(s, physical_to_bits(s, physical, options), payload);
}

void decode_message(const Message& m, std::span<const std::uint8_t> payload,
                    std::vector<DecodedSignal>& out) {
  out.clear();
  const Signal* mux = top_multiplexor(m);
  std::uint64_t mux_bits = 0;
  if (mux) mux_bits = read_bits(*mux, payload);
  for (const auto& s : m.signals) {
    if (!present(s, mux != nullptr, mux_bits)) continue;
    out.push_back(DecodedSignal{&s, decode_signal(s, payload)});
  }
}

std::vector<DecodedSignal> decode_message(const Message& m, std::span<const std::uint8_t> payload) {
  std::vector<DecodedSignal> out;
  out.reserve(m.signals.size());
  decode_message(m, payload, out);
  return out;
}

namespace {
std::uint64_t start_bits(const Signal& s) {
  if (!s.start_value_raw) return 0;
  const double r = *s.start_value_raw;
  if (s.value_type != SignalValueType::integer) {
    // A float signal's start value is the raw float.
    return physical_to_bits(s, r * s.factor + s.offset, EncodeOptions{OutOfRange::clamp, true});
  }
  return static_cast<std::uint64_t>(static_cast<std::int64_t>(r)) & low_mask(s.length);
}
}  // namespace

Frame encode_message(const Message& m, const std::map<std::string, double, std::less<>>& physical,
                     const EncodeOptions& options) {
  for (const auto& [name, value] : physical) {
    (void)value;
    if (!m.find_signal(name))
      throw EncodeError(fmt::format("message '{}' has no signal '{}'", m.name, name));
  }
  std::array<std::uint8_t, 8> data{};
  const std::span<std::uint8_t> payload(data.data(), m.dlc);
  auto bits_of = [&](const Signal& s) -> std::uint64_t {
    if (const auto it = physical.find(s.name); it != physical.end())
      return physical_to_bits(s, it->second, options);
    if (!options.fill_missing)
      throw EncodeError(fmt::format("message '{}': no value for signal '{}'", m.name, s.name));
    return start_bits(s);
  };
  const Signal* mux = top_multiplexor(m);
  std::uint64_t mux_bits = 0;
  if (mux) mux_bits = bits_of(*mux);
  for (const auto& s : m.signals) {
    if (!present(s, mux != nullptr, mux_bits)) {
      if (physical.contains(s.name))
        throw EncodeError(fmt::format("message '{}': signal '{}' belongs to multiplexer value {}, "
                                      "not {}", m.name, s.name, *s.multiplexer_value, mux_bits));
      continue;
    }
    write_bits(s, &s == mux ? mux_bits : bits_of(s), payload);
  }
  return Frame::make_data(m.id, std::span<const std::uint8_t>(data.data(), m.dlc), m.extended);
}

}  // namespace hil::can

namespace hil::can {

MessageEncoder::MessageEncoder(const Message& message, std::span<const std::string_view> signals,
                               const EncodeOptions& options)
    : message_(&message), options_(options), given_(signals.size()) {
  slots_.reserve(message.signals.size());
  const Signal* mux = top_multiplexor(message);
  for (const Signal& s : message.signals) {
    Slot slot;
    slot.signal = &s;
    const auto bytes = static_cast<std::size_t>(s.bytes_needed());
    slot.fits = bytes <= message.dlc && bytes <= 8;
    slot.motorola = s.byte_order == ByteOrder::motorola;
    slot.mask = low_mask(s.length);
    if (slot.fits) slot.shift = slot.motorola ? 64U - motorola_msb(s) - s.length : s.start_bit;
    if (s.value_type == SignalValueType::integer) {
      slot.fill = start_bits(s);
    } else {
      slot.fill_computed = false;  // a float's start value goes through physical_to_bits: when needed
    }
    if (&s == mux) mux_ = static_cast<int>(slots_.size());
    slots_.push_back(slot);
  }
  for (std::size_t i = 0; i < signals.size(); ++i) {
    const auto it = std::find_if(slots_.begin(), slots_.end(),
                                 [&](const Slot& sl) { return sl.signal->name == signals[i]; });
    if (it == slots_.end())
      throw EncodeError(fmt::format("message '{}' has no signal '{}'", message.name, signals[i]));
    if (it->value >= 0)
      throw EncodeError(fmt::format("message '{}': signal '{}' is given twice", message.name, signals[i]));
    it->value = static_cast<int>(i);
  }
}

Frame MessageEncoder::encode(std::span<const double> values) const {
  if (message_ == nullptr) throw std::invalid_argument("MessageEncoder: no message (default-constructed)");
  if (values.size() != given_) {
    throw std::invalid_argument(fmt::format("message '{}': {} values for the encoder's {} signals", message_->name,
                                            values.size(), given_));
  }
  const Message& m = *message_;
  // The order of encode_message: the multiplexor's bits first, then every signal of the
  // active group in the message's order (each value's errors before its placement's).
  auto bits_of = [&](const Slot& sl) -> std::uint64_t {
    if (sl.value >= 0) return physical_to_bits(*sl.signal, values[static_cast<std::size_t>(sl.value)], options_);
    if (!options_.fill_missing)
      throw EncodeError(fmt::format("message '{}': no value for signal '{}'", m.name, sl.signal->name));
    return sl.fill_computed ? sl.fill : start_bits(*sl.signal);
  };
  std::uint64_t mux_bits = 0;
  if (mux_ >= 0) mux_bits = bits_of(slots_[static_cast<std::size_t>(mux_)]);
  std::uint64_t word = 0;  // the payload, little-endian
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    const Slot& sl = slots_[i];
    if (!present(*sl.signal, mux_ >= 0, mux_bits)) {
      if (sl.value >= 0)
        throw EncodeError(fmt::format("message '{}': signal '{}' belongs to multiplexer value {}, "
                                      "not {}", m.name, sl.signal->name, *sl.signal->multiplexer_value, mux_bits));
      continue;
    }
    const std::uint64_t bits = (static_cast<int>(i) == mux_ ? mux_bits : bits_of(sl)) & sl.mask;
    if (!sl.fits) check_fits(*sl.signal, m.dlc);  // throws as write_bits does
    if (sl.motorola) {
      const std::uint64_t be = __builtin_bswap64(word);
      word = __builtin_bswap64((be & ~(sl.mask << sl.shift)) | (bits << sl.shift));
    } else {
      word = (word & ~(sl.mask << sl.shift)) | (bits << sl.shift);
    }
  }
  if (m.dlc > 8) {
    // Frame::make_data refuses more than 8 bytes, as encode_message's frame does.
    static constexpr std::array<std::uint8_t, 64> kZero{};
    return Frame::make_data(m.id, std::span<const std::uint8_t>(kZero.data(), m.dlc), m.extended);
  }
  std::array<std::uint8_t, 8> data{};
  for (std::size_t i = 0; i < 8; ++i) data[i] = static_cast<std::uint8_t>(word >> (8 * i));
  return Frame::make_data(m.id, std::span<const std::uint8_t>(data.data(), m.dlc), m.extended);
}

}  // namespace hil::can
