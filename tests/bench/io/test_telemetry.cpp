#include "bench/io/telemetry.hpp"

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "agvlcm/agv_laser_scan_t.hpp"
#include "agvlcm/agv_pose_t.hpp"
#include "agvlcm/agv_verdict_t.hpp"

namespace {

namespace fs = std::filesystem;
using hil::bench::TelemetryLog;

fs::path temp_path(const std::string& name) {
  return fs::temp_directory_path() / ("agv_test_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Telemetry, LogReadBackWithLcmApi) {
  const fs::path path = temp_path("telemetry.lcmlog");
  {
    TelemetryLog log(path.string());
    agvlcm::agv_pose_t pose{};
    pose.utime = 1500000;
    pose.x_m = 2.5;
    pose.y_m = -1.25;
    pose.yaw_rad = 0.5;
    log.write("AGV_POSE", 1'500'000'000, pose);
    agvlcm::agv_laser_scan_t scan{};
    scan.utime = 1600000;
    scan.count = 3;
    scan.ranges_m = {1.0F, 2.0F, -1.0F};
    log.write("AGV_LASER", 1'600'000'000, scan);
    agvlcm::agv_verdict_t v{};
    v.scenario = "nominal";
    v.criterion = "goal_reached";
    v.passed = true;
    v.measured = 0.12;
    v.limit = 0.3;
    v.unit = "m";
    log.write("AGV_VERDICT", 2'000'000'000, v);
    EXPECT_FALSE(fs::exists(path)) << "log visible before commit";
    log.commit();
  }
  ASSERT_TRUE(fs::exists(path));
  lcm::LogFile in(path.string(), "r");
  ASSERT_TRUE(in.good());
  const lcm::LogEvent* ev = in.readNextEvent();
  ASSERT_NE(ev, nullptr);
  EXPECT_EQ(ev->channel, "AGV_POSE");
  EXPECT_EQ(ev->timestamp, 1'500'000);  // ns -> us
  agvlcm::agv_pose_t pose;
  ASSERT_EQ(pose.decode(ev->data, 0, ev->datalen), ev->datalen);
  EXPECT_DOUBLE_EQ(pose.x_m, 2.5);
  EXPECT_DOUBLE_EQ(pose.y_m, -1.25);
  ev = in.readNextEvent();
  ASSERT_NE(ev, nullptr);
  agvlcm::agv_laser_scan_t scan;
  ASSERT_GT(scan.decode(ev->data, 0, ev->datalen), 0);
  ASSERT_EQ(scan.count, 3);
  EXPECT_FLOAT_EQ(scan.ranges_m[2], -1.0F);
  ev = in.readNextEvent();
  ASSERT_NE(ev, nullptr);
  agvlcm::agv_verdict_t v;
  ASSERT_GT(v.decode(ev->data, 0, ev->datalen), 0);
  EXPECT_EQ(v.criterion, "goal_reached");
  EXPECT_TRUE(v.passed);
  EXPECT_EQ(in.readNextEvent(), nullptr);
  fs::remove(path);
}

TEST(Telemetry, UncommittedLogLeavesNothing) {
  const fs::path path = temp_path("dropped.lcmlog");
  {
    TelemetryLog log(path.string());
    agvlcm::agv_pose_t pose{};
    log.write("AGV_POSE", 0, pose);
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

struct LoggedEvent {
  std::int64_t timestamp_us;
  std::string channel, data;
};

// lcm_log writes LCM's log format byte for byte as lcm::LogFile does, and reads back what
// lcm::LogFile wrote: event numbers, times, channels and data.
TEST(Telemetry, LcmLogEventsAreLcmsOwnBytesAndReadBack) {
  const std::vector<LoggedEvent> logged{{0, "AGV_POSE", std::string("\x01\x02\x00\xff", 4)},
                                        {1'500'000, "AGV_LASER/nominal", std::string(700, 'x')},
                                        {-3, "C", ""},
                                        {(std::int64_t{1} << 40) + 5, "AGV_VERDICT", "passed"}};
  const fs::path path = temp_path("lcm_own.lcmlog");
  {
    lcm::LogFile out(path.string(), "w");
    ASSERT_TRUE(out.good());
    for (const auto& e : logged) {
      lcm::LogEvent ev{};
      ev.timestamp = e.timestamp_us;
      ev.channel = e.channel;
      ev.datalen = static_cast<int32_t>(e.data.size());
      ev.data = const_cast<char*>(e.data.data());
      ASSERT_EQ(out.writeEvent(&ev), 0);
    }
  }
  std::string ours;
  std::int64_t n = 0;
  for (const auto& e : logged) {
    const std::size_t slash = e.channel.find('/');
    const std::string_view channel = std::string_view(e.channel).substr(0, slash);
    const std::string_view suffix = slash == std::string::npos ? std::string_view() : std::string_view(e.channel).substr(slash);
    hil::bench::lcm_log::append_event(ours, n++, e.timestamp_us, channel, suffix, e.data);
  }
  EXPECT_EQ(ours, file_bytes(path));

  hil::bench::lcm_log::Reader in(path.string());
  hil::bench::lcm_log::Event ev;
  for (std::size_t k = 0; k < logged.size(); ++k) {
    ASSERT_TRUE(in.next(ev)) << k;
    EXPECT_EQ(ev.eventnum, static_cast<std::int64_t>(k));
    EXPECT_EQ(ev.timestamp_us, logged[k].timestamp_us);
    EXPECT_EQ(ev.channel, logged[k].channel);
    EXPECT_EQ(ev.data, logged[k].data);
  }
  EXPECT_FALSE(in.next(ev));
  fs::remove(path);
}

// A log that does not hold whole events is an error with the file and the byte where the
// event starts, never a shorter log.
TEST(Telemetry, LcmLogReaderRefusesAnEventThatIsNotWhole) {
  std::string whole;
  hil::bench::lcm_log::append_event(whole, 0, 10, "AGV_POSE", "", "abcdef");
  const std::size_t second = whole.size();
  hil::bench::lcm_log::append_event(whole, 1, 20, "AGV_POSE", "", "ghijkl");
  const fs::path path = temp_path("lcm_bad.lcmlog");
  const auto error_of = [&](const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
    hil::bench::lcm_log::Reader in(path.string());
    hil::bench::lcm_log::Event ev;
    try {
      while (in.next(ev)) {
      }
    } catch (const std::system_error& e) {
      EXPECT_EQ(e.code().value(), EBADMSG);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string at_second = path.string() + ": byte " + std::to_string(second) + ": not a whole LCM log event";
  EXPECT_EQ(error_of(whole.substr(0, whole.size() - 1)).rfind(at_second + " (the file ends in its channel or data)", 0), 0U);
  EXPECT_EQ(error_of(whole.substr(0, second + 5)).rfind(at_second + " (the file ends in its header)", 0), 0U);
  std::string no_sync = whole;
  no_sync[second] = 'X';
  EXPECT_EQ(error_of(no_sync).rfind(at_second + " (no sync word)", 0), 0U);
  std::string long_channel = whole;
  long_channel[second + 22] = 0x10;  // 4 KiB: more than LCM's 999
  EXPECT_EQ(error_of(long_channel).rfind(at_second + " (channel length)", 0), 0U);
  EXPECT_EQ(error_of(whole), "no error");
  fs::remove(path);
}

TEST(Telemetry, UnwritableDirectoryIsAnError) {
  EXPECT_THROW(TelemetryLog("/nonexistent-dir/x.lcmlog"), std::runtime_error);
}

}  // namespace
