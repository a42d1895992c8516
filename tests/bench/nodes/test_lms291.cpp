// LMS291 telegram emulation, checked against an independent decoder written here from the
// SICK telegram listing (as quoted by sicktoolbox / Player / MRPT, see
// shared notes sick-lms2xx-telegrams.md), and against hand-derived pacing figures.
#include "bench/nodes/lms291.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace {

using namespace hil::bench::lms;
using Bytes = std::vector<std::uint8_t>;

// ---- independent reference, written from the documentation, not from lms291.cpp ----
// The listing's C routine: for each byte, shift the 16-bit register left; if the bit
// shifted out was 1, xor the generator 0x8005; then xor in the two-byte window
// (previous byte, current byte).
std::uint32_t ref_crc(const Bytes& bytes, std::size_t n) {
  std::uint32_t reg = 0;
  std::uint32_t window = 0;  // low 16 bits: previous byte << 8 | current byte
  for (std::size_t i = 0; i < n; ++i) {
    window = ((window << 8) | bytes[i]) & 0xFFFFU;
    const bool msb = (reg >> 15) & 1U;
    reg = (reg << 1) & 0xFFFFU;
    if (msb) reg ^= 0x8005U;
    reg ^= window;
  }
  return reg;
}

struct RefFrame {
  int address = -1;
  int length = -1;
  int command = -1;
  int count = -1;
  int unit_bits = -1;
  std::vector<int> distances;
  int status = -1;
  bool crc_ok = false;
};

// Decodes one complete reply frame at the start of `b` by the listing's field positions.
RefFrame ref_decode(const Bytes& b) {
  RefFrame f;
  if (b.size() < 8 || b[0] != 0x02) return f;
  f.address = b[1];
  f.length = b[2] + 256 * b[3];
  if (static_cast<std::size_t>(f.length) + 6 != b.size()) return f;
  f.command = b[4];
  const int info = b[5] + 256 * b[6];
  f.count = info % 1024;        // bits 0-9
  f.unit_bits = info / 16384;   // bits 14-15
  for (int i = 0; i < f.count; ++i) {
    const int v = b[7 + 2 * i] + 256 * b[8 + 2 * i];
    f.distances.push_back(v % 8192);  // bits 0-12
  }
  f.status = b[7 + 2 * f.count];
  const std::uint32_t crc = b[b.size() - 2] + 256U * b[b.size() - 1];
  f.crc_ok = crc == ref_crc(b, b.size() - 2);
  return f;
}

// ---- CRC against the frames the listing gives ----

TEST(Lms291Crc, KnownHostFramesFromTheListing) {
  const std::vector<Bytes> known = {
      {0x02, 0x00, 0x02, 0x00, 0x20, 0x24, 0x34, 0x08},              // continuous, all values
      {0x02, 0x00, 0x02, 0x00, 0x20, 0x25, 0x35, 0x08},              // stop continuous
      {0x02, 0x00, 0x05, 0x00, 0x3B, 0xB4, 0x00, 0x64, 0x00, 0x97, 0x49},  // 180 deg, 1 deg
      {0x02, 0x80, 0x03, 0x00, 0xA0, 0x00, 0x10, 0x16, 0x0A},        // reply to mode change
  };
  for (const Bytes& frame : known) {
    const std::size_t n = frame.size() - 2;
    const std::uint32_t want = frame[n] | (frame[n + 1] << 8);
    EXPECT_EQ(ref_crc(frame, n), want) << "reference CRC disagrees with the listing";
    EXPECT_EQ(crc16(std::span(frame.data(), n)), want);
  }
}

TEST(Lms291Frame, MakeFrameReproducesListingBytes) {
  const Bytes data = {0x24};
  EXPECT_EQ(make_frame(kHostAddress, 0x20, data, std::nullopt),
            (Bytes{0x02, 0x00, 0x02, 0x00, 0x20, 0x24, 0x34, 0x08}));
  const Bytes ok = {0x00};
  EXPECT_EQ(make_frame(kScannerAddress, 0xA0, ok, kStatusOk),
            (Bytes{0x02, 0x80, 0x03, 0x00, 0xA0, 0x00, 0x10, 0x16, 0x0A}));
}

