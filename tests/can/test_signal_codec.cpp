#include "can/signal_codec.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

namespace hil::can {
namespace {

using Bytes = std::array<std::uint8_t, 8>;

Signal sig(std::uint16_t start, std::uint16_t length, ByteOrder order, bool is_signed = false,
           double factor = 1, double offset = 0, double min = 0, double max = 0) {
  Signal s;
  s.name = "S";
  s.start_bit = start;
  s.length = length;
  s.byte_order = order;
  s.is_signed = is_signed;
  s.factor = factor;
  s.offset = offset;
  s.minimum = min;
  s.maximum = max;
  return s;
}

Bytes encoded(const Signal& s, std::uint64_t bits) {
  Bytes b{};
  write_bits(s, bits, b);
  return b;
}

// ---------------------------------------------------------------------------------------
// Hand-worked layouts

TEST(SignalCodec, IntelTwelveBitsAtBitFour) {
  // 4|12@1+, value 0xABC: bits 4..15 little-endian. The low nibble 0xC goes to byte 0
  // bits 4..7 -> byte 0 = 0xC0; the next 8 bits 0xAB fill byte 1.
  const auto s = sig(4, 12, ByteOrder::intel);
  EXPECT_EQ(encoded(s, 0xABC), (Bytes{0xC0, 0xAB, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(read_bits(s, Bytes{0xC0, 0xAB}), 0xABCU);
  EXPECT_EQ(read_bits(s, Bytes{0x0F, 0x00, 0xFF}), 0U);  // neighbouring bits are not read
}

TEST(SignalCodec, IntelAcrossThreeBytes) {
  // 6|12@1+, value 0xFFF: bits 6,7 of byte 0 (0xC0), all of byte 1, bits 0,1 of byte 2 (0x03).
  const auto s = sig(6, 12, ByteOrder::intel);
  EXPECT_EQ(encoded(s, 0xFFF), (Bytes{0xC0, 0xFF, 0x03, 0, 0, 0, 0, 0}));
}

TEST(SignalCodec, MotorolaSixteenBitsFromBitSeven) {
  // 7|16@0+: the MSB is byte 0 bit 7, so the value is big-endian in bytes 0 and 1.
  const auto s = sig(7, 16, ByteOrder::motorola);
  EXPECT_EQ(encoded(s, 0x1234), (Bytes{0x12, 0x34, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(read_bits(s, Bytes{0x12, 0x34, 0xFF}), 0x1234U);
}

TEST(SignalCodec, MotorolaEightBitsFromBitFour) {
  // 4|8@0+, value 0xA5 = 1010 0101. The MSB is byte 0 bit 4: the first five bits 10100
  // fill byte 0 bits 4..0 -> 0x14; the last three bits 101 go to byte 1 bits 7..5 -> 0xA0.
  const auto s = sig(4, 8, ByteOrder::motorola);
  EXPECT_EQ(encoded(s, 0xA5), (Bytes{0x14, 0xA0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(read_bits(s, Bytes{0x14, 0xA0}), 0xA5U);
}

TEST(SignalCodec, MotorolaTenBitsOverThreeBytes) {
  // 0|10@0+, value 0x2AB = 10 1010 1011. MSB at byte 0 bit 0 (one bit: 1 -> 0x01), then
  // byte 1 gets the next eight bits 0101 0101 = 0x55, byte 2 bit 7 the last bit 1 -> 0x80.
  const auto s = sig(0, 10, ByteOrder::motorola);
  EXPECT_EQ(encoded(s, 0x2AB), (Bytes{0x01, 0x55, 0x80, 0, 0, 0, 0, 0}));
  EXPECT_EQ(s.bytes_needed(), 3);
}

TEST(SignalCodec, SixtyFourBitsBothOrders) {
  const Bytes b{0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08};
  // 0|64@1: the bytes read little-endian.
  EXPECT_EQ(read_bits(sig(0, 64, ByteOrder::intel), b), 0x0807060504030201ULL);
  // 7|64@0: the bytes read big-endian.
  EXPECT_EQ(read_bits(sig(7, 64, ByteOrder::motorola), b), 0x0102030405060708ULL);
  EXPECT_EQ(encoded(sig(7, 64, ByteOrder::motorola), 0x0102030405060708ULL), b);
  EXPECT_EQ(decode_signal(sig(0, 64, ByteOrder::intel, true), Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}).raw,
            -1);
}

TEST(SignalCodec, SingleBitAtTheEnd) {
  // 63|1@1: byte 7 bit 7.
  EXPECT_EQ(encoded(sig(63, 1, ByteOrder::intel), 1), (Bytes{0, 0, 0, 0, 0, 0, 0, 0x80}));
  // 56|1@0: also a single bit at byte 7 bit 0 in Motorola numbering.
  EXPECT_EQ(encoded(sig(56, 1, ByteOrder::motorola), 1), (Bytes{0, 0, 0, 0, 0, 0, 0, 0x01}));
}

TEST(SignalCodec, WriteLeavesOtherBitsAlone) {
  Bytes b{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  write_bits(sig(4, 8, ByteOrder::motorola), 0, b);
  // Cleared: byte 0 bits 4..0 (0xFF & ~0x1F = 0xE0) and byte 1 bits 7..5 (0xFF & ~0xE0 = 0x1F).
  EXPECT_EQ(b, (Bytes{0xE0, 0x1F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}));
}

TEST(SignalCodec, SignedValuesSignExtend) {
  // 8-bit signed: 0x80 = -128, 0xFF = -1.
  const auto s8 = sig(0, 8, ByteOrder::intel, true);
  EXPECT_EQ(decode_signal(s8, Bytes{0x80}).raw, -128);
  EXPECT_EQ(decode_signal(s8, Bytes{0xFF}).raw, -1);
  // 4|12@1-, -2: raw 0xFFE -> byte 0 = 0xE0, byte 1 = 0xFF.
  const auto s12 = sig(4, 12, ByteOrder::intel, true);
  Bytes b{};
  encode_signal(s12, -2.0, b);
  EXPECT_EQ(b, (Bytes{0xE0, 0xFF, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(decode_signal(s12, b).raw, -2);
  EXPECT_EQ(decode_signal(s12, b).bits, 0xFFEU);
  // A 1-bit signed signal holds -1 and 0.
  const auto s1 = sig(0, 1, ByteOrder::intel, true);
  EXPECT_EQ(decode_signal(s1, Bytes{0x01}).physical, -1.0);
}

TEST(SignalCodec, FactorAndOffset) {
  // (0.5,-40), 8-bit unsigned: 20 degC -> raw (20 + 40) / 0.5 = 120 = 0x78.
  const auto s = sig(0, 8, ByteOrder::intel, false, 0.5, -40, -40, 87.5);
  Bytes b{};
  encode_signal(s, 20.0, b);
  EXPECT_EQ(b[0], 0x78);
  EXPECT_EQ(decode_signal(s, b).physical, 20.0);
  // raw 255 -> 255 * 0.5 - 40 = 87.5.
  EXPECT_EQ(decode_signal(s, Bytes{0xFF}).physical, 87.5);
  // 20.3 is not on the grid: (20.3 + 40) / 0.5 = 120.6 -> raw 121 -> 20.5.
  encode_signal(s, 20.3, b);
  EXPECT_EQ(b[0], 121);
}

TEST(SignalCodec, RoundsHalfToEvenAsPython) {
  // Python's round(): 2.5 -> 2, 3.5 -> 4, -2.5 -> -2.
  const auto s = sig(0, 8, ByteOrder::intel, true);
  EXPECT_EQ(physical_to_bits(s, 2.5), 2U);
  EXPECT_EQ(physical_to_bits(s, 3.5), 4U);
  EXPECT_EQ(physical_to_bits(s, -2.5), 0xFEU);  // -2
}

TEST(SignalCodec, OutOfRangeIsAnErrorOrClamped) {
  const auto s = sig(0, 8, ByteOrder::intel, false, 0.5, -40, -40, 50);  // range [-40, 50]
  EXPECT_THROW((void)physical_to_bits(s, 50.5), EncodeError);
  EXPECT_THROW((void)physical_to_bits(s, -41), EncodeError);
  // Inside the tolerance of |factor| * 1e-6, as cantools accepts.
  EXPECT_EQ(physical_to_bits(s, 50 + 1e-7), 180U);  // (50 + 40) / 0.5 = 180
  const EncodeOptions clamp{OutOfRange::clamp, true};
  EXPECT_EQ(physical_to_bits(s, 1000, clamp), 180U);
  EXPECT_EQ(physical_to_bits(s, -1000, clamp), 0U);
  // Without a range ([0|0]) the bits limit: 8-bit unsigned holds 0..255.
  const auto u8 = sig(0, 8, ByteOrder::intel);
  EXPECT_THROW((void)physical_to_bits(u8, 256), EncodeError);
  EXPECT_THROW((void)physical_to_bits(u8, -1), EncodeError);
  EXPECT_EQ(physical_to_bits(u8, 256, clamp), 255U);
  EXPECT_EQ(physical_to_bits(u8, -1, clamp), 0U);
  const auto s8 = sig(0, 8, ByteOrder::intel, true);
  EXPECT_EQ(physical_to_bits(s8, 200, clamp), 0x7FU);
  EXPECT_EQ(physical_to_bits(s8, -200, clamp), 0x80U);
  EXPECT_THROW((void)physical_to_bits(u8, std::nan("")), EncodeError);
  EXPECT_THROW((void)physical_to_bits(u8, std::nan(""), clamp), EncodeError);
  EXPECT_THROW((void)physical_to_bits(u8, INFINITY), EncodeError);
}

TEST(SignalCodec, FloatSignals) {
  auto f = sig(0, 32, ByteOrder::intel, true);
  f.value_type = SignalValueType::float32;
  // 1.5f = 0x3FC00000, little-endian bytes 00 00 C0 3F.
  Bytes b{};
  encode_signal(f, 1.5, b);
  EXPECT_EQ(b, (Bytes{0x00, 0x00, 0xC0, 0x3F, 0, 0, 0, 0}));
  EXPECT_EQ(decode_signal(f, b).physical, 1.5);
  auto d = sig(7, 64, ByteOrder::motorola, true);
  d.value_type = SignalValueType::float64;
  // -2.0 = 0xC000000000000000, big-endian bytes C0 00 .. 00.
  encode_signal(d, -2.0, b);
  EXPECT_EQ(b, (Bytes{0xC0, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(decode_signal(d, b).physical, -2.0);
}

TEST(SignalCodec, ShortPayloadIsRejected) {
  const auto s = sig(8, 16, ByteOrder::intel);  // needs 3 bytes
  const std::array<std::uint8_t, 2> two{1, 2};
  EXPECT_THROW((void)read_bits(s, two), std::invalid_argument);
  EXPECT_EQ(read_bits(s, std::array<std::uint8_t, 3>{0, 0x34, 0x12}), 0x1234U);
}

// The bits of a signal read one at a time in the DBC's numbering: Intel from start_bit
// upwards (LSB first), Motorola from start_bit (the MSB) down each byte, then on to bit 7
// of the next byte.
std::uint64_t reference_bits(const Signal& s, std::span<const std::uint8_t> payload) {
  auto bit = [&](unsigned k) -> std::uint64_t {
    const std::size_t byte = k / 8U;
    return byte < payload.size() ? (payload[byte] >> (k % 8U)) & 1U : 0U;
  };
  std::uint64_t v = 0;
  if (s.byte_order == ByteOrder::intel) {
    for (unsigned i = 0; i < s.length; ++i) v |= bit(s.start_bit + i) << i;
    return v;
  }
  unsigned k = s.start_bit;
  for (unsigned i = 0; i < s.length; ++i) {
    v = (v << 1U) | bit(k);
    k = k % 8U == 0 ? k + 15U : k - 1U;
  }
  return v;
}

TEST(SignalCodec, BitsFromThePayloadWordAreTheBitsReadOneAtATime) {
  std::mt19937_64 rng(20261215);
  int checked = 0;
  for (const ByteOrder order : {ByteOrder::intel, ByteOrder::motorola}) {
    for (std::uint16_t start = 0; start < 64; ++start) {
      for (std::uint16_t length = 1; length <= 64; ++length) {
        const Signal s = sig(start, length, order);
        const int bytes = s.bytes_needed();
        if (bytes > 8) continue;
        if (order == ByteOrder::intel && start + length > 64) continue;
        for (int i = 0; i < 4; ++i) {
          Bytes b{};
          for (auto& x : b) x = static_cast<std::uint8_t>(rng());
          const std::span<const std::uint8_t> payload(b.data(), static_cast<std::size_t>(bytes));
          const std::uint64_t want = reference_bits(s, payload);
          ASSERT_EQ(read_bits(s, payload), want) << start << "|" << length << (order == ByteOrder::intel ? "@1" : "@0");
          ASSERT_EQ(bits_of_word(s, payload_word(payload)), want) << start << "|" << length;
          ASSERT_EQ(bits_of_word(s, payload_word(b)), want) << start << "|" << length;  // bytes beyond: not read
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 4 * (2080 + 2080));  // 2080 layouts within 8 bytes in each order
}

TEST(SignalCodec, TheRawRangeOfEveryLengthIsThatOfThePowersOfTwo) {
  for (std::uint16_t length = 1; length <= 64; ++length) {
    for (const bool is_signed : {false, true}) {
      const Signal s = sig(0, length, ByteOrder::intel, is_signed);
      EXPECT_EQ(raw_min(s), is_signed ? -std::ldexp(1.0, length - 1) : 0.0) << length;
      EXPECT_EQ(raw_max(s), is_signed ? std::ldexp(1.0, length - 1) - 1.0 : std::ldexp(1.0, length) - 1.0) << length;
      // The first raw value past the top does not fit; the top does (in error mode).
      const double top = raw_max(s);
      if (top < 0x1p53) {
        EXPECT_NO_THROW((void)physical_to_bits(s, top)) << length;
        EXPECT_THROW((void)physical_to_bits(s, top + 1), EncodeError) << length;
      }
    }
  }
}

TEST(SignalCodec, TheReferenceReadingSeesAByteOrderTakenForTheOther) {
  // The failing side of the comparison above: read in the other order, the same bits differ.
  const Signal intel = sig(4, 12, ByteOrder::intel);
  Signal motorola = intel;
  motorola.byte_order = ByteOrder::motorola;
  const Bytes b{0x5a, 0xc3, 0x0f, 0, 0, 0, 0, 0};
  EXPECT_EQ(bits_of_word(intel, payload_word(b)), reference_bits(intel, b));
  EXPECT_NE(bits_of_word(motorola, payload_word(b)), reference_bits(intel, b));
  EXPECT_EQ(bits_of_word(motorola, payload_word(b)), reference_bits(motorola, b));
}

// ---------------------------------------------------------------------------------------
// Messages and multiplexing

const char* kMux = R"(BU_: A
BO_ 300 MUX: 8 A
 SG_ Sel M : 0|2@1+ (1,0) [0|0] "" A
 SG_ Id : 2|6@1+ (1,0) [0|0] "" A
 SG_ X m0 : 8|16@1- (0.01,0) [0|0] "m" A
 SG_ Y m1 : 8|16@1- (0.01,0) [0|0] "m" A
 SG_ Z m1 : 24|8@1+ (1,0) [0|0] "" A
)";

TEST(SignalCodec, MultiplexedMessageDecodesTheActiveGroupOnly) {
  const auto db = parse_dbc(kMux, "mux.dbc");
  const auto& m = db.messages.at(0);
  // Sel = 1, Id = 5: byte 0 = 1 | 5 << 2 = 0x15. Y = -1.00 m -> raw -100 = 0xFF9C (bytes 9C FF);
  // Z = 7.
  const Bytes b{0x15, 0x9C, 0xFF, 0x07, 0, 0, 0, 0};
  const auto d = decode_message(m, b);
  ASSERT_EQ(d.size(), 4U);
  EXPECT_EQ(d[0].signal->name, "Sel");
  EXPECT_EQ(d[0].value.raw, 1);
  EXPECT_EQ(d[1].signal->name, "Id");
  EXPECT_EQ(d[1].value.raw, 5);
  EXPECT_EQ(d[2].signal->name, "Y");
  EXPECT_DOUBLE_EQ(d[2].value.physical, -1.0);
  EXPECT_EQ(d[3].signal->name, "Z");
  EXPECT_EQ(d[3].value.raw, 7);
  // Sel = 0 selects X over the same bits: 0x14 = Id 5, Sel 0; X raw -100 = -1.00 m.
  const auto d0 = decode_message(m, Bytes{0x14, 0x9C, 0xFF, 0x07});
  ASSERT_EQ(d0.size(), 3U);
  EXPECT_EQ(d0[2].signal->name, "X");
  // Sel = 2 has no group: only Sel and Id.
  EXPECT_EQ(decode_message(m, Bytes{0x16}).size(), 2U);
}

TEST(SignalCodec, MultiplexedMessageEncodes) {
  const auto db = parse_dbc(kMux, "mux.dbc");
  const auto& m = db.messages.at(0);
  const auto f = encode_message(m, {{"Sel", 1}, {"Id", 5}, {"Y", -1.0}, {"Z", 7}});
  EXPECT_EQ(f.id, 300U);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_TRUE(std::ranges::equal(f.payload(), Bytes{0x15, 0x9C, 0xFF, 0x07, 0, 0, 0, 0}));
  // X belongs to group 0, not 1.
  EXPECT_THROW((void)encode_message(m, {{"Sel", 1}, {"X", 1.0}}), EncodeError);
  EXPECT_THROW((void)encode_message(m, {{"Nope", 1}}), EncodeError);
  EXPECT_THROW((void)encode_message(m, {{"Sel", 1}}, {OutOfRange::error, false}), EncodeError);
}

TEST(SignalCodec, MissingSignalsTakeTheirStartValue) {
  const auto db = load_dbc(std::string(AGV_FIXTURES_DIR) + "/agv.dbc");
  const auto& laser = *db.find("LASER_OBSTACLES");
  // Only the counter given: the five sectors take GenSigStartValue 2047 (11 bits, all ones),
  // so bits 0..54 are set; ScanCounter = 3 in bits 55..62: bit 55 = byte 6 bit 7 and bit 56 =
  // byte 7 bit 0. Bytes 0..5 = FF, byte 6 = 0x7F | 0x80 = 0xFF, byte 7 = 0x01; LaserValid 0.
  const auto f = encode_message(laser, {{"ScanCounter", 3}});
  EXPECT_TRUE(std::ranges::equal(f.payload(), Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x01}));
}

// ---------------------------------------------------------------------------------------
// Round trip over every signal of agv.dbc

TEST(SignalCodec, RoundTripEverySignalOfAgvDbc) {
  const auto db = load_dbc(std::string(AGV_FIXTURES_DIR) + "/agv.dbc");
  std::mt19937_64 rng(20261213);
  int checked = 0;
  for (const auto& m : db.messages) {
    for (const auto& s : m.signals) {
      // Raw range: what the bits hold, narrowed to the physical [min|max].
      double lo = raw_min(s);
      double hi = raw_max(s);
      if (s.has_range()) {
        lo = std::max(lo, std::ceil((s.minimum - s.offset) / s.factor - 1e-9));
        hi = std::min(hi, std::floor((s.maximum - s.offset) / s.factor + 1e-9));
      }
      ASSERT_LE(lo, hi) << m.name << "." << s.name;
      std::vector<double> raws = {lo, hi};
      std::uniform_int_distribution<std::int64_t> pick(static_cast<std::int64_t>(lo),
                                                       static_cast<std::int64_t>(hi));
      for (int i = 0; i < 50; ++i) raws.push_back(static_cast<double>(pick(rng)));
      for (const double raw : raws) {
        const double physical = raw * s.factor + s.offset;
        Bytes b{};
        for (auto& x : b) x = static_cast<std::uint8_t>(rng());  // other bits: noise
        const Bytes before = b;
        encode_signal(s, physical, b);
        const auto v = decode_signal(s, b);
        ASSERT_EQ(static_cast<double>(v.raw), raw) << m.name << "." << s.name;
        ASSERT_EQ(v.physical, physical) << m.name << "." << s.name;
        // Only the signal's own bits changed.
        const auto mask = s.payload_mask();
        for (std::size_t i = 0; i < 8; ++i) {
          const auto keep = static_cast<std::uint8_t>(~(mask >> (8 * i)));
          ASSERT_EQ(b[i] & keep, before[i] & keep) << m.name << "." << s.name << " byte " << i;
        }
        // A value off the grid decodes to within half a step.
        const double off = physical + s.factor * 0.3;
        if (!s.has_range() || off <= s.maximum) {
          encode_signal(s, off, b);
          ASSERT_NEAR(decode_signal(s, b).physical, off, std::fabs(s.factor) * 0.5 + 1e-9);
        }
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 223 * 52);  // 223 signals (IMU_MOTION RoughFloor the newest), 52 values each
}

TEST(SignalCodec, RoundTripEveryMessageOfAgvDbc) {
  const auto db = load_dbc(std::string(AGV_FIXTURES_DIR) + "/agv.dbc");
  std::mt19937_64 rng(7);
  std::vector<DecodedSignal> out;
  for (const auto& m : db.messages) {
    for (std::uint64_t group = 0; group < 2; ++group) {
      std::map<std::string, double, std::less<>> values;
      for (const auto& s : m.signals) {
        if (s.multiplexer_value && *s.multiplexer_value != group) continue;
        if (s.is_multiplexor) {
          values[s.name] = static_cast<double>(group);
          continue;
        }
        double lo = raw_min(s);
        double hi = raw_max(s);
        if (s.has_range()) {
          lo = std::max(lo, std::ceil((s.minimum - s.offset) / s.factor - 1e-9));
          hi = std::min(hi, std::floor((s.maximum - s.offset) / s.factor + 1e-9));
        }
        std::uniform_int_distribution<std::int64_t> pick(static_cast<std::int64_t>(lo),
                                                         static_cast<std::int64_t>(hi));
        values[s.name] = static_cast<double>(pick(rng)) * s.factor + s.offset;
      }
      const auto f = encode_message(m, values, {OutOfRange::error, false});
      decode_message(m, f.payload(), out);
      ASSERT_EQ(out.size(), values.size()) << m.name;
      for (const auto& d : out) EXPECT_EQ(d.value.physical, values.at(d.signal->name)) << m.name;
    }
  }
}

// ---------------------------------------------------------------------------------------
// MessageEncoder: the layout resolved once, against encode_message

// A frame, or the type and text of what was thrown building it.
struct Outcome {
  std::optional<Frame> frame;
  std::string error;
  bool operator==(const Outcome&) const = default;
};
template <typename F>
Outcome outcome_of(F&& build) {
  try {
    return {build(), {}};
  } catch (const EncodeError& e) {
    return {std::nullopt, std::string("EncodeError: ") + e.what()};
  } catch (const std::invalid_argument& e) {
    return {std::nullopt, std::string("invalid_argument: ") + e.what()};
  }
}

// A physical value for `s`: mostly on the raw grid within its range, sometimes off the
// grid, beyond the range or the bits, or not a number.
double random_value(const Signal& s, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> kind(0, 19);
  const int k = kind(rng);
  if (k == 0) return std::numeric_limits<double>::quiet_NaN();
  if (k == 1) return (rng() & 1U) ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
  const double lo = raw_min(s), hi = raw_max(s);
  if (k <= 4) {  // beyond the bits or the range
    std::uniform_real_distribution<double> far(-4.0, 4.0);
    return far(rng) * (hi - lo + 1) * s.factor + s.offset;
  }
  std::uniform_real_distribution<double> raw(lo, hi);
  const double r = k <= 7 ? raw(rng) : std::nearbyint(raw(rng));
  return r * s.factor + s.offset;
}

std::vector<std::string> codec_dbcs() {
  std::vector<std::string> paths = {std::string(AGV_FIXTURES_DIR) + "/agv.dbc",
                                    std::string(AGV_FIXTURES_DIR) + "/dbc/codec_mix.dbc"};
  for (const auto& e : std::filesystem::directory_iterator(std::string(AGV_FIXTURES_DIR) + "/dbc/corpus"))
    if (e.path().extension() == ".dbc") paths.push_back(e.path().string());
  std::sort(paths.begin() + 2, paths.end());
  return paths;
}

TEST(MessageEncoder, BuildsTheFrameOrTheErrorOfEncodeMessageForRandomValues) {
  std::mt19937_64 rng(20261215);
  int frames = 0, errors = 0;
  for (const std::string& path : codec_dbcs()) {
    const Database db = load_dbc(path);
    for (const Message& m : db.messages) {
      for (int trial = 0; trial < 300; ++trial) {
        // A random subset of the signals, in a random order (the encoder's order is its own).
        std::vector<std::string_view> names;
        for (const Signal& s : m.signals)
          if (rng() % 4 != 0) names.emplace_back(s.name);
        std::shuffle(names.begin(), names.end(), rng);
        std::vector<double> values;
        std::map<std::string, double, std::less<>> physical;
        for (const std::string_view n : names) {
          const Signal& s = *m.find_signal(n);
          // A multiplexor takes one of its groups (or none of them) most of the time.
          const double v = s.is_multiplexor && rng() % 4 != 0 ? static_cast<double>(rng() % 3) : random_value(s, rng);
          values.push_back(v);
          physical.emplace(std::string(n), v);
        }
        const EncodeOptions options{rng() % 2 ? OutOfRange::clamp : OutOfRange::error, rng() % 4 != 0};
        const MessageEncoder encoder(m, names, options);
        ASSERT_EQ(encoder.size(), names.size());
        const Outcome expected = outcome_of([&] { return encode_message(m, physical, options); });
        const Outcome got = outcome_of([&] { return encoder.encode(values); });
        ASSERT_EQ(got, expected) << path << " " << m.name << " trial " << trial << ": expected "
                                 << (expected.frame ? "a frame" : expected.error) << ", got "
                                 << (got.frame ? "a frame" : got.error);
        ++(expected.frame ? frames : errors);
      }
    }
  }
  // Both sides of the comparison were exercised: frames built and errors thrown.
  EXPECT_GT(frames, 5000);
  EXPECT_GT(errors, 2000);
}

TEST(MessageEncoder, TheSameEncoderEncodesEachCallsValues) {
  const auto db = load_dbc(std::string(AGV_FIXTURES_DIR) + "/agv.dbc");
  const Message& m = *db.find("WHEEL1_CMD");
  const MessageEncoder enc(m, {"TargetSpeed", "Enable", "CmdCounter"}, {OutOfRange::clamp, true});
  for (const double speed : {-3.0, 0.0, 2.5}) {
    const Frame f = enc.encode({speed, 1, 7});
    const Frame g = encode_message(m, {{"TargetSpeed", speed}, {"Enable", 1}, {"CmdCounter", 7}}, {OutOfRange::clamp, true});
    EXPECT_EQ(f, g);
    std::vector<DecodedSignal> out;
    decode_message(m, f.payload(), out);
    for (const auto& d : out) {
      if (d.signal->name == "TargetSpeed") {
        EXPECT_NEAR(d.value.physical, speed, d.signal->factor);
      }
    }
  }
}

TEST(MessageEncoder, RefusesUnknownOrRepeatedNamesAndAWrongNumberOfValues) {
  const auto db = parse_dbc(kMux, "mux.dbc");
  const auto& m = db.messages.at(0);
  EXPECT_THROW((void)MessageEncoder(m, {"Sel", "Nope"}), EncodeError);
  EXPECT_THROW((void)MessageEncoder(m, {"Sel", "Sel"}), EncodeError);
  const MessageEncoder enc(m, {"Sel", "Id", "Y", "Z"});
  EXPECT_THROW((void)enc.encode({1, 5, -1.0}), std::invalid_argument);
  // The multiplexed example above, by position; X is not in Sel = 1's group.
  EXPECT_TRUE(std::ranges::equal(enc.encode({1, 5, -1.0, 7}).payload(), Bytes{0x15, 0x9C, 0xFF, 0x07, 0, 0, 0, 0}));
  EXPECT_THROW((void)MessageEncoder(m, {"Sel", "X"}).encode({1, 1.0}), EncodeError);
  EXPECT_THROW((void)MessageEncoder().encode(std::span<const double>()), std::invalid_argument);
}

}  // namespace
}  // namespace hil::can
