// DBC signals over time (analyzer/signals.hpp): names resolved with the nearest name, the
// AGV's defaults only where the DBC has them, a recorder bounded in memory that keeps
// every excursion, and chunks that merge into the recorder of one pass.
#include "analyzer/signals.hpp"

#include <random>

#include <gtest/gtest.h>

namespace hil::analyzer {
namespace {

const can::Database& agv_dbc() {
  static const can::Database db = can::load_dbc(AGV_FIXTURES_DIR "/agv.dbc");
  return db;
}

// TASK (0x020): Task in bits 0..3.
Record task_frame(TimeNs t, std::uint8_t task) {
  Record r;
  r.frame.time_ns = t;
  const std::uint8_t data[8] = {task, 0, 0, 0, 0, 0, 0, 0};
  r.frame.frame = can::Frame::make_data(0x020, data);
  return r;
}

TEST(Signals, NamesAreMessageDotSignal) {
  ASSERT_TRUE(parse_signal_name("TASK.Task"));
  EXPECT_EQ(parse_signal_name("TASK.Task")->message, "TASK");
  EXPECT_EQ(parse_signal_name("TASK.Task")->signal, "Task");
  EXPECT_FALSE(parse_signal_name("TASK"));
  EXPECT_FALSE(parse_signal_name(".Task"));
  EXPECT_FALSE(parse_signal_name("TASK."));
  EXPECT_FALSE(parse_signal_name("A.B.C"));
}

TEST(Signals, AnUnknownNameIsNamedWithTheNearestOne) {
  EXPECT_EQ(signal_name_problem(agv_dbc(), {"TASK", "Task"}), "");
  EXPECT_EQ(signal_name_problem(agv_dbc(), {"WHEEL1_STATS", "EncoderPulseRate"}),
            "unknown message 'WHEEL1_STATS' (did you mean WHEEL1_STATUS?)");
  EXPECT_EQ(signal_name_problem(agv_dbc(), {"TASK", "Tsk"}), "message TASK has no signal 'Tsk' (did you mean Task?)");
  EXPECT_EQ(signal_name_problem(agv_dbc(), {"NOPE", "Task"}), "unknown message 'NOPE'");
}

TEST(Signals, TheDefaultsAreThoseTheDbcHolds) {
  EXPECT_EQ(default_plot_signals(agv_dbc()).size(), std::size(kDefaultPlotSignals));
  const can::Database other = can::parse_dbc(
      "VERSION \"\"\nBU_: A\nBO_ 256 M: 8 A\n SG_ S : 0|8@1+ (1,0) [0|255] \"\" A\n", "other.dbc");
  EXPECT_TRUE(default_plot_signals(other).empty());
  const can::Database some = can::parse_dbc(
      "VERSION \"\"\nBU_: A\nBO_ 32 TASK: 8 A\n SG_ Task : 0|4@1+ (1,0) [0|15] \"\" A\n", "some.dbc");
  ASSERT_EQ(default_plot_signals(some).size(), 1U);
  EXPECT_EQ(default_plot_signals(some)[0].text(), "TASK.Task");
}

TEST(Signals, TheRecorderIsBoundedAndKeepsEveryExcursion) {
  SignalRecorder rec(agv_dbc(), {{"TASK", "Task"}}, 16);
  // 10000 frames 1 ms apart at task 1, one at task 7 in the middle.
  for (int i = 0; i < 10000; ++i) rec.add(task_frame(i * 1'000'000LL, i == 5000 ? 7 : 1));
  const auto series = rec.series(0);
  ASSERT_EQ(series.size(), 1U);
  EXPECT_TRUE(series[0].step);
  EXPECT_LE(series[0].points.size(), 16U * 4U);
  bool seen = false;
  for (const auto& [t, v] : series[0].points)
    if (v == 7) seen = t == 5.0;
  EXPECT_TRUE(seen) << "the one frame at task 7 (at 5 s) is kept";
  EXPECT_EQ(series[0].points.front(), (std::pair<double, double>{0.0, 1.0}));
  EXPECT_EQ(series[0].points.back(), (std::pair<double, double>{9.999, 1.0}));
  // Frames of other messages are not decoded as the signal.
  SignalRecorder none(agv_dbc(), {{"TASK", "Task"}});
  Record other = task_frame(0, 3);
  other.frame.frame.id = 0x021;
  none.add(other);
  EXPECT_TRUE(none.series(0)[0].points.empty());
}

TEST(Signals, ChunksMergeIntoTheRecorderOfOnePass) {
  std::mt19937_64 rng(20261215);
  std::vector<Record> records;
  TimeNs t = 0;
  for (int i = 0; i < 20000; ++i) {
    t += 200'000 + static_cast<TimeNs>(rng() % 3'000'000);
    records.push_back(task_frame(t, static_cast<std::uint8_t>(rng() % 16)));
  }
  SignalRecorder one(agv_dbc(), {{"TASK", "Task"}}, 64);
  for (const Record& r : records) one.add(r);
  for (const std::size_t cut : {std::size_t{1}, std::size_t{777}, std::size_t{10000}, std::size_t{19999}}) {
    SignalRecorder a(agv_dbc(), {{"TASK", "Task"}}, 64), b(agv_dbc(), {{"TASK", "Task"}}, 64);
    for (std::size_t i = 0; i < records.size(); ++i) (i < cut ? a : b).add(records[i]);
    a.merge(b);
    EXPECT_EQ(a.bucket_ns(), one.bucket_ns()) << "cut at " << cut;
    EXPECT_EQ(a.series(0)[0].points, one.series(0)[0].points) << "cut at " << cut;
  }
}

}  // namespace
}  // namespace hil::analyzer