TEST(Lms291Frame, MeasuredValuesDecodedByReference) {
  // 181 values: distance i*37 mm, some with flag bits set, plus the reserved codes.
  std::vector<std::uint16_t> values(181);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = static_cast<std::uint16_t>(i * 37);
  values[10] |= 0x2000;  // a field flag bit (bit 13): not part of the distance
  values[20] = kValueOverflow;
  const Bytes f = measured_values_frame(values, Unit::mm);
  // LEN = CMD 1 + info 2 + 181 x 2 + STATUS 1 = 366; frame = 366 + 6 = 372 bytes.
  ASSERT_EQ(f.size(), 372U);
  const RefFrame r = ref_decode(f);
  EXPECT_EQ(r.address, 0x80);
  EXPECT_EQ(r.length, 366);
  EXPECT_EQ(r.command, 0xB0);
  EXPECT_EQ(r.count, 181);
  EXPECT_EQ(r.unit_bits, 1);  // mm
  EXPECT_EQ(r.status, 0x10);
  EXPECT_TRUE(r.crc_ok);
  ASSERT_EQ(r.distances.size(), 181U);
  EXPECT_EQ(r.distances[5], 185);
  EXPECT_EQ(r.distances[10], 370);  // flag bit masked away
  EXPECT_EQ(r.distances[20], 8189);
  EXPECT_EQ(r.distances[180], 180 * 37);

  const Bytes cm = measured_values_frame(std::span(values.data(), 101), Unit::cm);
  EXPECT_EQ(ref_decode(cm).unit_bits, 0);
  EXPECT_EQ(ref_decode(cm).count, 101);
}

// ---- the streaming parser ----

TEST(Lms291Parser, ResynchronisesOnGarbageAndCorruptFrames) {
  const std::vector<std::uint16_t> a = {100, 200, 300};
  const std::vector<std::uint16_t> b = {7, 8};
  const Bytes fa = measured_values_frame(a, Unit::mm);
  const Bytes fb = measured_values_frame(b, Unit::cm);
  Bytes bad = fa;
  bad[8] ^= 0x01;  // one flipped bit in a value: CRC must fail

  Bytes stream = {0x06, 0x55, 0x02, 0x13, 0x02};  // ACK, noise, STX+wrong address, lone STX
  stream.insert(stream.end(), bad.begin(), bad.end());
  stream.insert(stream.end(), {0x02, 0x80, 0xFF, 0x7F});  // impossible length
  stream.insert(stream.end(), fa.begin(), fa.end());
  stream.insert(stream.end(), fb.begin(), fb.end());

  TelegramParser p;
  std::vector<Telegram> got;
  std::mt19937_64 rng(42);  // feed in random-sized chunks, as a UART delivers them
  std::size_t i = 0;
  while (i < stream.size()) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 7, stream.size() - i);
    for (auto& t : p.feed(std::span(stream.data() + i, n))) got.push_back(std::move(t));
    i += n;
  }
  ASSERT_EQ(got.size(), 2U);
  const auto ma = decode_measured_values(got[0]);
  const auto mb = decode_measured_values(got[1]);
  ASSERT_TRUE(ma && mb);
  EXPECT_EQ(ma->values, a);
  EXPECT_EQ(ma->unit, Unit::mm);
  EXPECT_EQ(mb->values, b);
  EXPECT_EQ(mb->unit, Unit::cm);
  EXPECT_EQ(got[0].status, 0x10);
  EXPECT_EQ(p.crc_errors(), 1U);
  EXPECT_EQ(p.length_errors(), 1U);
  EXPECT_EQ(p.acks(), 1U);
  EXPECT_EQ(p.telegrams(), 2U);
}

