// The bench trace line format (src/can/bench_trace.hpp, docs/bus.md): every event type
// formatted by hand here, read back, and bad input located by line and column.
#include "can/bench_trace.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <sstream>

#include <fmt/format.h>

namespace hil::can {
namespace {

std::string line_of(const BenchEvent& e) {
  std::string s;
  format_bench_event(e, s);
  return s;
}

TEST(BenchTrace, FormatsEveryEventTypeAsDocumented) {
  BenchFrameEvent f{506000, 2, 1, 1000, 10000, 65, 3, 1,
                    Frame::make_data(0x123, std::array<std::uint8_t, 2>{0x11, 0x22})};
  EXPECT_EQ(line_of(f), "frame 506000 2 1 1000 10000 65 3 1 123#1122");
  EXPECT_EQ(f.arbitration_latency_ns(), 9000);
  EXPECT_EQ(f.response_time_ns(), 505000);
  BenchErrorEvent e;
  e.end_ns = 280000;
  e.segment = 0;
  e.node = 0;
  e.buffer = 0;
  e.sof_ns = 0;
  e.flag_ns = 120000;
  e.kind = "bit";
  e.bit = 14;
  e.field = FrameField::ide;
  e.tec = 8;
  e.rec = 0;
  e.error_frame = Frame::make_error(0x288, {0, 0, 0x88, 0x05, 0, 0, 8, 0});
  EXPECT_EQ(line_of(e), "error 280000 0 0 0 0 120000 bit 14 ide 8 0 20000288#0000880500000800");
  BenchStateEvent s{3624000, 0, ControllerState::error_active, ControllerState::error_warning,
                    96, 0, Frame::make_error(0x204, {0, 0x08, 0, 0, 0, 0, 96, 0})};
  EXPECT_EQ(line_of(s), "state 3624000 0 error-active error-warning 96 0 20000204#0008000000006000");
  BenchDropEvent d{8000, 1, 0, 0, "aborted", Frame::make_remote(0x7FF, 4)};
  EXPECT_EQ(line_of(d), "drop 8000 1 0 0 aborted 7FF#R4");
  BenchOverflowEvent o{1184000, 3, 1, Frame::make_data(0x1ABCDEF0, {}, true)};
  EXPECT_EQ(line_of(o), "overflow 1184000 3 1 1ABCDEF0#");
}

// Each line is formatted in place (compiled formats into the line's own buffer): the widest
// numbers and payloads give the same text as the format read at run time, appended after
// what the text held before.
TEST(BenchTrace, TheWidestLinesAreTheRuntimeFormatsTextAfterWhatWasThere) {
  constexpr TimeNs kMax = std::numeric_limits<TimeNs>::max();
  constexpr TimeNs kMin = std::numeric_limits<TimeNs>::min();
  constexpr int kIntMin = std::numeric_limits<int>::min();
  const Frame wide = Frame::make_data(0x1FFFFFFF, std::array<std::uint8_t, 8>{0xFF, 0, 0xA5, 1, 2, 3, 4, 0x5A}, true);
  const std::string frame_text = "1FFFFFFF#FF00A5010203045A";
  std::string text = "earlier\n";
  format_bench_event(BenchOverflowEvent{kMin, kIntMin, kIntMin, wide}, text);
  EXPECT_EQ(text, fmt::format("earlier\noverflow {} {} {} {}", kMin, kIntMin, kIntMin, frame_text));
  text.clear();
  format_bench_event(BenchDropEvent{kMax, kIntMin, kIntMin, kMin, "one-shot-failed", wide}, text);
  EXPECT_EQ(text, fmt::format("drop {} {} {} {} one-shot-failed {}", kMax, kIntMin, kIntMin, kMin, frame_text));
  text.clear();
  format_bench_event(BenchStateEvent{kMin, kIntMin, ControllerState::bus_off, ControllerState::error_passive,
                                     kIntMin, kIntMin, wide}, text);
  EXPECT_EQ(text, fmt::format("state {} {} bus-off error-passive {} {} {}", kMin, kIntMin, kIntMin, kIntMin, frame_text));
  BenchErrorEvent e;
  e.end_ns = kMin;
  e.segment = kIntMin;
  e.node = kIntMin;
  e.buffer = kIntMin;
  e.sof_ns = kMax;
  e.flag_ns = kMin;
  e.kind = "stuff";
  e.bit = kIntMin;
  e.field = FrameField::intermission;
  e.tec = kIntMin;
  e.rec = kIntMin;
  e.error_frame = wide;
  text.clear();
  format_bench_event(e, text);
  EXPECT_EQ(text, fmt::format("error {} {} {} {} {} {} stuff {} intermission {} {} {}", kMin, kIntMin, kIntMin, kIntMin,
                              kMax, kMin, kIntMin, kIntMin, kIntMin, frame_text));
  text.clear();
  format_bench_event(BenchFrameEvent{kMin, kIntMin, kIntMin, kMin, kMin, kIntMin, kIntMin, kIntMin, wide}, text);
  EXPECT_EQ(text, fmt::format("frame {} {} {} {} {} {} {} {} {}", kMin, kIntMin, kIntMin, kMin, kMin, kIntMin, kIntMin,
                              kIntMin, frame_text));
}

TEST(BenchTrace, ReadsBackWhatItWrites) {
  std::vector<BenchEvent> events = {
      BenchFrameEvent{506000, 2, 1, 1000, 10000, 65, 3, 1, Frame::make_data(0x123, std::array<std::uint8_t, 1>{0xAB})},
      BenchStateEvent{9, 4, ControllerState::error_passive, ControllerState::bus_off, 256, 3,
                      Frame::make_error(0x240, {0, 0, 0, 0, 0, 0, 255, 3})},
      BenchDropEvent{10, 1, 2, 5, "one-shot-failed", Frame::make_remote(0x10)},
      BenchOverflowEvent{11, 0, 0, Frame::make_data(0x5, {})},
  };
  BenchErrorEvent e;
  e.end_ns = 12;
  e.segment = 3;
  e.node = 2;
  e.kind = "ack";
  e.bit = 39;
  e.field = FrameField::ack_slot;
  e.error_frame = Frame::make_error(0x2A8, {0, 0, 0x80, 0x19, 0, 0, 8, 0});
  events.push_back(e);
  std::string text = bench_trace_header(8000);
  for (const auto& ev : events) {
    format_bench_event(ev, text);
    text += '\n';
  }
  std::istringstream in(text);
  BenchTraceReader reader(in, "t.trace");
  for (const auto& ev : events) {
    const auto got = reader.next();
    ASSERT_TRUE(got.has_value());
    EXPECT_EQ(*got, ev);
  }
  EXPECT_FALSE(reader.next().has_value());
  EXPECT_EQ(reader.bit_ns(), 8000);
  EXPECT_EQ(event_time(events[0]), 506000);
  EXPECT_EQ(event_time(events[4]), 12);
}

void expect_error(const std::string& text, std::uint64_t line, std::uint64_t column,
                  const std::string& message_part) {
  std::istringstream in(text);
  BenchTraceReader reader(in, "bad.trace");
  try {
    while (reader.next()) {
    }
    FAIL() << "no error for: " << text;
  } catch (const TraceParseError& e) {
    EXPECT_EQ(e.file(), "bad.trace");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.column(), column) << e.what();
    EXPECT_NE(std::string(e.what()).find(message_part), std::string::npos) << e.what();
  }
}

TEST(BenchTrace, BadInputIsLocated) {
  // Column of a field = 1 + characters before it.
  expect_error("# hil-bench-trace 1 bit_ns=8000\nframe 1 2 3 4 5 6 7 8 100#\nfram 1\n", 3, 1,
               "unknown event type 'fram'");
  expect_error("frame 1 2 x 4 5 6 7 8 100#\n", 1, 11, "expected buffer (an integer), found 'x'");
  expect_error("frame 1 2 3 4 5 6 7 8\n", 1, 22, "expected frame, found end of line");
  expect_error("frame 1 2 3 4 5 6 7 8 100# extra\n", 1, 28, "unexpected field");
  expect_error("state 1 2 error-active sleeping 0 0 20000004#0000000000000000\n", 1, 24,
               "unknown controller state 'sleeping'");
  expect_error("overflow 1 2 0 1G0#\n", 1, 17, "bad frame");
  expect_error("# hil-bench-trace 2 bit_ns=8000\n", 1, 19, "unsupported bench trace version");
}

}  // namespace
}  // namespace hil::can
