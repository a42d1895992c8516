// What report.html shows of a run beyond its figures (campaign/run/evidence.hpp): signals
// decoded from the trace, the excerpt around a moment, the moment of a verdict.
#include "bench/campaign/run/evidence.hpp"

#include <gtest/gtest.h>

namespace hil::bench::run {
namespace {

constexpr TimeNs kMs = 1'000'000;

const Catalogue& agv() {
  static const Catalogue c(AGV_FIXTURES_DIR "/agv.dbc");
  return c;
}

// TASK every 100 ms for 3 s: Task 1 until 1.5 s, then 2; BATTERY_STATUS every 500 ms.
std::vector<can::TimedFrame> trace() {
  std::vector<can::TimedFrame> frames;
  for (TimeNs t = 100 * kMs; t <= 3000 * kMs; t += 100 * kMs) {
    frames.push_back({t, agv().encode("TASK", {{"Task", t < 1500 * kMs ? 1.0 : 2.0}, {"IssuingNode", 1}})});
    if (t % (500 * kMs) == 0)
      frames.push_back({t + kMs, agv().encode("BATTERY_STATUS", {{"NoLoadVoltage", 25.0 - static_cast<double>(t) / 1e10}})});
  }
  return frames;
}

TEST(Evidence, SignalsKeepHeldValuesOnlyWhereTheyChange) {
  const auto s = decode_signals(agv(), {{"TASK", "Task", 0, 0}, {"BATTERY_STATUS", "NoLoadVoltage", 0, 0}}, trace());
  ASSERT_EQ(s.size(), 2U);
  EXPECT_EQ(s[0].name(), "TASK.Task");
  EXPECT_TRUE(s[0].step);
  // 30 frames, two values: the first and last of each run, and the end.
  ASSERT_EQ(s[0].points.size(), 4U);
  EXPECT_DOUBLE_EQ(s[0].points[0].first, 0.1);
  EXPECT_DOUBLE_EQ(s[0].points[1].first, 1.4);
  EXPECT_DOUBLE_EQ(s[0].points[2].first, 1.5);
  EXPECT_EQ(s[0].points[2].second, 2);
  EXPECT_DOUBLE_EQ(s[0].points.back().first, 3.001);  // held to the end of the trace
  EXPECT_EQ(s[1].unit, "V");
  EXPECT_FALSE(s[1].step);
  EXPECT_EQ(s[1].points.size(), 6U);  // every change is kept
  EXPECT_NEAR(s[1].points[0].second, 24.95, 1e-3);
  // The battery's sender goes quiet at 3 s, the task goes on to 5 s: the task holds to
  // 5 s, the voltage ends with its last frame.
  auto longer = trace();
  longer.push_back({5000 * kMs, agv().encode("TASK", {{"Task", 2.0}, {"IssuingNode", 1}})});
  const auto l = decode_signals(agv(), {{"TASK", "Task", 0, 0}, {"BATTERY_STATUS", "NoLoadVoltage", 0, 0}}, longer);
  EXPECT_DOUBLE_EQ(l[0].points.back().first, 5.0);
  EXPECT_DOUBLE_EQ(l[1].points.back().first, 3.001);
}

TEST(Evidence, ExcerptHoldsTheFramesAroundTheMomentDecoded) {
  const auto lines = trace_excerpt(agv(), trace(), 1500 * kMs, 500 * kMs);
  // TASK at 1.0 .. 2.0 s (11) and BATTERY_STATUS at 1.001 s and 1.501 s.
  ASSERT_EQ(lines.size(), 13U);
  EXPECT_NE(lines.front().find("1.000000 s  0x020  TASK"), std::string::npos) << lines.front();
  EXPECT_NE(lines.front().find("Task=1"), std::string::npos) << lines.front();
  EXPECT_NE(lines.back().find("2.000000 s"), std::string::npos) << lines.back();
  EXPECT_NE(lines[1].find("BATTERY_STATUS"), std::string::npos) << lines[1];
  EXPECT_NE(lines[1].find(" V"), std::string::npos) << lines[1];
  // Bounded: the nearest frames, and a line for the rest.
  const auto few = trace_excerpt(agv(), trace(), 1500 * kMs, 500 * kMs, 4);
  ASSERT_EQ(few.size(), 5U);
  EXPECT_NE(few.back().find("9 more frames"), std::string::npos) << few.back();
  EXPECT_TRUE(trace_excerpt(agv(), trace(), 60'000 * kMs, 500 * kMs).empty());
}

TEST(Evidence, TheMomentOfAVerdict) {
  Scenario sc;
  ScenarioResult s;
  s.sim_s = 20;
  MessageFigures slow;
  slow.name = "TASK";
  slow.count = 10;
  slow.cycle_ms = 100;
  slow.period_max_ms = 350;
  slow.longest_gap_at_s = 7.5;
  MessageFigures fine = slow;
  fine.name = "WHEEL1_STATUS";
  fine.cycle_ms = 10;
  fine.period_max_ms = 11;
  fine.longest_gap_at_s = 2.0;
  s.messages = {fine, slow};
  CriterionResult timing{"cycle_time", Verdict::fail, 0, 0, "", "", 0, -1, {}, {"WHEEL1_STATUS", "TASK"}};
  CriterionResult goal{"goal_reached", Verdict::fail, 0, 0, "", "", 0, -1, {}};
  EXPECT_DOUBLE_EQ(evidence_moment(sc, s, timing), 7.5);  // the worst period against its cycle
  // Only the messages the verdict names: TASK's longer gap is not this verdict's.
  timing.messages = {"WHEEL1_STATUS"};
  EXPECT_DOUBLE_EQ(evidence_moment(sc, s, timing), 2.0);
  EXPECT_DOUBLE_EQ(evidence_moment(sc, s, goal), 20);     // no fault: the end of the run
  Fault late, early;
  late.at_ns = 9000 * kMs;
  early.at_ns = 3000 * kMs;
  sc.faults = {late, early};
  EXPECT_DOUBLE_EQ(evidence_moment(sc, s, goal), 3);      // the first fault
}

TEST(Evidence, PeriodsOverTimeKeepTheShortestAndLongestOfEachBucket) {
  // TASK every 10 ms for 1 s, the frame of 0.55 s sent at 0.575 s and those of 0.56 and
  // 0.57 s not at all: a period of 35 ms, then one of 5 ms.
  std::vector<can::TimedFrame> frames;
  for (TimeNs t = 0; t <= 1000 * kMs; t += 10 * kMs) {
    const TimeNs at = t == 550 * kMs ? t + 25 * kMs : t;
    if (t == 560 * kMs || t == 570 * kMs) continue;  // the late frame stands for them
    frames.push_back({at, agv().encode("TASK", {{"Task", 1.0}, {"IssuingNode", 1}})});
  }
  frames.push_back({555 * kMs, can::Frame::make_data(0x7FF, std::vector<std::uint8_t>{1})});  // another id
  const can::Message& task = *agv().db().find(std::string_view("TASK"));
  const auto p = period_series(task, frames, 100 * kMs);
  // 10 buckets of 100 ms; bucket 5 holds the 35 ms and 5 ms periods, the others 10 ms only.
  ASSERT_FALSE(p.empty());
  double longest = 0, shortest = 1e9;
  for (std::size_t i = 0; i < p.size(); ++i) {
    longest = std::max(longest, p[i].second);
    shortest = std::min(shortest, p[i].second);
    if (i > 0) {
      EXPECT_LE(p[i - 1].first, p[i].first) << "in time order";
    }
  }
  EXPECT_DOUBLE_EQ(longest, 35);
  EXPECT_DOUBLE_EQ(shortest, 5);
  EXPECT_LE(p.size(), 2U * 11U);
  bool at_575 = false;
  for (const auto& [t, v] : p) at_575 = at_575 || (v == 35 && std::abs(t - 0.575) < 1e-9);
  EXPECT_TRUE(at_575) << "the long period ends with the late frame at 0.575 s";
}

}  // namespace
}  // namespace hil::bench::run