TEST(Lms291Parser, FindsFrameHiddenInsideRejectedBytes) {
  // A false header claims 20 bytes and swallows a real frame; after the CRC fails the
  // parser must look inside the rejected bytes and find it.
  const std::vector<std::uint16_t> v = {1234};
  const Bytes real = measured_values_frame(v, Unit::mm);  // 11 bytes
  Bytes stream = {0x02, 0x80, 0x0E, 0x00};  // LEN 14: frame of 20 bytes
  stream.insert(stream.end(), real.begin(), real.end());
  stream.insert(stream.end(), {0, 0, 0, 0, 0});  // 4 + 11 + 5 = 20
  TelegramParser p;
  const auto got = p.feed(stream);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(decode_measured_values(got[0])->values, v);
  EXPECT_EQ(p.crc_errors(), 1U);
}

// ---- the emulated scanner: dialogue and pacing ----

struct Capture {
  std::vector<std::pair<std::int64_t, std::uint8_t>> bytes;  // completion time, byte
};

Capture drain(Lms291& s, std::int64_t until_ns) {
  Capture c;
  for (std::int64_t t = s.next_byte_time_ns(); t <= until_ns; t = s.next_byte_time_ns()) {
    for (std::uint8_t b : s.read_until(t)) c.bytes.emplace_back(t, b);
  }
  return c;
}

Lms291::RangeSource constant_range(double m) {
  return [m](std::int64_t, const ScanConfig& c) {
    return std::vector<double>(static_cast<std::size_t>(c.value_count()), m);
  };
}

