#include "analyzer/parallel.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <unistd.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "analyzer/inputs.hpp"
#include "can/candump.hpp"
#include "can/error_frame.hpp"

namespace hil::analyzer {
namespace {

namespace fs = std::filesystem;

// The cycle times a DBC would give (release jitter, missed and late are merged too).
void cycles(const std::string&, MetricsEngine& e) {
  e.set_cycle_time(0x101, false, 10'000'000);
  e.set_cycle_time(0x120, false, 20'000'000);
}

std::unique_ptr<BusSet> make_set() {
  return std::make_unique<BusSet>(MetricsConfig{}, parse_bitrates({"can1=500000"}), std::vector<std::string>{}, cycles);
}

// report.json of a set, as cananalyze writes it (one pass and -j N must give the same text).
std::string report_of(BusSet& set, const std::string& input) {
  const std::vector<std::string> names = set.names();
  const std::vector<Metrics> metrics = set.finish();
  std::vector<BusReport> reports;
  for (std::size_t i = 0; i < names.size(); ++i) {
    BusReport b;
    b.name = names[i];
    b.context.inputs = {input};
    b.context.metrics = &metrics[i];
    reports.push_back(std::move(b));
  }
  return buses_report_json(reports).dump(1);
}

std::string one_pass(const std::string& path) {
  std::unique_ptr<BusSet> set = make_set();
  std::unique_ptr<FrameSource> source = open_trace(path);
  Record r;
  while (source->next(r)) set->add(source->bus(), r);
  return report_of(*set, path);
}

std::string parallel(const std::string& path, int jobs, int* chunks = nullptr) {
  ParallelResult p = analyse_candump_parallel(path, jobs, make_set);
  if (chunks) *chunks = p.chunks;
  if (!p.set) return "refused: " + p.why_not;
  return report_of(*p.set, path);
}

fs::path temp_log(const std::string& name) {
  return fs::temp_directory_path() / ("agv_test_parallel_" + std::to_string(::getpid()) + "_" + name + ".log");
}

// Seeded traffic on two buses: 0x101 and 0x120 every 10 and 20 ms (released up to 0.3 ms
// late, some instances missed), between them bursts of back-to-back frames and idle gaps
// (estimated latencies depend on the busy run a chunk's first frames belong to):
// classical, remote, extended and CAN FD frames, protocol error frames.
fs::path write_traffic(const std::string& name, std::uint64_t seed, int frames) {
  const fs::path path = temp_log(name);
  std::mt19937_64 rng(seed);
  can::CandumpWriter w(path.string(), can::CandumpWriteOptions{9, 10, 0});
  const TimeNs t0 = 1'765'623'600'000'000'000;
  std::uint8_t bytes[64];
  int written = 0;
  for (std::int64_t slot = 0; written < frames; ++slot) {  // 10 ms slots
    const TimeNs base = t0 + slot * 10'000'000;
    std::vector<std::pair<TimeNs, can::Frame>> out;
    for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(rng());
    if (rng() % 50 != 0)
      out.emplace_back(base + static_cast<TimeNs>(rng() % 300'000) + 1'000'000,
                       can::Frame::make_data(0x101, std::span<const std::uint8_t>(bytes, 8)));
    if (slot % 2 == 0 && rng() % 50 != 0)
      out.emplace_back(base + static_cast<TimeNs>(rng() % 300'000) + 3'000'000,
                       can::Frame::make_data(0x120, std::span<const std::uint8_t>(bytes + 8, rng() % 9)));
    TimeNs t = base + 5'000'000;
    const int burst = static_cast<int>(rng() % 4);
    for (int k = 0; k < burst; ++k) {
      t += 1'000'000 + static_cast<TimeNs>(rng() % 30'000);
      const int kind = static_cast<int>(rng() % 100);
      if (kind < 5) {
        can::ErrorInfo info;
        info.error_class = CAN_ERR_PROT | CAN_ERR_BUSERROR;
        info.protocol_type = CAN_ERR_PROT_STUFF;
        out.emplace_back(t, info.to_frame());
      } else if (kind < 15) {
        out.emplace_back(t, can::Frame::make_remote(0x7E0, static_cast<std::uint8_t>(rng() % 9)));
      } else if (kind < 40) {
        out.emplace_back(t, can::Frame::make_data(0x18DA01F1, std::span<const std::uint8_t>(bytes, rng() % 9), true));
      } else if (kind < 60) {
        out.emplace_back(t, can::Frame::make_fd(0x230, std::span<const std::uint8_t>(bytes, 12), false, true));
      } else {
        out.emplace_back(t, can::Frame::make_data(0x7E0, std::span<const std::uint8_t>(bytes, rng() % 9)));
      }
    }
    for (const auto& [time, frame] : out) {
      can::TimedFrame f;
      f.time_ns = time;
      f.frame = frame;
      w.write(f, written % 3 == 0 ? "can1" : "can0");
      ++written;
    }
  }
  w.commit();
  return path;
}

TEST(Parallel, ChunksMergeIntoTheReportOfOnePassOnTheFixtures) {
  for (const char* name : {"agv-short.log", "agv-can0-can10.log", "agv-mixed.log", "fd-mixed.log"}) {
    const std::string path = std::string(AGV_FIXTURES_DIR) + "/traces/" + name;
    int chunks = 0;
    EXPECT_EQ(parallel(path, 2, &chunks), one_pass(path)) << name;
    EXPECT_EQ(chunks, 2) << name;
  }
}

TEST(Parallel, ChunksMergeIntoTheReportOfOnePassOnSeededTraffic) {
  const fs::path path = write_traffic("traffic", 7, 30'000);
  const std::string expected = one_pass(path.string());
  for (int jobs : {2, 3, 8}) {
    int chunks = 0;
    EXPECT_EQ(parallel(path.string(), jobs, &chunks), expected) << jobs << " jobs";
    EXPECT_EQ(chunks, jobs);
  }
  fs::remove(path);
}

// More chunks than threads, taken by whichever thread is free: still the report of one
// pass, whatever order the chunks were read in.
TEST(Parallel, MoreChunksThanThreadsMergeIntoTheReportOfOnePass) {
  const fs::path path = write_traffic("many_chunks", 11, 30'000);
  const std::string expected = one_pass(path.string());
  ParallelOptions options;
  options.min_chunk_bytes = 1;
  for (int jobs : {2, 3}) {
    ParallelResult p = analyse_candump_parallel(path.string(), jobs, make_set, options);
    ASSERT_TRUE(p.set) << p.why_not;
    EXPECT_EQ(p.chunks, 4 * jobs);
    EXPECT_EQ(report_of(*p.set, path.string()), expected) << jobs << " jobs";
  }
  // The default keeps chunks of at least 4 MiB: this 1 MB file is one chunk per thread.
  int chunks = 0;
  EXPECT_EQ(parallel(path.string(), 2, &chunks), expected);
  EXPECT_EQ(chunks, 2);
  fs::remove(path);
}

// Chunks are merged while the other threads still read theirs, in file order whatever
// order they finish in: many small chunks, several times, the report of one pass each time.
TEST(Parallel, ChunksMergedWhileOthersAreReadGiveTheReportOfOnePass) {
  const fs::path path = write_traffic("merged_early", 13, 30'000);
  const std::string expected = one_pass(path.string());
  ParallelOptions options;
  options.min_chunk_bytes = 1;
  options.chunks_per_job = 16;
  for (int round = 0; round < 3; ++round) {
    for (int jobs : {2, 3}) {
      ParallelResult p = analyse_candump_parallel(path.string(), jobs, make_set, options);
      ASSERT_TRUE(p.set) << p.why_not;
      EXPECT_EQ(p.chunks, 16 * jobs);
      EXPECT_EQ(report_of(*p.set, path.string()), expected) << jobs << " jobs, round " << round;
    }
  }
  fs::remove(path);
}

// Where one pass would see what a chunk cannot (a record earlier than the chunk before
// it), the merge is refused and cananalyze reads the file in one pass.
TEST(Parallel, ARecordEarlierThanTheChunkBeforeIsRefused) {
  const fs::path path = temp_log("backwards");
  {
    can::CandumpWriter w(path.string());
    const std::uint8_t b[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    for (int i = 0; i < 200; ++i) {
      can::TimedFrame f;
      f.time_ns = (i < 100 ? 10'000'000'000 : 1'000'000'000) + i * 2'000'000;  // second half earlier
      f.frame = can::Frame::make_data(0x101, b);
      w.write(f, "can0");
    }
    w.commit();
  }
  EXPECT_EQ(parallel(path.string(), 2), "refused: the chunks do not merge exactly");
  fs::remove(path);
}

TEST(Parallel, InOrderRecordsOfTheSameShapeMerge) {
  const fs::path path = temp_log("forwards");
  {
    can::CandumpWriter w(path.string());
    const std::uint8_t b[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    for (int i = 0; i < 200; ++i) {
      can::TimedFrame f;
      f.time_ns = 1'000'000'000 + TimeNs{i} * 10'000'000 + (i % 7) * 1000;
      f.frame = can::Frame::make_data(0x101, b);
      w.write(f, "can0");
    }
    w.commit();
  }
  EXPECT_EQ(parallel(path.string(), 2), one_pass(path.string()));
  fs::remove(path);
}

// A node bus-off at the cut: the chunk after it cannot know the node's state.
TEST(Parallel, ANodeNotErrorActiveAtTheCutIsRefused) {
  const fs::path path = temp_log("busoff");
  {
    can::CandumpWriter w(path.string());
    const std::uint8_t b[8] = {};
    for (int i = 0; i < 200; ++i) {
      can::TimedFrame f;
      f.time_ns = 1'000'000'000 + i * 2'000'000;
      if (i == 90) {
        can::ErrorInfo info;
        info.error_class = CAN_ERR_BUSOFF;
        f.frame = info.to_frame();
      } else {
        f.frame = can::Frame::make_data(0x101, b);
      }
      w.write(f, "can0");
    }
    w.commit();
  }
  EXPECT_EQ(parallel(path.string(), 2), "refused: the chunks do not merge exactly");
  fs::remove(path);
}

TEST(Parallel, OtherFormatsAndSmallFilesAreReadInOnePass) {
  EXPECT_EQ(parallel(std::string(AGV_FIXTURES_DIR) + "/traces/agv-short.asc", 2), "refused: not a candump log");
  EXPECT_EQ(parallel(std::string(AGV_FIXTURES_DIR) + "/traces/agv-short.log", 1), "refused: one job");
}

}  // namespace
}  // namespace hil::analyzer
