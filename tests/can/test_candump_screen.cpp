#include "can/candump_screen.hpp"

#include <gtest/gtest.h>

#include "can/trace_error.hpp"
#include "can/trace_reader.hpp"
#include "trace_test_util.hpp"

namespace hil::can {
namespace {

std::vector<TimedFrame> read_all(const std::string& path, std::vector<std::string>* names = nullptr) {
  CandumpScreenReader r(path);
  std::vector<TimedFrame> out;
  TimedFrame f;
  while (r.next(f)) {
    out.push_back(f);
    if (names != nullptr) names->push_back(r.interface_name());
  }
  return out;
}

TEST(CandumpScreenReader, AbsoluteTimesAndEveryKind) {
  test::TempDir tmp;
  test::write_text(tmp.file("a.txt"),
                   "$ candump -ta -x -8 any\n"
                   " (1436509052.249713)  can0  RX - -  123   [2]  11 22\n"
                   " (1436509052.249800)  can1  TX B E  12345678  [12]  00 11 22 33 44 55 66 77 88 99 AA BB\n"
                   " (1436509052.250000)  can0  RX - -  7FF   [4]  remote request\n"
                   " (1436509052.250100)  can0  RX - -  123   {C}  01 02 03 04 05 06 07 08   '........'\n"
                   " (1436509052.250200)  can0  RX - -  20000080   [8]  00 00 00 00 00 00 00 00   ERRORFRAME\n"
                   "\tprotocol-violation{{}{}}\n");
  EXPECT_EQ(detect_trace_format(tmp.file("a.txt")), TraceFormat::candump_screen);
  std::vector<std::string> names;
  const auto f = read_all(tmp.file("a.txt"), &names);
  ASSERT_EQ(f.size(), 5U);
  EXPECT_EQ(f[0].time_ns, 1'436'509'052'249'713'000);
  const std::uint8_t two[] = {0x11, 0x22};
  EXPECT_EQ(f[0].frame, Frame::make_data(0x123, two));
  std::uint8_t twelve[12];
  for (std::uint8_t i = 0; i < 12; ++i) twelve[i] = static_cast<std::uint8_t>(i * 0x11);
  EXPECT_EQ(f[1].frame, Frame::make_fd(0x12345678, twelve, true, true, true));
  EXPECT_EQ(names[1], "can1");
  EXPECT_EQ(f[2].frame, Frame::make_remote(0x7FF, 4));
  const std::uint8_t eight[] = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(f[3].frame, Frame::make_data_dlc(0x123, 12, eight));
  EXPECT_TRUE(f[4].frame.is_error());
}

TEST(CandumpScreenReader, DeltaTimesAreSummedAndSinceStartKept) {
  test::TempDir tmp;
  test::write_text(tmp.file("td.txt"), " (000.000000)  can0  123   [0]\n (000.010000)  can0  123   [0]\n"
                                       " (000.005000)  can0  123   [0]\n");
  CandumpScreenReader td(tmp.file("td.txt"));
  EXPECT_EQ(td.times(), CandumpScreenReader::Times::delta);
  const auto a = read_all(tmp.file("td.txt"));
  ASSERT_EQ(a.size(), 3U);
  EXPECT_EQ(a[2].time_ns, 15'000'000);
  test::write_text(tmp.file("tz.txt"), " (000.000000)  can0  123   [0]\n (000.010000)  can0  123   [0]\n"
                                       " (000.015000)  can0  123   [0]\n");
  CandumpScreenReader tz(tmp.file("tz.txt"));
  EXPECT_EQ(tz.times(), CandumpScreenReader::Times::since_start);
  EXPECT_EQ(read_all(tmp.file("tz.txt"))[2].time_ns, 15'000'000);
}

TEST(CandumpScreenReader, MalformedLineSaysWhere) {
  test::TempDir tmp;
  test::write_text(tmp.file("bad.txt"), " (000.000000)  can0  123   [2]  11\n");
  try {
    read_all(tmp.file("bad.txt"));
    FAIL() << "accepted";
  } catch (const TraceParseError& e) {
    EXPECT_EQ(e.line(), 1U);
    EXPECT_EQ(e.message(), "expected 2 data bytes, found 1");
  }
}

TEST(CandumpScreenReader, AbsoluteTimesUpToInt64NanosecondsAndNoFurther) {
  test::TempDir tmp;
  test::write_text(tmp.file("late.txt"), " (9223372036.854775807)  can0  123   [1]  11\n");
  const auto r = read_all(tmp.file("late.txt"));
  ASSERT_EQ(r.size(), 1U);
  EXPECT_EQ(r[0].time_ns, 9'223'372'036'854'775'807);
  for (const char* line : {" (9223372036.854775808)  can0  123   [1]  11\n",  //
                           " (9223372037.000000)  can0  123   [1]  11\n",
                           " (123456789012345678901.000000)  can0  123   [1]  11\n"}) {
    test::write_text(tmp.file("far.txt"), line);
    try {
      read_all(tmp.file("far.txt"));
      FAIL() << "accepted " << line;
    } catch (const TraceParseError& e) {
      EXPECT_EQ(e.column(), 3U) << line;
      EXPECT_EQ(e.message(), "timestamp seconds out of range") << line;
    }
  }
}

TEST(CandumpScreenReader, ALogLineIsNotScreenOutput) {
  EXPECT_FALSE(is_candump_screen_line("(1436509052.249713) can0 123#1122"));
  EXPECT_TRUE(is_candump_screen_line("  (1436509052.249713)  can0       123   [2]  11 22"));
}

}  // namespace
}  // namespace hil::can