TEST(Lms291Emulator, StartUpDialogue) {
  Lms291 s(constant_range(2.5), ScanConfig{180, 100, Unit::mm, 9600});
  TelegramParser p;
  auto request = [&](std::uint8_t cmd, Bytes data) {
    const Bytes f = make_frame(kHostAddress, cmd, data, std::nullopt);
    s.host_write(s.next_byte_time_ns() == INT64_MAX ? 0 : s.next_byte_time_ns(), f);
    Bytes out;
    for (auto& [t, b] : drain(s, 5'000'000'000).bytes) out.push_back(b);
    return out;
  };
  // Type: ACK, then BA "LMS291;S05..." with status.
  Bytes out = request(kCmdType, {});
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out[0], kAck);
  auto t = p.feed(out);
  ASSERT_EQ(t.size(), 1U);
  EXPECT_EQ(t[0].command, 0xBA);
  EXPECT_EQ(std::string(t[0].data.begin(), t[0].data.begin() + 10), "LMS291;S05");
  // Angle/resolution 100 deg at 0.5 deg: BB 01 64 00 32 00.
  out = request(kCmdVariant, {100, 0, 50, 0});
  t = p.feed(out);
  ASSERT_EQ(t.size(), 1U);
  EXPECT_EQ(t[0].command, 0xBB);
  EXPECT_EQ(t[0].data, (Bytes{0x01, 100, 0, 50, 0}));
  EXPECT_EQ(s.config().value_count(), 201);
  // An impossible variant is refused (00) and the configuration kept.
  t = p.feed(request(kCmdVariant, {180, 0, 25, 0}));
  ASSERT_EQ(t.size(), 1U);
  EXPECT_EQ(t[0].data[0], 0x00);
  EXPECT_EQ(s.config().angle_deg, 100);
  // Status: B1 with the operating mode byte.
  t = p.feed(request(kCmdStatus, {}));
  ASSERT_EQ(t.size(), 1U);
  EXPECT_EQ(t[0].command, 0xB1);
  EXPECT_EQ(t[0].data.size(), 152U);
  // Baud change to 38400: the reply, exactly the listing's bytes after the ACK.
  out = request(kCmdMode, {kBaud38400});
  EXPECT_EQ(out, (Bytes{0x06, 0x02, 0x80, 0x03, 0x00, 0xA0, 0x00, 0x10, 0x16, 0x0A}));
  EXPECT_EQ(s.config().baud, 38400U);
  // One scan on request: B0 with 201 values of 2500 mm.
  t = p.feed(request(kCmdRequestValues, {0x01}));
  ASSERT_EQ(t.size(), 1U);
  const auto mv = decode_measured_values(t[0]);
  ASSERT_TRUE(mv);
  EXPECT_EQ(mv->values.size(), 201U);
  EXPECT_EQ(mv->values[100], 2500);
  // Unknown command: NAK.
  EXPECT_EQ(request(0x7E, {}), (Bytes{kNak}));
}

// Times each B0 telegram in a continuous stream: first-byte and last-byte completion.
struct TelegramTiming {
  std::int64_t first_ns, last_ns;
};
std::vector<TelegramTiming> continuous_timings(std::uint32_t baud, std::int64_t until_ns) {
  Lms291 s(constant_range(3.0), ScanConfig{180, 100, Unit::mm, baud});
  const Bytes start = {0x02, 0x00, 0x02, 0x00, 0x20, 0x24, 0x34, 0x08};
  s.host_write(0, start);
  const Capture c = drain(s, until_ns);
  // Skip the ACK and the 9-byte A0 reply, then cut 372-byte telegrams.
  std::vector<TelegramTiming> out;
  for (std::size_t i = 10; i + 372 <= c.bytes.size(); i += 372) {
    EXPECT_EQ(c.bytes[i].second, 0x02);
    out.push_back({c.bytes[i].first, c.bytes[i + 371].first});
  }
  return out;
}

TEST(Lms291Emulator, PacingAt38400Baud) {
  // 372 bytes x 10 bits / 38400 baud = 0.096875 s = 96.875 ms from the start of the first
  // byte to the end of the last; the first byte itself ends 1/3840 s = 260.417 us after
  // the start, so first-to-last completion is 371 byte times = 96.614583 ms.
  const auto tt = continuous_timings(38400, 2'000'000'000);
  ASSERT_GE(tt.size(), 10U);
  const std::int64_t byte_ns = 260'417;  // 10 / 38400 s rounded to ns
  for (const auto& t : tt) EXPECT_EQ(t.last_ns - t.first_ns, 371 * byte_ns);
  // Start of the first byte = its completion minus one byte time.
  const double telegram_ms =
      static_cast<double>(tt[0].last_ns - (tt[0].first_ns - byte_ns)) / 1e6;
  EXPECT_NEAR(telegram_ms, 96.875, 0.001);
  // Each telegram starts at the first scan completed after the line is free: 96.875 ms
  // is 7.27 mirror periods of 13.333 ms, so telegrams start 8 periods apart (9.375/s).
  for (std::size_t i = 1; i < tt.size(); ++i) {
    const std::int64_t start_gap = (tt[i].first_ns - byte_ns) - (tt[i - 1].first_ns - byte_ns);
    EXPECT_EQ(start_gap, 8 * kMirrorPeriodNs);
  }
}

TEST(Lms291Emulator, ScanRateBoundByLinkOrMirror) {
  // Telegrams in the first 10 s at each rate: telegram time 372 x 10 / baud.
  //   9600:  387.5 ms = 29.06 periods -> a telegram every 30 periods (2.5/s)
  //   19200: 193.75 ms = 14.53 periods -> every 15 periods (5/s)
  //   500k:  7.44 ms < one period -> every period, the mirror's 75/s
  struct Case {
    std::uint32_t baud;
    std::int64_t periods;
  };
  for (const Case c : {Case{9600, 30}, Case{19200, 15}, Case{500000, 1}}) {
    const auto tt = continuous_timings(c.baud, 3'000'000'000);
    ASSERT_GE(tt.size(), 5U) << c.baud;
    for (std::size_t i = 1; i < tt.size(); ++i) {
      EXPECT_EQ(tt[i].first_ns - tt[i - 1].first_ns, c.periods * kMirrorPeriodNs) << c.baud;
    }
  }
}

TEST(Lms291Emulator, FailedScannerIsSilent) {
  Lms291 s(constant_range(1.0), ScanConfig{180, 100, Unit::mm, 38400});
  s.host_write(0, Bytes{0x02, 0x00, 0x02, 0x00, 0x20, 0x24, 0x34, 0x08});
  (void)drain(s, 500'000'000);
  s.set_failed(true);
  EXPECT_TRUE(drain(s, 2'000'000'000).bytes.size() <= 372U);  // at most the one under way
  EXPECT_EQ(s.next_byte_time_ns(), INT64_MAX);
}

// ---- reading into buffers the caller reuses ----

TEST(Lms291Parser, FeedingIntoABufferFindsWhatFeedingTheWholeStreamFinds) {
  // Garbage, a false header swallowing a real frame (found again after the CRC fails) and
  // two good frames, fed in random-sized chunks into one reused buffer: the telegrams of
  // feeding the stream at once, in order, even where a reject spans two chunks.
  const Bytes real = measured_values_frame(std::vector<std::uint16_t>{1234}, Unit::mm);
  const Bytes more = measured_values_frame(std::vector<std::uint16_t>{7, 8, 9}, Unit::cm);
  Bytes stream = {0x06, 0x55, 0x02, 0x13, 0x02, 0x80, 0x0E, 0x00};
  stream.insert(stream.end(), real.begin(), real.end());
  stream.insert(stream.end(), {0, 0, 0, 0, 0});
  stream.insert(stream.end(), more.begin(), more.end());
  stream.insert(stream.end(), real.begin(), real.end());
  TelegramParser whole;
  const std::vector<Telegram> want = whole.feed(stream);
  ASSERT_EQ(want.size(), 3U);
  std::mt19937_64 rng(7);
  for (int round = 0; round < 20; ++round) {
    TelegramParser p;
    std::vector<Telegram> buffer, got;
    for (std::size_t i = 0; i < stream.size();) {
      const std::size_t n = std::min<std::size_t>(1 + rng() % 9, stream.size() - i);
      buffer.clear();
      p.feed(std::span(stream.data() + i, n), buffer);
      for (auto& t : buffer) got.push_back(t);
      i += n;
    }
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(got[k].command, want[k].command);
      EXPECT_EQ(got[k].data, want[k].data);
      EXPECT_EQ(got[k].status, want[k].status);
    }
    EXPECT_EQ(p.crc_errors(), whole.crc_errors());
    EXPECT_EQ(p.bytes_discarded(), whole.bytes_discarded());
  }
}

TEST(Lms291Emulator, BytesReadIntoABufferAreTheBytesOfReadingEachTime) {
  // One scanner read every 5 ms into a reused buffer, another once a second (its queue
  // then holds tens of kB, read partly: the part read is dropped from the front), both
  // streaming at 500 kbaud for 5 s: the same bytes in the same order, and the same next
  // byte time at the end.
  auto range = [](std::int64_t t, const ScanConfig& c) {
    std::vector<double> v(static_cast<std::size_t>(c.value_count()));
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = 1.0 + 0.001 * static_cast<double>((t / 1'000'000 + i) % 5000);
    return v;
  };
  const Bytes start = {0x02, 0x00, 0x02, 0x00, 0x20, 0x24, 0x34, 0x08};
  Lms291 fine(range, ScanConfig{180, 100, Unit::mm, 500000});
  Lms291 coarse(range, ScanConfig{180, 100, Unit::mm, 500000});
  fine.host_write(0, start);
  coarse.host_write(0, start);
  Bytes a, b, buffer;
  constexpr std::int64_t kEnd = 5'000'000'000;
  for (std::int64_t t = 5'000'000; t <= kEnd; t += 5'000'000) {
    fine.read_until(t, buffer);
    a.insert(a.end(), buffer.begin(), buffer.end());
    if (t % 1'000'000'000 == 0) {
      const Bytes got = coarse.read_until(t);
      b.insert(b.end(), got.begin(), got.end());
    }
  }
  EXPECT_GT(a.size(), 100'000U);
  EXPECT_EQ(a, b);
  EXPECT_EQ(fine.next_byte_time_ns(), coarse.next_byte_time_ns());
  EXPECT_EQ(fine.telegrams_sent(), coarse.telegrams_sent());
}

}  // namespace
