#include "can/trc.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "can/trace_error.hpp"
#include "can/trace_reader.hpp"
#include "trace_test_util.hpp"

namespace hil::can {
namespace {

// 46006.5 days after 1899-12-30: 2025-12-15 12:00:00 UTC.
constexpr TimeNs kStart = 1'765'800'000'000'000'000;

std::vector<TimedFrame> read_all(const std::string& path, std::vector<std::string>* buses = nullptr) {
  TrcReader r(path);
  std::vector<TimedFrame> out;
  TimedFrame f;
  while (r.next(f)) {
    out.push_back(f);
    if (buses != nullptr) buses->push_back(r.interface_name());
  }
  return out;
}

TEST(TrcReader, Version21ColumnsFdRemoteAndErrorFrames) {
  test::TempDir tmp;
  test::write_text(tmp.file("a.trc"),
                   ";$FILEVERSION=2.1\r\n;$STARTTIME=46006.5\r\n;$COLUMNS=N,O,T,B,I,d,R,L,D\r\n;\r\n"
                   "      1         1.250 DT  1     0100 Rx -  3    01 02 03\r\n"
                   "      2         2.000 FB  2 18FEF100 Tx -  9    00 01 02 03 04 05 06 07 08 09 0A 0B\r\n"
                   "      3         3.000 RR  1     07FF Rx -  4\r\n"
                   "      4         4.000 ST  1        - Rx -  4    00 00 00 08\r\n"
                   "      5         5.000 ER  2        - Rx -  5    04 00 08 00 00\r\n"
                   "      6         6.000 DT  1     0123 Rx -  12   01 02 03 04 05 06 07 08\r\n");
  std::vector<std::string> buses;
  const auto f = read_all(tmp.file("a.trc"), &buses);
  ASSERT_EQ(f.size(), 5U);
  const std::uint8_t a[] = {1, 2, 3};
  EXPECT_EQ(f[0].frame, Frame::make_data(0x100, a));
  EXPECT_EQ(f[0].time_ns, kStart + 1'250'000);
  std::uint8_t twelve[12];
  for (std::uint8_t i = 0; i < 12; ++i) twelve[i] = i;
  EXPECT_EQ(f[1].frame, Frame::make_fd(0x18FEF100, twelve, true, true, false));
  EXPECT_EQ(buses[1], "2");
  EXPECT_EQ(f[2].frame, Frame::make_remote(0x7FF, 4));
  EXPECT_TRUE(f[3].frame.is_error());
  EXPECT_EQ(f[3].time_ns, kStart + 5'000'000);
  const std::uint8_t eight[] = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(f[4].frame, Frame::make_data_dlc(0x123, 12, eight));
}

TEST(TrcReader, Version1LayoutsAndTheirSkippedLines) {
  test::TempDir tmp;
  test::write_text(tmp.file("v10.trc"),
                   ";##########\n;   Start time: 15.12.2025 12:00:00.000\n"
                   "     1)      1841  0001  8  00 11 22 33 44 55 66 77\n"
                   "     2)      1842  FFFFFFFF  4  00 00 00 08\n"
                   "     3)      1850  12345678  2  RTR\n");
  EXPECT_EQ(detect_trace_format(tmp.file("v10.trc")), TraceFormat::trc);
  auto f = read_all(tmp.file("v10.trc"));
  ASSERT_EQ(f.size(), 2U);
  EXPECT_EQ(f[0].time_ns, 1'841'000'000);
  EXPECT_EQ(f[1].frame, Frame::make_remote(0x12345678, 2, true));
  test::write_text(tmp.file("v12.trc"),
                   ";$FILEVERSION=1.2\n;$STARTTIME=46006.5\n"
                   "     1)      1059.9 2  Rx     0300  2  0A 0B\n"
                   "     2)      1060.0 1  Warng  FFFFFFFF  4  00 00 00 08  BUSHEAVY\n");
  std::vector<std::string> buses;
  f = read_all(tmp.file("v12.trc"), &buses);
  ASSERT_EQ(f.size(), 1U);
  EXPECT_EQ(f[0].time_ns, kStart + 1'059'900'000);
  EXPECT_EQ(buses[0], "2");
  test::write_text(tmp.file("v13.trc"),
                   ";$FILEVERSION=1.3\n;$STARTTIME=46006.5\n     1)      1.5 3  Tx     0300 -  1  FF\n");
  TrcReader r(tmp.file("v13.trc"));
  TimedFrame one;
  ASSERT_TRUE(r.next(one));
  EXPECT_EQ(r.direction(), 'T');
  EXPECT_EQ(r.interface_name(), "3");
  EXPECT_EQ(r.version(), 103);
}

TEST(TrcReader, AStandardIdentifierOfFourDigitsBeyond11BitsIsAnError) {
  test::TempDir tmp;
  test::write_text(tmp.file("bad.trc"), ";$FILEVERSION=1.1\n;$STARTTIME=46006.5\n     1)  1.0  Rx  0800  0\n");
  try {
    read_all(tmp.file("bad.trc"));
    FAIL() << "accepted";
  } catch (const TraceParseError& e) {
    EXPECT_EQ(e.line(), 3U);
    EXPECT_EQ(e.column(), 19U);
  }
}

// The error a TRC text gives: "LINE:COLUMN: message".
std::string trc_error(const std::string& text) {
  test::TempDir tmp;
  test::write_text(tmp.file("t.trc"), text);
  try {
    read_all(tmp.file("t.trc"));
  } catch (const TraceParseError& e) {
    return std::to_string(e.line()) + ":" + std::to_string(e.column()) + ": " + e.message();
  }
  return "accepted";
}

TEST(TrcReader, StartTimesWithinInt64NanosecondsSince1970) {
  // 132320 days after 1899-12-30 is 2262-04-10, the last whole day int64 ns since 1970
  // hold; the day after is beyond them (it once wrapped around to a time before 1970).
  test::TempDir tmp;
  test::write_text(tmp.file("late.trc"), ";$FILEVERSION=1.1\n;$STARTTIME=132320\n     1)  1.5  Rx  0100  0\n");
  const auto r = read_all(tmp.file("late.trc"));
  ASSERT_EQ(r.size(), 1U);
  EXPECT_EQ(r[0].time_ns, (132'320LL - 25'569) * 86'400'000'000'000 + 1'500'000);
  EXPECT_EQ(trc_error(";$FILEVERSION=1.1\n;$STARTTIME=132321\n"),
            "2:13: start time '132321': beyond what int64 nanoseconds since 1970 hold");
  EXPECT_EQ(trc_error(";$FILEVERSION=1.1\n;$STARTTIME=99999999999999999999.5\n"),
            "2:13: start time '99999999999999999999.5': beyond what int64 nanoseconds since 1970 hold");
  EXPECT_EQ(trc_error(";$FILEVERSION=1.1\n;$STARTTIME=46006.5.5\n"),
            "2:13: start time '46006.5.5': expected days since 1899-12-30 as a decimal number");
}

TEST(TrcReader, OffsetsWithinInt64Nanoseconds) {
  // 9223372036854.775807 ms is INT64_MAX ns: read from a start at 1970 (25569 days),
  // refused one ns later, and refused when the start moves it beyond.
  test::TempDir tmp;
  test::write_text(tmp.file("far.trc"),
                   ";$FILEVERSION=1.1\n;$STARTTIME=25569\n     1)  9223372036854.775807  Rx  0100  0\n");
  const auto r = read_all(tmp.file("far.trc"));
  ASSERT_EQ(r.size(), 1U);
  EXPECT_EQ(r[0].time_ns, std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(trc_error(";$FILEVERSION=1.1\n;$STARTTIME=25569\n     1)  9223372036854.775808  Rx  0100  0\n"),
            "3:10: time offset '9223372036854.775808' ms: beyond what int64 nanoseconds hold");
  EXPECT_EQ(trc_error(";$FILEVERSION=1.1\n;$STARTTIME=25570\n     1)  9223372036854.775807  Rx  0100  0\n"),
            "3:10: time beyond what int64 nanoseconds hold");
  EXPECT_EQ(trc_error(";$FILEVERSION=1.1\n;$STARTTIME=25569\n     1)  1.0000001  Rx  0100  0\n"),
            "3:10: expected the time offset in ms (up to 6 decimals), found '1.0000001'");
}

TEST(TrcReader, FixturesAreRecognised) {
  for (const char* name : {"peak-v2.1.trc", "peak-v1.3.trc"}) {
    const std::string path = std::string(AGV_FIXTURES_DIR "/traces/") + name;
    EXPECT_EQ(detect_trace_format(path), TraceFormat::trc) << name;
    EXPECT_GT(read_all(path).size(), 20U) << name;
  }
}

}  // namespace
}  // namespace hil::can
