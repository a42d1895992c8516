#include "can/candump.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "can/cansend.hpp"
#include "can/error_frame.hpp"
#include "can/trace_error.hpp"
#include "trace_test_util.hpp"

namespace hil::can {
namespace {

const std::string kTraces = std::string(AGV_FIXTURES_DIR) + "/traces/";

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A fresh path in this test program's own temporary directory, which is removed with
// its files when the program exits (a test left files behind in /tmp before).
std::string temp_path(const std::string& name) {
  static const hil::can::test::TempDir dir;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return dir.file(std::string(info->name()) + "_" + name);
}

std::string write_text(const std::string& name, const std::string& text) {
  const std::string path = temp_path(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

struct Record {
  TimedFrame frame;
  std::string interface_name;
  char direction = 0;
  std::uint64_t line = 0;
};

std::vector<Record> read_all(const std::string& path, CandumpReadOptions options = {}) {
  CandumpReader reader(path, options);
  std::vector<Record> out;
  TimedFrame tf;
  while (reader.next(tf)) {
    out.push_back({tf, reader.interface_name(), reader.direction(), reader.line_number()});
  }
  return out;
}

std::string write_all(const std::vector<Record>& records, const std::string& path,
                      CandumpWriteOptions options = {}, bool directions = false) {
  CandumpWriter writer(path, options);
  for (const auto& r : records) writer.write(r.frame, r.interface_name, directions ? r.direction : '\0');
  writer.commit();
  return slurp(path);
}

// Runs a shell command; fails the test on a non-zero status.
void run(const std::string& command) {
  const int status = std::system(command.c_str());
  ASSERT_EQ(status, 0) << command;
}

TEST(CandumpReader, TimestampsAreExactNanoseconds) {
  const std::string path = write_text("t.log",
                                      "(1436509052.249713) can0 123#DEADBEEF\n"
                                      "(1436509052.249713123) can0 123#DEADBEEF\n"
                                      "(0000000000.000001) can0 123#\n"
                                      "(9223372036.854775807) can0 123#\n");
  const auto r = read_all(path);
  ASSERT_EQ(r.size(), 4U);
  // 1436509052 s * 1e9 + 249713 us * 1000
  EXPECT_EQ(r[0].frame.time_ns, 1436509052249713000LL);
  EXPECT_EQ(r[1].frame.time_ns, 1436509052249713123LL);
  EXPECT_EQ(r[2].frame.time_ns, 1000);
  // The largest accepted time is INT64_MAX ns.
  EXPECT_EQ(r[3].frame.time_ns, 9223372036854775807LL);
  EXPECT_EQ(r[0].frame.frame, parse_cansend("123#DEADBEEF"));
  EXPECT_EQ(r[0].interface_name, "can0");
}

TEST(CandumpReader, ShortFixtureContent) {
  CandumpReader reader(kTraces + "agv-short.log");
  std::vector<Record> r;
  TimedFrame tf;
  while (reader.next(tf)) r.push_back({tf, reader.interface_name(), reader.direction(), reader.line_number()});
  ASSERT_EQ(r.size(), 79U);  // `wc -l`: 79 lines, every one a frame
  EXPECT_EQ(reader.skipped_lines(), 0U);
  EXPECT_EQ(reader.interface_names(), std::vector<std::string>{"can0"});
  // Line 1: (1765623600.000150) can0 101#01F4000001000000
  EXPECT_EQ(r[0].frame.time_ns, 1765623600000150000LL);
  EXPECT_EQ(r[0].frame.frame.id, 0x101U);
  EXPECT_EQ(r[0].frame.frame.dlc, 8);
  EXPECT_EQ(r[0].frame.frame.data[1], 0xF4);
  // Line 48: the stuff error with counters: TEC 8 in byte 6.
  EXPECT_EQ(r[47].line, 48U);
  ASSERT_TRUE(r[47].frame.frame.is_error());
  EXPECT_EQ(r[47].frame.frame.id, CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT);
  EXPECT_EQ(ErrorInfo::from_frame(r[47].frame.frame).tx_error_count, 8);
  // Line 50: 120#R8, a remote frame requesting 8 bytes.
  EXPECT_TRUE(r[49].frame.frame.is_remote());
  EXPECT_EQ(r[49].frame.frame.dlc, 8);
  // Line 79: 18FF0000#R3, extended remote frame.
  EXPECT_TRUE(r[78].frame.frame.extended);
  EXPECT_TRUE(r[78].frame.frame.is_remote());
  EXPECT_EQ(r[78].frame.frame.id, 0x18FF0000U);
  EXPECT_EQ(r[78].frame.frame.dlc, 3);
}

TEST(CandumpRoundTrip, ShortFixtureByteForByte) {
  const std::string fixture = kTraces + "agv-short.log";
  EXPECT_EQ(write_all(read_all(fixture), temp_path("out.log")), slurp(fixture));
}

TEST(CandumpRoundTrip, NanosecondFixtureByteForByte) {
  const std::string fixture = kTraces + "agv-ns.log";
  const auto r = read_all(fixture);
  ASSERT_EQ(r.size(), 9U);
  EXPECT_EQ(r[0].frame.time_ns, 1765623600000150125LL);
  EXPECT_EQ(r[8].frame.time_ns, 1);  // (0000000000.000000001)
  CandumpWriteOptions nine;
  nine.decimals = 9;
  EXPECT_EQ(write_all(r, temp_path("out.log"), nine), slurp(fixture));
}

TEST(CandumpRoundTrip, PaddedInterfaceNamesAsCandumpWritesThem) {
  // candump can0,can10 -L right-aligns names to 5 characters ("%*s"): " can0".
  const std::string fixture = kTraces + "agv-two-buses.log";
  CandumpReader reader(fixture);
  TimedFrame tf;
  std::vector<Record> r;
  while (reader.next(tf)) r.push_back({tf, reader.interface_name(), 0, 0});
  EXPECT_EQ(reader.interface_names(), (std::vector<std::string>{"can0", "can10"}));
  CandumpWriteOptions padded;
  padded.interface_width = 5;
  EXPECT_EQ(write_all(r, temp_path("out.log"), padded), slurp(fixture));
}

TEST(CandumpReader, MixedFixtureSkipsLikeCanplayer) {
  CandumpReader reader(kTraces + "agv-mixed.log");
  std::vector<Record> r;
  TimedFrame tf;
  std::vector<int> decimals;
  while (reader.next(tf)) {
    r.push_back({tf, reader.interface_name(), reader.direction(), reader.line_number()});
    decimals.push_back(reader.timestamp_decimals());
  }
  // Lines 1 (comment), 2 (blank), 3 (text), 6 (starts with a blank), 12 (blank), 13 (comment)
  // do not begin with '(' and are skipped; the other 9 lines are frames.
  EXPECT_EQ(reader.skipped_lines(), 6U);
  ASSERT_EQ(r.size(), 9U);
  std::vector<std::uint64_t> lines;
  for (const auto& x : r) lines.push_back(x.line);
  EXPECT_EQ(lines, (std::vector<std::uint64_t>{4, 5, 7, 8, 9, 10, 11, 14, 15}));
  EXPECT_EQ(r[1].frame.frame, parse_cansend("102#01F4000001000000"));  // '.' separators
  EXPECT_EQ(r[2].frame.frame, parse_cansend("1A2#DEADBEEF"));          // lower case
  EXPECT_TRUE(r[3].frame.frame.is_remote());                           // 7e0#r
  EXPECT_EQ(r[4].direction, 'R');                                      // "120#R8 R"
  EXPECT_EQ(r[4].frame.frame.dlc, 8);
  EXPECT_EQ(r[5].direction, 'T');  // CRLF line
  EXPECT_EQ(r[5].frame.frame.id, 0x18DA01F1U);
  EXPECT_EQ(r[6].interface_name, "vcan0");  // tab separated
  EXPECT_TRUE(r[6].frame.frame.is_error());
  EXPECT_EQ(r[6].frame.frame.id, CAN_ERR_BUSERROR);
  EXPECT_EQ(decimals[7], 9);
  EXPECT_EQ(r[7].frame.time_ns, 1765623600007355999LL);
  EXPECT_EQ(r[8].frame.frame, parse_cansend("7FF#0102"));  // last line without '\n'
  EXPECT_EQ(reader.interface_names(), (std::vector<std::string>{"can0", "vcan0"}));
}

TEST(CandumpReader, TimesBeyondInt64NanosecondsAreErrors) {
  // One past INT64_MAX in the last decimal (general path), in the seconds with 6 decimals
  // (the fast path of candump's own layout), and in seconds of 20 digits.
  for (const char* line : {"(9223372036.854775808) can0 123#\n", "(9223372037.000000) can0 123#\n",
                           "(99999999999999999999.000000) can0 123#\n"}) {
    const std::string path = write_text("far.log", line);
    try {
      read_all(path);
      FAIL() << "accepted " << line;
    } catch (const TraceParseError& e) {
      EXPECT_EQ(e.line(), 1U) << line;
      EXPECT_EQ(e.column(), 2U) << line;
      EXPECT_EQ(e.message(), "timestamp seconds out of range") << line;
    }
  }
}

TEST(CandumpReader, TheLatestTimeTheWriterWritesReadsBack) {
  // Times from 9223372036 s on were refused by an older guard (seconds <= 9223372035)
  // although the writer writes them: the reader takes every int64 time the writer does.
  std::vector<Record> records(2);
  records[0].frame.time_ns = std::numeric_limits<std::int64_t>::max();
  records[1].frame.time_ns = 9'223'372'036'000'000'000;
  for (auto& r : records) {
    r.frame.frame = parse_cansend("123#11");
    r.interface_name = "can0";
  }
  CandumpWriteOptions nine;
  nine.decimals = 9;
  const std::string path = temp_path("late.log");
  write_all(records, path, nine);
  const auto back = read_all(path);
  ASSERT_EQ(back.size(), 2U);
  EXPECT_EQ(back[0].frame.time_ns, std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(back[1].frame.time_ns, 9'223'372'036'000'000'000);
  const auto micro = read_all(write_text("late6.log", "(9223372036.854775) can0 123#11\n"));
  ASSERT_EQ(micro.size(), 1U);
  EXPECT_EQ(micro[0].frame.time_ns, 9'223'372'036'854'775'000);
}

TEST(CandumpReader, LinesThatShareTheirSecondsReadTheirOwnTimes) {
  // The reader reuses the seconds of the line before when the ten digits are the same:
  // each line's time must still be its own, whatever the line before it held, and a
  // change in any one of the ten digits must be seen (the last two are compared apart).
  const std::string path = write_text("shared.log",
                                      "(1765623600.000418) can0 010#01\n"
                                      "(1765623600.999999) can0 010#02\n"
                                      "(1765623600.000001123) can0 010#03\n"
                                      "(1765623601.000000) can0 010#04\n"
                                      "(1765623610.000000) can0 010#05\n"
                                      "(2765623610.000000) can0 010#06\n"
                                      "(2765623610.5) can0 010#07\n"
                                      "(2765623610.500001) can0 010#08\n"
                                      "(0000000000.000002) can0 010#09\n");
  const auto r = read_all(path);
  ASSERT_EQ(r.size(), 9U);
  const std::int64_t expected[] = {1765623600000418000LL, 1765623600999999000LL, 1765623600000001123LL,
                                   1765623601000000000LL, 1765623610000000000LL, 2765623610000000000LL,
                                   2765623610500000000LL, 2765623610500001000LL, 2000LL};
  for (std::size_t i = 0; i < r.size(); ++i) EXPECT_EQ(r[i].frame.time_ns, expected[i]) << "line " << i + 1;
}

TEST(CandumpReader, ALineAfterOneOfTheSameSecondsIsStillCheckedForOverflow) {
  // 9223372036 s holds fractions up to .854775807 only: after a valid line of those
  // seconds, a line with a larger fraction must be refused, not given the seconds read
  // before plus its fraction (which overflows int64).
  const std::string path = write_text("edge.log",
                                      "(9223372036.854775) can0 123#\n"
                                      "(9223372036.854776) can0 123#\n");
  try {
    read_all(path);
    FAIL() << "accepted a time beyond INT64_MAX ns";
  } catch (const TraceParseError& e) {
    EXPECT_EQ(e.line(), 2U);
    EXPECT_EQ(e.column(), 2U);
    EXPECT_EQ(e.message(), "timestamp seconds out of range");
  }
  // And seconds that are not digits are refused after a line whose first eight
  // characters they share.
  const std::string bad = write_text("bad.log",
                                     "(1765623600.000418) can0 123#\n"
                                     "(17656236x0.000419) can0 123#\n");
  EXPECT_THROW(read_all(bad), TraceParseError);
}

struct BadCase {
  const char* file;
  std::uint64_t column;
  const char* message;
};

TEST(CandumpReader, MalformedLinesGiveLineAndColumn) {
  // Every bad file has the bad line at line 4. Columns: '(' is 1, the 17 timestamp
  // characters 2..18, ')' 19, blank 20, "can0" 21..24, blank 25, the frame from 26.
  const BadCase cases[] = {
      {"bad-hex", 37, "expected the second hex digit of a data byte, found 'G'"},  // 26 + "123#DEADBEE"
      {"id-too-long", 26, "3 hex digits (standard) or 8 (extended)"},
      {"id-four-digits", 26, "3 hex digits (standard) or 8 (extended)"},
      {"standard-id-range", 26, "standard identifier above 7FF"},
      {"too-many-bytes", 46, "more than 8 data bytes"},  // 26 + 4 + 16
      {"odd-hex-digits", 35, "second hex digit"},         // 26 + "123#1122" + 1
      {"missing-hash", 37, "expected '#' after the identifier"},  // 11 hex digits from 26
      {"timestamp-decimals", 13, "expected 1 to 9 decimals"},
      {"timestamp-no-dot", 12, "expected '.' in the timestamp"},
      {"timestamp-no-paren", 19, "expected ')' after the timestamp"},
      {"not-a-frame", 2, "expected the seconds of the timestamp"},
      {"missing-frame", 25, "expected a frame after the interface name"},
      {"fd-too-many-bytes", 160, "more than 64 data bytes (CAN FD)"},  // 26 + "123##1" + 128
      {"len8-dlc", 47, "DLC digit 9..F after '_'"},
      {"remote-error", 35, "an error frame cannot be a remote frame"},
      {"trailing-text", 33, "unexpected text after the frame"},
      {"interface-too-long", 21, "interface name longer than 15 characters"},
  };
  for (const auto& c : cases) {
    const std::string path = kTraces + "bad/" + c.file + ".log";
    try {
      read_all(path);
      ADD_FAILURE() << c.file << ": no error";
    } catch (const TraceParseError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.line(), 4U) << c.file;
      EXPECT_EQ(e.column(), c.column) << c.file << ": " << e.what();
      EXPECT_NE(e.message().find(c.message), std::string::npos) << c.file << ": " << e.what();
      const std::string prefix = path + ":4:" + std::to_string(c.column) + ": error: ";
      EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0U) << e.what();
    }
  }
}

TEST(CandumpReader, FdLinesCanBeSkippedAndCounted) {
  CandumpReadOptions options;
  options.skip_fd = true;
  CandumpReader reader(kTraces + "fd-mixed.log", options);
  TimedFrame tf;
  int frames = 0;
  while (reader.next(tf)) ++frames;
  EXPECT_EQ(frames, 3);  // lines 1, 3 and 5; line 4 is the CAN FD frame
  EXPECT_EQ(reader.skipped_fd_lines(), 1U);
  EXPECT_EQ(reader.skipped_lines(), 1U);  // the comment on line 2
}

TEST(CandumpReader, InterfaceOfASkippedFdLineDoesNotLeak) {
  const std::string path = write_text("fd.log",
                                      "(1.000000) can0 123#00\n"
                                      "(2.000000) vcan0 123##100\n"
                                      "(3.000000) vcan0 124#01\n"
                                      "(4.000000) can0 125#02\n");
  CandumpReadOptions options;
  options.skip_fd = true;
  const auto r = read_all(path, options);
  ASSERT_EQ(r.size(), 3U);
  EXPECT_EQ(r[0].interface_name, "can0");
  EXPECT_EQ(r[1].interface_name, "vcan0");
  EXPECT_EQ(r[1].line, 3U);
  EXPECT_EQ(r[2].interface_name, "can0");
}

TEST(CandumpReader, SmallBufferGivesTheSameFrames) {
  // 5000 seeded random frames, written by us, read back through a 4 KiB buffer so lines
  // straddle buffer refills.
  std::mt19937_64 rng(12345);
  std::vector<Record> records;
  TimeNs t = 1765623600000000000LL;
  for (int i = 0; i < 5000; ++i) {
    t += static_cast<TimeNs>(rng() % 2'000'000);
    std::array<std::uint8_t, 8> bytes{};
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    const auto len = static_cast<std::size_t>(rng() % 9);
    Frame f = (i % 7 == 0) ? Frame::make_data(static_cast<std::uint32_t>(rng() & kMaxExtendedId),
                                              std::span(bytes.data(), len), true)
              : (i % 11 == 0) ? Frame::make_remote(static_cast<std::uint32_t>(rng() & 0x7FF),
                                                   static_cast<std::uint8_t>(len))
                              : Frame::make_data(static_cast<std::uint32_t>(rng() & 0x7FF),
                                                 std::span(bytes.data(), len));
    records.push_back({{t, f}, (i % 3 == 0) ? "can1" : "can0", 0, 0});
  }
  CandumpWriteOptions nine;
  nine.decimals = 9;
  const std::string path = temp_path("big.log");
  const std::string text = write_all(records, path, nine);
  CandumpReadOptions small;
  small.buffer_bytes = 4096;
  const auto back = read_all(path, small);
  ASSERT_EQ(back.size(), records.size());
  for (std::size_t i = 0; i < records.size(); ++i) {
    ASSERT_EQ(back[i].frame, records[i].frame) << i;
    ASSERT_EQ(back[i].interface_name, records[i].interface_name) << i;
    ASSERT_EQ(back[i].line, i + 1);
  }
  EXPECT_EQ(write_all(back, temp_path("again.log"), nine), text);

  // The same frames with a comment of 0..199 characters after every 13th line and CRLF
  // line ends on every 5th: frames, line numbers and the skipped count must follow.
  std::string mixed;
  std::vector<std::uint64_t> lines;
  std::uint64_t line = 0;
  std::uint64_t comments = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    std::string l = format_candump_line(records[i].frame, records[i].interface_name, 0, nine);
    if (i % 5 == 0) l.insert(l.size() - 1, "\r");
    mixed += l;
    lines.push_back(++line);
    if (i % 13 == 0) {
      mixed += "#" + std::string(rng() % 200, 'c') + "\n";
      ++line;
      ++comments;
    }
  }
  mixed.pop_back();  // the last line without its newline
  CandumpReader reader(write_text("mixed.log", mixed), small);
  TimedFrame tf;
  std::size_t i = 0;
  while (reader.next(tf)) {
    ASSERT_LT(i, records.size());
    ASSERT_EQ(tf, records[i].frame) << i;
    ASSERT_EQ(reader.line_number(), lines[i]) << i;
    ++i;
  }
  EXPECT_EQ(i, records.size());
  EXPECT_EQ(reader.skipped_lines(), comments);
}

TEST(CandumpReader, LineLongerThanTheBufferIsAnError) {
  const std::string path = write_text("long.log", "(1.000000) can0 123#\n" + std::string(5000, 'x') + "\n");
  CandumpReadOptions small;
  small.buffer_bytes = 4096;
  try {
    read_all(path, small);
    FAIL() << "no error";
  } catch (const TraceParseError& e) {
    EXPECT_EQ(e.line(), 2U);
    EXPECT_NE(e.message().find("line longer than 4096 bytes"), std::string::npos);
  }
}

// What one reader gives for a file: every frame with its line, the counts, and the error
// that stopped it (empty if none).
struct Outcome {
  std::vector<Record> records;
  std::uint64_t skipped = 0, skipped_fd = 0;
  std::string error;
  bool operator==(const Outcome& o) const {
    if (records.size() != o.records.size() || skipped != o.skipped || skipped_fd != o.skipped_fd || error != o.error)
      return false;
    for (std::size_t i = 0; i < records.size(); ++i) {
      if (!(records[i].frame == o.records[i].frame) || records[i].interface_name != o.records[i].interface_name ||
          records[i].direction != o.records[i].direction || records[i].line != o.records[i].line)
        return false;
    }
    return true;
  }
};

Outcome outcome_of(const std::string& path, CandumpReadOptions options) {
  Outcome out;
  try {
    CandumpReader reader(path, options);
    TimedFrame tf;
    while (reader.next(tf)) out.records.push_back({tf, reader.interface_name(), reader.direction(), reader.line_number()});
    out.skipped = reader.skipped_lines();
    out.skipped_fd = reader.skipped_fd_lines();
  } catch (const TraceParseError& e) {
    out.error = e.what();
  }
  return out;
}

// A seeded log of classical and CAN FD lines, comments, blank lines and CRLF ends.
std::string random_log(std::mt19937_64& rng, std::size_t lines) {
  std::string text;
  TimeNs t = 1765623600000000000LL;
  for (std::size_t i = 0; i < lines; ++i) {
    const unsigned kind = static_cast<unsigned>(rng() % 16);
    if (kind == 0) {
      text += "# " + std::string(rng() % 300, 'c') + "\n";
      continue;
    }
    if (kind == 1) {
      text += "\n";
      continue;
    }
    t += static_cast<TimeNs>(rng() % 2'000'000);
    std::array<std::uint8_t, 64> bytes{};
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    Frame f = kind < 8 ? Frame::make_data(static_cast<std::uint32_t>(rng() & 0x7FF), std::span(bytes.data(), rng() % 9))
                       : Frame::make_fd(static_cast<std::uint32_t>(rng() & 0x7FF),
                                        std::span(bytes.data(), fd_dlc_to_length(static_cast<std::uint8_t>(rng() % 16))),
                                        (rng() & 1) != 0);
    std::string l = format_candump_line({t, f}, kind % 3 == 0 ? "vcan1" : "can0", kind == 9 ? 'R' : '\0');
    if (kind == 5) l.insert(l.size() - 1, "\r");
    text += l;
  }
  return text;
}

TEST(CandumpReader, MappedAndReadGiveTheSameFramesLinesAndErrors) {
  // Seeded logs, whole, cut anywhere (a last line without '\n'), with one byte changed
  // anywhere (an error, or a comment, or another frame), a line longer than the buffer,
  // and chunks between line starts: the mapped reader and read(2) agree on everything.
  std::mt19937_64 rng(20261215);
  for (int trial = 0; trial < 300; ++trial) {
    std::string text = random_log(rng, static_cast<std::size_t>(rng() % 400) + 1);
    const unsigned what = static_cast<unsigned>(rng() % 5);
    if (what == 1) text.resize(static_cast<std::size_t>(rng() % text.size()) + 1);
    if (what == 2) text[static_cast<std::size_t>(rng() % text.size())] = "x#( .\n\r0Z"[rng() % 9];
    if (what == 3) text.insert(static_cast<std::size_t>(rng() % text.size()), std::string(4096 + rng() % 3, 'L'));
    const std::string path = write_text("log" + std::to_string(trial), text);
    for (bool skip_fd : {false, true}) {
      CandumpReadOptions mapped{.skip_fd = skip_fd, .buffer_bytes = 4096};
      CandumpReadOptions read = mapped;
      read.map_file = false;
      if (what == 4) {  // a chunk: from the start of one line to the start of a later one
        std::vector<std::uint64_t> starts{0};
        for (std::size_t i = 0; i + 1 < text.size(); ++i)
          if (text[i] == '\n') starts.push_back(i + 1);
        const std::size_t a = static_cast<std::size_t>(rng() % starts.size());
        const std::size_t b = a + static_cast<std::size_t>(rng() % (starts.size() - a));
        mapped.begin_offset = read.begin_offset = starts[a];
        mapped.end_offset = read.end_offset = b > a ? starts[b] : 0;
      }
      const Outcome m = outcome_of(path, mapped);
      const Outcome r = outcome_of(path, read);
      ASSERT_TRUE(m == r) << "trial " << trial << " skip_fd " << skip_fd << ": mapped " << m.records.size() << " frames, '"
                          << m.error << "'; read " << r.records.size() << " frames, '" << r.error << "'";
    }
  }
}

// A log of `n` classical lines of equal length, as candump writes them.
std::string even_log(std::size_t n) {
  std::string text;
  for (std::size_t i = 0; i < n; ++i) {
    text += format_candump_line({static_cast<TimeNs>(1'000'000'000 + i * 1000),
                                 Frame::make_data(0x123, std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6, 7, 8})},
                                "can0");
  }
  return text;
}

TEST(CandumpReader, AFileThatShrinksWhileMappedIsAnErrorNotACrash) {
  // Cut at a page boundary (the pages after it raise SIGBUS, answered with zeros) and
  // inside a page (zeros without a signal), before and after the window being parsed.
  const std::string text = even_log(20000);  // 920 kB: several windows of 64 KiB
  const std::uint64_t line = text.size() / 20000;
  for (const std::uint64_t cut : {std::uint64_t{8192}, std::uint64_t{8192 + 1000}, std::uint64_t{300'000}}) {
    const std::string path = write_text("shrinks.log", text);
    CandumpReader reader(path, CandumpReadOptions{.buffer_bytes = 65536});
    TimedFrame tf;
    for (int i = 0; i < 100; ++i) ASSERT_TRUE(reader.next(tf));
    ASSERT_EQ(::truncate(path.c_str(), static_cast<off_t>(cut)), 0);
    std::uint64_t frames = 100;
    try {
      while (reader.next(tf)) {
        EXPECT_EQ(tf.time_ns, static_cast<TimeNs>(1'000'000'000 + frames * 1000)) << "a frame made of zeros";
        ++frames;
      }
      FAIL() << "no error after " << frames << " frames, cut at " << cut;
    } catch (const TraceParseError& e) {
      EXPECT_NE(e.message().find("the file shrank while it was read (now " + std::to_string(cut) +
                                 " bytes, mapped up to byte " + std::to_string(text.size()) + ")"),
                std::string::npos)
          << e.what();
      EXPECT_EQ(e.line(), frames + 1) << e.what();
    }
    // Every line before the cut is read when the cut is in the window being parsed.
    if (cut < 65536) {
      EXPECT_EQ(frames, cut / line);
    }
    EXPECT_LE(frames, cut / line) << "frames read past the cut";
  }
}

TEST(CandumpReader, AFileThatKeepsItsLengthReadsToTheEnd) {
  // The shrink check's passing side: the same file, untouched, is read whole.
  const std::string text = even_log(20000);
  const std::string path = write_text("whole.log", text);
  const auto r = read_all(path, CandumpReadOptions{.buffer_bytes = 65536});
  ASSERT_EQ(r.size(), 20000U);
  EXPECT_EQ(r.back().frame.time_ns, 1'000'000'000 + 19999 * 1000);
}

TEST(CandumpReader, LinesAppendedAfterOpeningAreReadAsBefore) {
  // A mapped file is read to its size when opened, then on with read(2): what was
  // appended meanwhile (a log still being written) is read as read(2) alone reads it,
  // the line cut at the old end included.
  const std::string whole = even_log(3000);
  const std::size_t line = whole.size() / 3000;
  std::string text = whole.substr(0, whole.size() - 20);
  const std::string path = write_text("grows.log", text);
  CandumpReader reader(path);
  TimedFrame tf;
  ASSERT_TRUE(reader.next(tf));
  std::ofstream(path, std::ios::binary | std::ios::app) << whole.substr(text.size()) << whole.substr(0, line);
  std::uint64_t frames = 1;
  while (reader.next(tf)) ++frames;
  EXPECT_EQ(frames, 3001U);
  EXPECT_EQ(tf.time_ns, 1'000'000'000);  // the appended copy of the first line
  EXPECT_EQ(reader.line_number(), 3001U);
}

TEST(CandumpReader, DashReadsStandardInput) {
  const std::string path = write_text("stdin.log", "(1.000000) can0 123#01\n(2.000000) can0 124#R\n");
  const int saved = ::dup(STDIN_FILENO);
  ASSERT_GE(saved, 0);
  const int fd = ::open(path.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::dup2(fd, STDIN_FILENO), STDIN_FILENO);
  ::close(fd);
  std::vector<Record> r;
  std::string name;
  {
    CandumpReader reader("-");
    name = reader.path();
    TimedFrame tf;
    while (reader.next(tf)) r.push_back({tf, reader.interface_name(), 0, reader.line_number()});
  }
  // Standard input is still open after the reader closed its descriptor.
  EXPECT_NE(::fcntl(STDIN_FILENO, F_GETFD), -1);
  ASSERT_EQ(::dup2(saved, STDIN_FILENO), STDIN_FILENO);
  ::close(saved);
  EXPECT_EQ(name, "<stdin>");
  ASSERT_EQ(r.size(), 2U);
  EXPECT_EQ(r[0].frame.time_ns, 1'000'000'000);
  EXPECT_TRUE(r[1].frame.frame.is_remote());
}

TEST(CandumpReader, EmptyAndMissingFiles) {
  EXPECT_TRUE(read_all(write_text("empty.log", "")).empty());
  EXPECT_THROW(CandumpReader(kTraces + "no-such-file.log"), std::system_error);
}

TEST(CandumpWriter, FormatsLikeCandump) {
  TimedFrame tf{1436509052249713999LL, parse_cansend("123#DEADBEEF")};
  // 6 decimals floor to the microsecond; seconds zero-padded to 10 digits ("%010lu").
  EXPECT_EQ(format_candump_line(tf, "can0"), "(1436509052.249713) can0 123#DEADBEEF\n");
  CandumpWriteOptions nine;
  nine.decimals = 9;
  EXPECT_EQ(format_candump_line(tf, "can0", 'R', nine), "(1436509052.249713999) can0 123#DEADBEEF R\n");
  tf.time_ns = 12'000'100'000;  // 12.0001 s
  EXPECT_EQ(format_candump_line(tf, "can0"), "(0000000012.000100) can0 123#DEADBEEF\n");
  CandumpWriteOptions asc2log_style;
  asc2log_style.seconds_width = 0;
  EXPECT_EQ(format_candump_line(tf, "can0", '\0', asc2log_style), "(12.000100) can0 123#DEADBEEF\n");
  tf.time_ns = -1;
  EXPECT_THROW(format_candump_line(tf, "can0"), std::invalid_argument);
  tf.time_ns = 0;
  EXPECT_THROW(format_candump_line(tf, ""), std::invalid_argument);
  EXPECT_THROW(format_candump_line(tf, "can 0"), std::invalid_argument);
  EXPECT_THROW(format_candump_line(tf, "can0123456789abc"), std::invalid_argument);  // 16 chars
}

TEST(CandumpWriter, TimesAreWhatPrintfWritesOnBothSidesOfTenDigitSeconds) {
  // candump's layout is written two digits at a time (seconds of at most ten digits: the
  // latest time of an int64 of nanoseconds is 9223372036 s); other widths and 9 decimals
  // digit by digit. Both are printf's text.
  const Frame f = parse_cansend("123#DEADBEEF");
  std::mt19937_64 rng(10);
  std::vector<TimeNs> times = {0, 999, 1'000, 999'999'999, 1'000'000'000, 999'999'999'999'999'999,
                               1'000'000'000'000'000'000, std::numeric_limits<TimeNs>::max()};
  for (int i = 0; i < 2000; ++i) times.push_back(static_cast<TimeNs>(rng() >> (1 + i % 40)));
  CandumpWriteOptions nine;
  nine.decimals = 9;
  CandumpWriteOptions unpadded;
  unpadded.seconds_width = 0;
  CandumpWriteOptions wide;
  wide.seconds_width = 12;
  for (const TimeNs t : times) {
    const auto sec = static_cast<unsigned long long>(t / 1'000'000'000);
    const auto ns = static_cast<unsigned long long>(t % 1'000'000'000);
    char want[96];
    std::snprintf(want, sizeof want, "(%010llu.%06llu) can0 123#DEADBEEF\n", sec, ns / 1000);
    EXPECT_EQ(format_candump_line({t, f}, "can0"), want) << t;
    std::snprintf(want, sizeof want, "(%010llu.%09llu) can0 123#DEADBEEF\n", sec, ns);
    EXPECT_EQ(format_candump_line({t, f}, "can0", '\0', nine), want) << t;
    std::snprintf(want, sizeof want, "(%llu.%06llu) can0 123#DEADBEEF\n", sec, ns / 1000);
    EXPECT_EQ(format_candump_line({t, f}, "can0", '\0', unpadded), want) << t;
    std::snprintf(want, sizeof want, "(%012llu.%06llu) can0 123#DEADBEEF\n", sec, ns / 1000);
    EXPECT_EQ(format_candump_line({t, f}, "can0", '\0', wide), want) << t;
  }
  EXPECT_EQ(format_candump_line({std::numeric_limits<TimeNs>::max(), f}, "can0"),
            "(9223372036.854775) can0 123#DEADBEEF\n");
}

TEST(CandumpWriter, LeavesNoFileWithoutCommit) {
  const std::string path = temp_path("never.log");
  {
    CandumpWriter writer(path);
    writer.write({1, parse_cansend("123#00")}, "can0");
  }
  EXPECT_NE(::access(path.c_str(), F_OK), 0);
  // Nor its temporary file ("<path>.tmp-XXXXXX").
  const std::string base = std::filesystem::path(path).filename().string();
  for (const auto& entry : std::filesystem::directory_iterator(::testing::TempDir())) {
    EXPECT_NE(entry.path().filename().string().rfind(base, 0), 0U) << entry.path();
  }
}

// ---------------------------------------------------------------- can-utils cross-checks

// asc2log (can-utils) is an independent candump-log writer: convert the ASC fixture (made by
// log2asc from agv-short.log) back to a log, read it with our reader, compare with the
// frames of agv-short.log, and reproduce asc2log's output byte for byte with our writer.
TEST(CandumpCrossCheck, ReadsAndReproducesAsc2logOutput) {
  const std::string out = temp_path("asc2log.log");
  // asc2log takes the absolute start time from the ASC "date" line through locale-dependent
  // strptime; without those locales it uses the current time, so only the time differences
  // are compared (they come from the ASC's relative timestamps, exactly).
  run("asc2log -I '" + kTraces + "agv-short.asc' -O '" + out + "' 2>/dev/null");
  const auto original = read_all(kTraces + "agv-short.log");
  const auto converted = read_all(out);
  ASSERT_EQ(converted.size(), original.size());
  int errors = 0, remotes = 0, extended = 0;
  for (std::size_t i = 0; i < original.size(); ++i) {
    const Frame& a = original[i].frame.frame;
    const Frame& b = converted[i].frame.frame;
    EXPECT_EQ(converted[i].frame.time_ns - converted[0].frame.time_ns,
              original[i].frame.time_ns - original[0].frame.time_ns)
        << i;
    EXPECT_EQ(converted[i].interface_name, "can0");
    if (a.is_error()) {
      // ASC keeps only "ErrorFrame"; asc2log writes CAN_ERR_BUSERROR with 8 zero bytes.
      ++errors;
      EXPECT_EQ(b, Frame::make_error(CAN_ERR_BUSERROR, {})) << i;
      EXPECT_EQ(converted[i].direction, '\0');
    } else {
      remotes += a.is_remote();
      extended += a.extended;
      EXPECT_EQ(b, a) << i;
      EXPECT_EQ(converted[i].direction, 'R');  // log2asc wrote "Rx"
    }
  }
  EXPECT_EQ(errors, 3);    // lines 48, 63, 76 of agv-short.log
  EXPECT_EQ(remotes, 4);   // 120#R8, 7E0#R, 1FFFFFFF#R, 18FF0000#R3
  EXPECT_EQ(extended, 5);  // 18DA01F1, 18DAF101, 1FFFFFFF, 00000000, 18FF0000
  CandumpWriteOptions asc2log_style;
  asc2log_style.seconds_width = 0;  // asc2log prints "(%lu.%06lu)"
  EXPECT_EQ(write_all(converted, temp_path("ours.log"), asc2log_style, true), slurp(out));
}

// log2asc (can-utils) parses what our writer wrote: every frame must come out in the ASC
// with our identifier, format, length and bytes, at our time relative to the first frame.
TEST(CandumpCrossCheck, Log2ascUnderstandsOurWriter) {
  std::vector<Record> records;
  std::mt19937_64 rng(2026);
  TimeNs t = 1765623600000000000LL;
  for (int i = 0; i < 300; ++i) {
    t += 1000 * static_cast<TimeNs>(500 + rng() % 1500);  // whole microseconds
    std::array<std::uint8_t, 8> bytes{};
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    const auto len = static_cast<std::uint8_t>(rng() % 9);
    Frame f;
    switch (i % 4) {
      case 0: f = Frame::make_data(static_cast<std::uint32_t>(rng() % 0x800), std::span(bytes.data(), len)); break;
      case 1: f = Frame::make_data(static_cast<std::uint32_t>(rng() & kMaxExtendedId), std::span(bytes.data(), len), true); break;
      case 2: f = Frame::make_remote(static_cast<std::uint32_t>(rng() % 0x800), len); break;
      default: f = Frame::make_remote(static_cast<std::uint32_t>(rng() & kMaxExtendedId), len, true); break;
    }
    records.push_back({{t, f}, "can0", 0, 0});
  }
  const std::string log = temp_path("ours.log");
  write_all(records, log);
  const std::string asc = temp_path("ours.asc");
  run("log2asc -I '" + log + "' -O '" + asc + "' can0");
  std::ifstream in(asc);
  std::string line;
  std::size_t i = 0;
  while (std::getline(in, line)) {
    // "   0.001041 1  18DA01F1x       Rx   d 8 03 22 F1 90 00 00 00 00" / "... Rx   r 5"
    std::istringstream s(line);
    std::string time, channel, id, dir, type;
    if (!(s >> time >> channel >> id >> dir >> type) || dir != "Rx") continue;
    ASSERT_LT(i, records.size());
    const Frame& f = records[i].frame.frame;
    const TimeNs rel_us = (records[i].frame.time_ns - records[0].frame.time_ns) / 1000;
    char expected_time[32];
    std::snprintf(expected_time, sizeof expected_time, "%lld.%06lld",
                  static_cast<long long>(rel_us / 1000000), static_cast<long long>(rel_us % 1000000));
    EXPECT_EQ(time, expected_time) << i;
    const bool ext = !id.empty() && id.back() == 'x';
    if (ext) id.pop_back();
    EXPECT_EQ(ext, f.extended) << i;
    EXPECT_EQ(std::stoul(id, nullptr, 16), f.id) << i;
    EXPECT_EQ(type, f.is_remote() ? "r" : "d") << i;
    unsigned dlc = 0;
    s >> std::hex >> dlc;
    EXPECT_EQ(dlc, f.dlc) << i;
    for (std::uint8_t k = 0; k < (f.is_remote() ? 0 : f.dlc); ++k) {
      unsigned byte = 0;
      s >> std::hex >> byte;
      EXPECT_EQ(byte, f.data[k]) << i << " byte " << int(k);
    }
    ++i;
  }
  EXPECT_EQ(i, records.size());
}

TEST(CandumpReader, ReadsCanFdLines) {
  CandumpReader reader(kTraces + "fd-mixed.log");
  std::vector<TimedFrame> frames;
  TimedFrame tf;
  while (reader.next(tf)) frames.push_back(tf);
  ASSERT_EQ(frames.size(), 4U);  // line 4 is CAN FD: 123##1DEADBEEF
  EXPECT_EQ(frames[2].frame, Frame::make_fd(0x123, std::array<std::uint8_t, 4>{0xDE, 0xAD, 0xBE, 0xEF}, false, true));
  EXPECT_EQ(frames[2].time_ns, 1765623600002210000);
  EXPECT_FALSE(frames[3].frame.is_fd());
  EXPECT_EQ(reader.skipped_fd_lines(), 0U);
}

TEST(CandumpReader, CanFdLinesRoundTrip) {
  std::mt19937_64 rng(20261218);
  std::string text;
  std::vector<Frame> sent;
  for (int i = 0; i < 500; ++i) {
    std::array<std::uint8_t, 64> d{};
    for (auto& b : d) b = static_cast<std::uint8_t>(rng());
    const auto dlc = static_cast<std::uint8_t>(rng() % 16);
    const bool ext = (rng() & 1) != 0;
    const Frame f = Frame::make_fd(static_cast<std::uint32_t>(rng()) & (ext ? kMaxExtendedId : kMaxStandardId),
                                   std::span<const std::uint8_t>(d.data(), fd_dlc_to_length(dlc)), ext,
                                   (rng() & 1) != 0, (rng() & 1) != 0);
    sent.push_back(f);
    text += format_candump_line(TimedFrame{1'000'000'000LL * i, f}, "can0");
  }
  const std::string path = write_text("fd-roundtrip.log", text);
  const auto r = read_all(path, {});
  ASSERT_EQ(r.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) EXPECT_EQ(r[i].frame.frame, sent[i]) << i;
}

}  // namespace
}  // namespace hil::can
