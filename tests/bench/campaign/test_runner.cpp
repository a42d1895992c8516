// End-to-end scenarios on the virtual bus with the Bullet plant and the emulated firmware.
#include "bench/campaign/runner.hpp"
#include "bench/campaign/criteria/criterion.hpp"
#include "bench/campaign/criteria/single_supervisor.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <map>
#include <thread>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <lcm/lcm-cpp.hpp>

#include "agvlcm/agv_pose_t.hpp"
#include "agvlcm/agv_verdict_t.hpp"
#include "analyzer/catalogue.hpp"
#include "analyzer/requirements.hpp"
#include "analyzer/rta.hpp"

namespace {

using namespace hil::bench;
namespace fs = std::filesystem;

const Catalogue& catalogue() {
  static const Catalogue c(AGV_FIXTURES_DIR "/agv.dbc");
  return c;
}

const CriterionResult* find(const ScenarioResult& r, const std::string& name) {
  for (const auto& c : r.criteria)
    if (c.name == name) return &c;
  return nullptr;
}

int index_of(const Campaign& c, const std::string& name) {
  for (std::size_t i = 0; i < c.scenarios.size(); ++i)
    if (c.scenarios[i].name == name) return static_cast<int>(i);
  throw std::runtime_error("no scenario " + name);
}

// Frames of identifier `id` (candump text, interface agv) with time >= t_s.
int count_frames(const std::string& candump, unsigned id, double t_s) {
  std::istringstream in(candump);
  std::string line;
  int n = 0;
  char want[8];
  std::snprintf(want, sizeof want, " %03X#", id);
  while (std::getline(in, line)) {
    if (line.find(want) == std::string::npos) continue;
    const double t = std::stod(line.substr(1, line.find(')') - 1));
    if (t >= t_s) ++n;
  }
  return n;
}

// Times of IMU_MOTION frames (0x080) with SlipDetected set: bit 61, byte 7 bit 5 (0x20).
std::vector<double> slip_frames(const std::string& candump) {
  std::istringstream in(candump);
  std::string line;
  std::vector<double> t;
  while (std::getline(in, line)) {
    const auto pos = line.find(" 080#");
    if (pos == std::string::npos || line.size() < pos + 5 + 16) continue;
    const int byte7 = std::stoi(line.substr(pos + 5 + 14, 2), nullptr, 16);
    if (byte7 & 0x20) t.push_back(std::stod(line.substr(1, line.find(')') - 1)));
  }
  return t;
}

TEST(Runner, SameSeedGivesAByteIdenticalTrace) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  c.scenarios[0].duration_ns = 6'000'000'000;
  RunOptions opt;
  opt.stop_when_done = false;
  const ScenarioRun a = run_scenario(c, 0, catalogue(), opt);
  const ScenarioRun b = run_scenario(c, 0, catalogue(), opt);
  ASSERT_GT(a.candump.size(), 10'000U);
  EXPECT_TRUE(a.candump == b.candump) << "traces of two runs with one seed differ";
  c.scenarios[0].seed = 8;  // sensor noise draws differently: the trace must change
  const ScenarioRun d = run_scenario(c, 0, catalogue(), opt);
  EXPECT_FALSE(a.candump == d.candump);
}

TEST(Runner, NominalDriveReachesTheGoalWithHealthyBus) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  const ScenarioRun run = run_scenario(c, 0, catalogue(), RunOptions{});
  const ScenarioResult& r = run.result;
  EXPECT_TRUE(r.passed()) << r.name;
  const CriterionResult* goal = find(r, "goal_reached");
  ASSERT_NE(goal, nullptr);
  EXPECT_TRUE(goal->passed()) << goal->evidence;
  // Within 0.3 m of a goal 3 m away: 2.7 m at no more than 0.5 m/s, after the 1 s the
  // inertial node calibrates at rest: at least 1 + 5.4 = 6.4 s; well within 15 s.
  EXPECT_GT(goal->measured, 6.4);
  EXPECT_LT(goal->measured, 15.0);
  const CriterionResult* load = find(r, "bus_load_max");
  ASSERT_NE(load, nullptr);
  EXPECT_GT(load->measured, 20.0);  // the catalogue's periodic traffic is substantial
  EXPECT_LT(load->measured, 60.0);
  // Node 1 supervises: it sends the wheel commands (WHEEL1_CMD 0x41 every 25 ms).
  EXPECT_GT(count_frames(run.candump, 0x41, 2.0), 100);
}

TEST(Runner, SupervisorCrashHandsOverToNodeTwo) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  const ScenarioRun run = run_scenario(c, index_of(c, "supervisor-crash"), catalogue(), RunOptions{});
  EXPECT_TRUE(run.result.passed());
  // Node 1 crashes at 3 s; node 2 takes over after the 600 ms heartbeat timeout. The
  // TASK messages (0x020) carry IssuingNode in bits 4-7 of byte 0: 0x2_ after 3.7 s.
  std::istringstream in(run.candump);
  std::string line;
  int by_two = 0, by_one_late = 0;
  while (std::getline(in, line)) {
    const auto pos = line.find(" 020#");
    if (pos == std::string::npos) continue;
    const double t = std::stod(line.substr(1, line.find(')') - 1));
    const int issuer = std::stoi(line.substr(pos + 5, 1), nullptr, 16);
    if (t > 3.7 && issuer == 2) ++by_two;
    if (t > 3.1 && issuer == 1) ++by_one_late;
  }
  EXPECT_GT(by_two, 10);
  EXPECT_EQ(by_one_late, 0);
}

TEST(Runner, PaperWheels2And4DownStillReachTheGoal) {
  // Wheel nodes 2 and 4 driven to bus-off at 1 s: after the supervisor has seen it (heartbeat
  // timeout 600 ms + 100 ms) the trace holds no WHEEL2_CMD (0x42) or WHEEL4_CMD (0x44).
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const int i = index_of(c, "wheels-2-4-down");
  const ScenarioRun run = run_scenario(c, i, catalogue(), RunOptions{});
  EXPECT_EQ(count_frames(run.candump, 0x42, 1.7), 0);
  EXPECT_EQ(count_frames(run.candump, 0x44, 1.7), 0);
  EXPECT_GT(count_frames(run.candump, 0x41, 1.7), 100);  // wheels 1 and 3 are still driven
  EXPECT_GT(count_frames(run.candump, 0x43, 1.7), 100);
  EXPECT_GT(count_frames(run.candump, 0x42, 0.0), 0);    // before the fault they were
  // The events name nodes, never controller indices (node 2 is controller 1).
  bool node2_off = false, node4_off = false;
  for (const auto& ev : run.result.events) {
    const std::string& e = ev.what;
    EXPECT_EQ(e.find("controller"), std::string::npos) << e;
    const bool off = e.find("-> bus-off") != std::string::npos;
    node2_off = node2_off || (e.find("node 2 ") != std::string::npos && off);
    node4_off = node4_off || (e.find("node 4 ") != std::string::npos && off);
    // A controller's state change is a fault marker by its kind, not by its words.
    if (off) {
      EXPECT_EQ(ev.kind, EventKind::controller) << e;
    }
  }
  EXPECT_TRUE(node2_off && node4_off);
  const CriterionResult* nc = find(run.result, "no_commands_to_failed_wheels");
  ASSERT_NE(nc, nullptr);
  EXPECT_TRUE(nc->passed()) << nc->evidence;
  // And the vehicle still reaches the goal on wheels 1 and 3.
  const CriterionResult* goal = find(run.result, "goal_reached");
  ASSERT_NE(goal, nullptr);
  EXPECT_TRUE(goal->passed()) << goal->evidence;
  // Figure 8: the first leg is straight ahead, which wheels 1 and 3 cannot drive without
  // turning (their clean direction is lateral): the vehicle first rotates clockwise
  // (yaw below -1 rad, a quarter turn is -1.57) and only then drives.
  double yaw_at_8s = 0;
  for (const auto& p : run.result.path)
    if (p.t_s <= 8.0) yaw_at_8s = p.yaw_rad;
  EXPECT_LT(yaw_at_8s, -1.0);
  bool rotate_then_drive = false;
  for (std::size_t k = 0; k + 1 < run.result.events.size(); ++k) {
    if (run.result.events[k].what.find("task Rotate") != std::string::npos &&
        run.result.events[k + 1].what.find("task Drive") != std::string::npos) {
      rotate_then_drive = true;
    }
  }
  EXPECT_TRUE(rotate_then_drive);
}

TEST(Runner, PaperSlipPatchFlaggedWithinASecondAndNoFalseFlags) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const ScenarioRun slip = run_scenario(c, index_of(c, "slip-patch"), catalogue(), RunOptions{});
  const CriterionResult* sd = find(slip.result, "slip_detected");
  ASSERT_NE(sd, nullptr);
  EXPECT_TRUE(sd->passed()) << sd->evidence;
  EXPECT_LE(sd->measured, 1.0);
  // No flag before any wheel is on the patch: the front axle is 0.30 m ahead of the
  // centre, so it reaches the patch's edge x = 5.5 m when the centre is at x = 5.2 m.
  double front_on_patch_s = -1;
  for (const auto& p : slip.result.path) {
    if (p.x_m >= 5.2) {
      front_on_patch_s = p.t_s;
      break;
    }
  }
  ASSERT_GT(front_on_patch_s, 0);
  const std::vector<double> flags = slip_frames(slip.candump);
  ASSERT_FALSE(flags.empty());
  EXPECT_GE(flags.front(), front_on_patch_s - 0.1);  // the path is sampled every 100 ms
  bool slowed = false;
  for (const auto& e : slip.result.events) slowed = slowed || e.what.find("task LeaveSlipArea") != std::string::npos;
  EXPECT_TRUE(slowed);
  // All four wheels on a uniform floor, with its starts, stops and turns: never a flag.
  const ScenarioRun nominal = run_scenario(c, index_of(c, "nominal"), catalogue(), RunOptions{});
  EXPECT_TRUE(slip_frames(nominal.candump).empty());
  EXPECT_GT(count_frames(nominal.candump, 0x080, 0.0), 1000);  // IMU_MOTION was sent
}

TEST(Runner, PaperWheels2And3DownReachTheGoalOnTheDiagonal) {
  // Diagonal pair 2 and 3 bus-off at 1 s: wheels 1 and 4 alone, whose clean direction is
  // a body diagonal; every leg is rotate-then-drive and nothing goes to nodes 2 and 3.
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const ScenarioRun run = run_scenario(c, index_of(c, "wheels-2-3-down"), catalogue(), RunOptions{});
  EXPECT_EQ(count_frames(run.candump, 0x42, 1.7), 0);
  EXPECT_EQ(count_frames(run.candump, 0x43, 1.7), 0);
  EXPECT_GT(count_frames(run.candump, 0x41, 1.7), 100);
  EXPECT_GT(count_frames(run.candump, 0x44, 1.7), 100);
  const CriterionResult* goal = find(run.result, "goal_reached");
  ASSERT_NE(goal, nullptr);
  EXPECT_TRUE(goal->passed()) << goal->evidence;
  // The supervisor stops within tolerance_m 0.1 of its pose estimate; two-wheel odometry
  // over the 17 m route may add at most 0.2 m to that, so the true final distance is below
  // 0.3 m (the criterion allows 0.5 m).
  const auto& last = run.result.path.back();
  EXPECT_LT(std::hypot(last.x_m - 13.0, last.y_m - 10.0), 0.3);
  // The first leg is straight ahead, 45 degrees off the diagonal: the first Rotate comes
  // before the second Drive (the first is issued before the fault is seen).
  int drives = 0;
  bool rotated_first = false;
  for (const auto& e : run.result.events) {
    if (e.what.find("task Rotate") != std::string::npos) {
      rotated_first = drives <= 1;
      break;
    }
    if (e.what.find("task Drive") != std::string::npos) ++drives;
  }
  EXPECT_TRUE(rotated_first);
}

TEST(Runner, PaperBlindStopThenRecover) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const ScenarioRun run = run_scenario(c, index_of(c, "blind-stop-recover"), catalogue(), RunOptions{});
  const CriterionResult* stop = find(run.result, "stopped_while_blind");
  ASSERT_NE(stop, nullptr);
  EXPECT_TRUE(stop->passed()) << stop->evidence;
  EXPECT_LE(stop->measured, 0.05);
  const CriterionResult* goal = find(run.result, "goal_reached");
  ASSERT_NE(goal, nullptr);
  EXPECT_TRUE(goal->passed()) << goal->evidence;
  EXPECT_GT(goal->measured, 20.0);  // it can only finish after the ultrasonic node is back
}

// TASK frames (0x020, IssuingNode in bits 4-7 of byte 0) of a candump text.
std::vector<hil::bench::criteria::TaskIssue> task_issues(const std::string& candump) {
  std::istringstream in(candump);
  std::string line;
  std::vector<hil::bench::criteria::TaskIssue> out;
  while (std::getline(in, line)) {
    const auto pos = line.find(" 020#");
    if (pos == std::string::npos) continue;
    const double t = std::stod(line.substr(1, line.find(')') - 1));
    out.push_back({static_cast<std::int64_t>(std::llround(t * 1e9)), std::stoi(line.substr(pos + 5, 1), nullptr, 16)});
  }
  return out;
}

TEST(Runner, PaperBlindStopRecoverHasOneSupervisor) {
  // Before the rebooted node's controller had its receive buffers cleared, node 8 (and
  // node 6) heard nothing after their reboot and issued TASK beside node 1 to the end.
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const ScenarioRun run = run_scenario(c, index_of(c, "blind-stop-recover"), catalogue(), RunOptions{});
  const CriterionResult* one = find(run.result, "single_supervisor");
  ASSERT_NE(one, nullptr);
  EXPECT_TRUE(one->passed()) << one->evidence;
  const auto tasks = task_issues(run.candump);
  ASSERT_GT(tasks.size(), 400U);
  for (const auto& t : tasks) EXPECT_EQ(t.issuer, 1) << "at " << static_cast<double>(t.t_ns) / 1e9 << " s";
  // The same trace with a second issuer injected (node 8 every 100 ms from 20.6 s) fails.
  auto injected = tasks;
  for (std::int64_t t = 20'600'000'000; t < 30'000'000'000; t += 100'000'000) injected.push_back({t, 8});
  std::sort(injected.begin(), injected.end(), [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; });
  const auto o = hil::bench::criteria::measure_supervisors(injected, 100'000'000);
  EXPECT_GT(o.longest_ns, hil::bench::criteria::kHandoverWindowNs);
  EXPECT_EQ(o.first, 1);
  EXPECT_EQ(o.second, 8);
}

TEST(Runner, PaperInertialDownFollowsTheWire) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const ScenarioRun run = run_scenario(c, index_of(c, "inertial-down"), catalogue(), RunOptions{});
  const CriterionResult* rf = find(run.result, "rf_guidance");
  ASSERT_NE(rf, nullptr);
  EXPECT_TRUE(rf->passed()) << rf->evidence;
  EXPECT_TRUE(find(run.result, "goal_reached")->passed());
}

TEST(Runner, WritesReadableTelemetryAndTraces) {
  const fs::path out = fs::temp_directory_path() / ("agv_runner_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  RunOptions opt;
  opt.out_dir = out.string();
  opt.jobs = 2;
  const CampaignResult r = run_campaign(c, catalogue(), opt);
  write_campaign_outputs(r, out.string());
  for (const char* f : {"summary.json", "junit.xml", "report.html", "trace.log", "trace.pcapng", "telemetry.lcmlog"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  lcm::LogFile log((out / "scenarios" / "drive" / "telemetry.lcmlog").string(), "r");
  ASSERT_TRUE(log.good());
  int poses = 0, verdicts = 0;
  double last_x = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == "AGV_POSE") {
      agvlcm::agv_pose_t p{};
      ASSERT_GT(p.decode(ev->data, 0, ev->datalen), 0);
      last_x = p.x_m;
      ++poses;
    } else if (ev->channel == "AGV_VERDICT") {
      agvlcm::agv_verdict_t v;
      ASSERT_GT(v.decode(ev->data, 0, ev->datalen), 0);
      EXPECT_EQ(v.scenario, "drive");
      ++verdicts;
    }
  }
  EXPECT_GT(poses, 100);  // 20 per simulated second
  EXPECT_NEAR(last_x, 4.5, 0.35);  // the pose ends at the goal
  EXPECT_EQ(verdicts, static_cast<int>(r.scenarios[0].criteria.size()));
  fs::remove_all(out);
}

// A scenario's folder is one set (trace.bench, trace.log, trace.pcapng, telemetry.lcmlog and
// requirements.yaml when it has bus criteria), replaced all together or not at all.
std::map<std::string, std::string> files_in(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    files[e.path().filename().string()] = text.str();
  }
  return files;
}

TEST(Runner, ScenarioFilesAreReplacedAsOneSet) {
  const fs::path out = fs::temp_directory_path() / ("agv_runner_set_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  c.scenarios.resize(1);
  c.scenarios[0].duration_ns = 9'000'000'000;  // the goal is reached at about 7 s
  RunOptions opt;
  opt.out_dir = out.string();
  run_scenario(c, 0, catalogue(), opt);
  const fs::path dir = out / "scenarios" / c.scenarios[0].name;
  const std::map<std::string, std::string> previous = files_in(dir);
  const std::vector<std::string> names{"requirements.yaml", "telemetry.lcmlog", "trace.bench", "trace.log",
                                       "trace.pcapng"};
  std::vector<std::string> got;
  for (const auto& [name, text] : previous) got.push_back(name);
  ASSERT_EQ(got, names);

  // The next run differs (another seed, no bus criteria, so no requirements.yaml); its last
  // member cannot be put in place: nothing of the previous set is replaced or removed.
  c.scenarios[0].seed += 1;
  c.scenarios[0].criteria.turn_off("bus_load_max_pct");
  fs::remove(dir / "telemetry.lcmlog");
  fs::create_directory(dir / "telemetry.lcmlog");
  try {
    run_scenario(c, 0, catalogue(), opt);
    ADD_FAILURE() << "expected an OutputError";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.folder_holds(), dir.string() + " holds the previous scenario set");
    EXPECT_NE(std::string(e.what()).find((dir / "telemetry.lcmlog").string() + ": Is a directory"), std::string::npos)
        << e.what();
  }
  std::map<std::string, std::string> kept = previous;
  kept.erase("telemetry.lcmlog");
  EXPECT_EQ(files_in(dir), kept);  // every file as it was, and no temporary or backup
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 5);  // and the directory

  // With the way clear the same run replaces the whole set.
  fs::remove(dir / "telemetry.lcmlog");
  run_scenario(c, 0, catalogue(), opt);
  const std::map<std::string, std::string> now = files_in(dir);
  EXPECT_EQ(now.count("requirements.yaml"), 0U);
  for (const char* name : {"telemetry.lcmlog", "trace.bench", "trace.log", "trace.pcapng"}) {
    ASSERT_EQ(now.count(name), 1U) << name;
    EXPECT_NE(now.at(name), previous.at(name)) << name << " is the previous run's";
  }
  EXPECT_EQ(now.size(), 4U);  // no temporary or backup
  fs::remove_all(out);
}

// merge copies a shard's scenario folder as one set: all of it or, after a failure, none.
TEST(Runner, ScenarioFolderIsCopiedAsOneSet) {
  const fs::path base = fs::temp_directory_path() / ("agv_copy_set_" + std::to_string(::getpid()));
  fs::remove_all(base);
  const fs::path from = base / "shard" / "drive", to = base / "out" / "drive";
  fs::create_directories(from);
  fs::create_directories(to);
  const auto put = [](const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; };
  for (const char* name : {"trace.bench", "trace.log", "trace.pcapng", "telemetry.lcmlog"}) {
    put(from / name, std::string("new ") + name);
    put(to / name, std::string("old ") + name);
  }
  put(to / "requirements.yaml", "old requirements");  // the shard's set has none
  put(from / "notes.txt", "not of the set");
  const std::map<std::string, std::string> previous = files_in(to);

  fs::remove(to / "trace.pcapng");
  fs::create_directory(to / "trace.pcapng");
  try {
    copy_scenario_files(from.string(), to.string());
    ADD_FAILURE() << "expected an OutputError";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.folder_holds(), to.string() + " holds the previous scenario set");
    EXPECT_NE(std::string(e.what()).find("trace.pcapng: Is a directory"), std::string::npos) << e.what();
  }
  std::map<std::string, std::string> kept = previous;
  kept.erase("trace.pcapng");
  EXPECT_EQ(files_in(to), kept);
  EXPECT_EQ(std::distance(fs::directory_iterator(to), fs::directory_iterator()), 5);  // no temporary

  fs::remove(to / "trace.pcapng");
  copy_scenario_files(from.string(), to.string());
  std::map<std::string, std::string> want = files_in(from);
  want.erase("notes.txt");
  EXPECT_EQ(files_in(to), want);  // the shard's set exactly: no requirements.yaml, no notes.txt
  fs::remove_all(base);
}

// The whole of --out is one set (RunFiles): every scenario's folder waits, staged, until
// the campaign's own files are written, and all go in place in one commit.
Campaign short_smoke(std::uint64_t seed_add) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  for (auto& s : c.scenarios) {
    s.duration_ns = 3'000'000'000;
    s.seed += seed_add;
  }
  return c;
}

// Every regular file under `root` (relative path -> content), temporaries included.
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  if (!fs::exists(root)) return files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    files[fs::relative(e.path(), root).string()] = text.str();
  }
  return files;
}

CampaignResult run_into(const Campaign& c, const fs::path& out, RunFiles& files, int shard = 1, int shards = 1) {
  RunOptions opt;
  opt.out_dir = out.string();
  opt.jobs = 2;
  opt.files = &files;
  opt.shard_index = shard;
  opt.shard_count = shards;
  return run_campaign(c, catalogue(), opt);
}

void run_and_write(const Campaign& c, const fs::path& out) {
  RunFiles files;
  const CampaignResult r = run_into(c, out, files);
  write_campaign_outputs(r, out.string(), {}, &files);
}

// The files a run replaces: each must differ from the previous run's after a success.
const std::vector<std::string> kReplaced{"summary.json",
                                         "trace.log",
                                         "scenarios/drive/trace.bench",
                                         "scenarios/drive/trace.log",
                                         "scenarios/drive/trace.pcapng",
                                         "scenarios/drive/telemetry.lcmlog",
                                         "scenarios/supervisor-crash/trace.bench",
                                         "scenarios/supervisor-crash/trace.log"};

void expect_all_new(const std::map<std::string, std::string>& previous, const std::map<std::string, std::string>& now) {
  for (const std::string& name : kReplaced) {
    ASSERT_EQ(now.count(name), 1U) << name;
    ASSERT_EQ(previous.count(name), 1U) << name;
    EXPECT_NE(now.at(name), previous.at(name)) << name << " is the previous run's";
  }
  for (const auto& [name, text] : now) {
    EXPECT_EQ(name.find(".tmp."), std::string::npos) << name;
    EXPECT_EQ(name.find(".old."), std::string::npos) << name;
  }
}

TEST(Runner, CampaignSetFailureLeavesEveryScenarioFolderOfThePreviousRun) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_set_" + std::to_string(::getpid()));
  fs::remove_all(out);
  run_and_write(short_smoke(0), out);
  std::map<std::string, std::string> previous = tree(out);
  ASSERT_EQ(previous.count("scenarios/supervisor-crash/telemetry.lcmlog"), 1U);
  fs::remove(out / "report.html");
  fs::create_directory(out / "report.html");  // the campaign's set cannot be put in place
  {
    RunFiles files;
    const CampaignResult r = run_into(short_smoke(1), out, files);
    try {
      write_campaign_outputs(r, out.string(), {}, &files);
      ADD_FAILURE() << "expected an AtomicFileSetError";
    } catch (const hil::can::AtomicFileSetError& e) {
      EXPECT_EQ(e.holds_text("run", out.string()), out.string() + " holds the previous run");
      EXPECT_NE(std::string(e.what()).find((out / "report.html").string() + ": Is a directory"), std::string::npos)
          << e.what();
    }
  }
  std::map<std::string, std::string> kept = previous;
  kept.erase("report.html");
  EXPECT_EQ(tree(out), kept);  // every scenario folder byte for byte; no temporary, no backup

  // With the way clear the same run replaces all of it.
  fs::remove(out / "report.html");
  run_and_write(short_smoke(1), out);
  expect_all_new(previous, tree(out));
  fs::remove_all(out);
}

// The run's files are synced on a thread of their own while scenarios run; a sync that
// fails there (EIO from a failing disk) still fails the run at its commit, naming the
// file, and OUT holds the previous run entirely.
TEST(Runner, AFailedSyncOfAScenarioFileFailsTheRunAndKeepsThePreviousRun) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_sync_" + std::to_string(::getpid()));
  fs::remove_all(out);
  run_and_write(short_smoke(0), out);
  const std::map<std::string, std::string> previous = tree(out);
  const std::string failing = (out / "scenarios" / "drive" / "trace.bench").string() + ".tmp.";
  int failed = 0;
  {
    RunFiles files([&](int fd) {
      const std::string path = fs::read_symlink("/proc/self/fd/" + std::to_string(fd)).string();
      if (path.rfind(failing, 0) == 0) {
        ++failed;  // the syncer's one thread: no race
        errno = EIO;
        return -1;
      }
      return ::fsync(fd);
    });
    const CampaignResult r = run_into(short_smoke(1), out, files);
    try {
      write_campaign_outputs(r, out.string(), {}, &files);
      ADD_FAILURE() << "expected an AtomicFileSetError";
    } catch (const hil::can::AtomicFileSetError& e) {
      EXPECT_EQ(e.code().value(), EIO);
      EXPECT_EQ(e.holds_text("run", out.string()), out.string() + " holds the previous run");
      EXPECT_EQ(std::string(e.what()).rfind(failing, 0), 0U) << e.what();
      EXPECT_NE(std::string(e.what()).find(": fsync: Input/output error"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(failed, 1);
  EXPECT_EQ(tree(out), previous);  // byte for byte; no temporary, no backup
  fs::remove_all(out);
}

TEST(Runner, FirstRunWhoseSetFailsLeavesNoScenarioFolder) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_first_" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out / "junit.xml");
  {
    RunFiles files;
    const CampaignResult r = run_into(short_smoke(0), out, files);
    EXPECT_TRUE(fs::is_directory(out / "scenarios" / "drive"));  // staged meanwhile
    try {
      write_campaign_outputs(r, out.string(), {}, &files);
      ADD_FAILURE() << "expected an AtomicFileSetError";
    } catch (const hil::can::AtomicFileSetError& e) {
      EXPECT_EQ(e.holds_text("run", out.string()), out.string() + " holds no run (there was none before)");
    }
  }
  EXPECT_FALSE(fs::exists(out / "scenarios"));
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator()), 1);  // junit.xml, in the way
  fs::remove(out / "junit.xml");
  run_and_write(short_smoke(0), out);
  EXPECT_TRUE(fs::is_regular_file(out / "scenarios" / "drive" / "trace.log"));
  EXPECT_TRUE(fs::is_regular_file(out / "summary.json"));
  fs::remove_all(out);
}

// A scenario whose own files cannot be written stops the campaign, and the scenarios
// staged meanwhile are given up too: OUT holds the previous run entirely.
TEST(Runner, ScenarioOutputFailureGivesUpTheWholeRun) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_give_up_" + std::to_string(::getpid()));
  fs::remove_all(out);
  run_and_write(short_smoke(0), out);
  const std::map<std::string, std::string> previous = tree(out);
  const fs::path crash = out / "scenarios" / "supervisor-crash";
  const std::map<std::string, std::string> crash_files = tree(crash);
  fs::remove_all(crash);
  std::ofstream(crash) << "a file where the folder goes";
  {
    RunFiles files;
    try {
      run_into(short_smoke(1), out, files);
      ADD_FAILURE() << "expected an OutputError";
    } catch (const OutputError& e) {
      EXPECT_EQ(e.folder_holds(), out.string() + " holds the previous run");
      EXPECT_NE(std::string(e.what()).find(crash.string() + ": cannot create the folder: Not a directory"),
                std::string::npos)
          << e.what();
    }
    EXPECT_EQ(files.set().size(), 0U);
  }
  std::map<std::string, std::string> kept;
  for (const auto& [name, text] : previous)
    if (name.rfind("scenarios/supervisor-crash/", 0) != 0) kept[name] = text;
  kept["scenarios/supervisor-crash"] = "a file where the folder goes";
  EXPECT_EQ(tree(out), kept);  // drive's folder as it was, whether it ran before or after
  fs::remove_all(out);
}

// hilbench merge: the shards' scenario folders are copied, staged, and put in place with the
// merged set. A copy that fails, or a merged set that cannot be put in place, leaves every
// scenario folder of OUT as it was.
TEST(Runner, MergeIsOneSetWithItsScenarioFolders) {
  const fs::path base = fs::temp_directory_path() / ("agv_merge_set_" + std::to_string(::getpid()));
  fs::remove_all(base);
  const auto shards_of = [&](std::uint64_t seed_add, const std::string& tag) {
    std::vector<std::string> dirs;
    std::vector<CampaignResult> results;
    for (int k = 1; k <= 2; ++k) {
      const fs::path dir = base / (tag + std::to_string(k));
      RunFiles files;
      results.push_back(run_into(short_smoke(seed_add), dir, files, k, 2));
      write_campaign_outputs(results.back(), dir.string(), {}, &files);
      dirs.push_back(dir.string());
    }
    return std::make_pair(dirs, results);
  };
  const fs::path out = base / "merged";
  const auto [dirs0, shards0] = shards_of(0, "a");
  write_merged_outputs(dirs0, shards0, merge_results(shards0), out.string());
  const std::map<std::string, std::string> previous = tree(out);
  ASSERT_EQ(previous.count("scenarios/supervisor-crash/trace.log"), 1U);
  const auto [dirs1, shards1] = shards_of(1, "b");
  const CampaignResult merged1 = merge_results(shards1);

  // A copy fails (a file where the second scenario's folder goes).
  const fs::path crash = out / "scenarios" / "supervisor-crash";
  fs::remove_all(crash);
  std::ofstream(crash) << "in the way";
  try {
    write_merged_outputs(dirs1, shards1, merged1, out.string());
    ADD_FAILURE() << "expected an OutputError";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.folder_holds(), out.string() + " holds the previous run");
  }
  std::map<std::string, std::string> kept;
  for (const auto& [name, text] : previous)
    if (name.rfind("scenarios/supervisor-crash/", 0) != 0) kept[name] = text;
  kept["scenarios/supervisor-crash"] = "in the way";
  EXPECT_EQ(tree(out), kept);
  fs::remove(crash);
  fs::create_directories(crash);
  for (const auto& [name, text] : previous) {
    if (name.rfind("scenarios/supervisor-crash/", 0) == 0) std::ofstream(out / name, std::ios::binary) << text;
  }
  ASSERT_EQ(tree(out), previous);

  // The merged set fails after every copy succeeded.
  fs::remove(out / "trace.pcapng");
  fs::create_directory(out / "trace.pcapng");
  try {
    write_merged_outputs(dirs1, shards1, merged1, out.string());
    ADD_FAILURE() << "expected an AtomicFileSetError";
  } catch (const hil::can::AtomicFileSetError& e) {
    EXPECT_EQ(e.holds_text("run", out.string()), out.string() + " holds the previous run");
  }
  kept = previous;
  kept.erase("trace.pcapng");
  EXPECT_EQ(tree(out), kept);

  // The way clear: all of it is the new merge.
  fs::remove(out / "trace.pcapng");
  write_merged_outputs(dirs1, shards1, merged1, out.string());
  expect_all_new(previous, tree(out));
  EXPECT_EQ(tree(out / "scenarios" / "drive"), tree(fs::path(dirs1[0]) / "scenarios" / "drive"));
  fs::remove_all(base);
}

// A scenario's requirements.yaml names the signals the bench's report plots for it, so
// that cananalyze on the scenario's folder (with the DBC) plots the same ones; a scenario
// without its own plots the defaults both tools share, and its file needs no DBC.
TEST(Runner, RequirementsFileNamesTheScenariosPlotSignals) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_plot_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Campaign c = short_smoke(0);
  c.scenarios[0].plot_signals = {{"WHEEL1_STATUS", "EncoderPulseRate", 0, 0}, {"TASK", "Task", 0, 0}};
  RunOptions opt;
  opt.out_dir = out.string();
  for (int i = 0; i < 2; ++i) run_scenario(c, i, catalogue(), opt);
  const auto text_of = [&](const std::string& name) {
    std::ifstream in(out / "scenarios" / name / "requirements.yaml");
    std::ostringstream t;
    t << in.rdbuf();
    return t.str();
  };
  const std::string own = text_of(c.scenarios[0].name);
  const hil::analyzer::Requirements r = hil::analyzer::parse_requirements(own, "requirements.yaml", &catalogue().db());
  const std::vector<hil::analyzer::SignalName> want{{"WHEEL1_STATUS", "EncoderPulseRate"}, {"TASK", "Task"}};
  EXPECT_EQ(r.plot_signals, want) << own;
  EXPECT_FALSE(r.load_peak_max.empty());  // the bus criteria are still there
  // The names need the DBC: cananalyze says so rather than plot something else.
  EXPECT_THROW(hil::analyzer::parse_requirements(own, "requirements.yaml"), std::exception);

  const std::string defaults = text_of(c.scenarios[1].name);
  EXPECT_EQ(defaults.find("plot_signals"), std::string::npos) << defaults;
  EXPECT_TRUE(hil::analyzer::parse_requirements(defaults, "requirements.yaml").plot_signals.empty());
  fs::remove_all(out);
}

// A killed run leaves its staged temporaries; the next run into the folder removes them
// (those of processes that are gone, of the run's own files only).
// A run keeps of each finished scenario what the tables of its reports show; its details
// wait on disk (DetailStore, a file with no name in OUT) and are in the reports.
TEST(Runner, FinishedScenariosKeepTheirDetailsOnDiskUntilTheReports) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_details_" + std::to_string(::getpid()));
  fs::remove_all(out);
  {
    RunFiles files;
    const CampaignResult r = run_into(short_smoke(0), out, files);
    ASSERT_EQ(r.scenarios.size(), 2U);
    for (const ScenarioResult& s : r.scenarios) {
      EXPECT_TRUE(s.stored) << s.name;
      EXPECT_TRUE(s.path.empty() && s.bus_load.empty() && s.messages.empty() && s.signals.empty()) << s.name;
      EXPECT_FALSE(s.criteria.empty()) << s.name;  // the verdicts stay
      ScenarioResult storage;
      EXPECT_FALSE(with_details(s, storage).path.empty()) << s.name;
    }
    write_campaign_outputs(r, out.string(), {}, &files);
  }
  std::ifstream in(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in);
  for (const auto& s : summary.at("scenarios")) {
    EXPECT_FALSE(s.at("path").empty()) << s.at("name");
    EXPECT_FALSE(s.at("messages").empty()) << s.at("name");
  }
  for (const auto& [name, text] : tree(out)) EXPECT_EQ(name.find(".tmp."), std::string::npos) << name;
  fs::remove_all(out);
}

TEST(Runner, StaleTemporariesOfAKilledRunAreRemoved) {
  const fs::path out = fs::temp_directory_path() / ("agv_run_stale_" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out / "scenarios" / "drive");
  const pid_t gone = ::fork();
  ASSERT_GE(gone, 0);
  if (gone == 0) ::_exit(0);
  int status = 0;
  ASSERT_EQ(::waitpid(gone, &status, 0), gone);
  const std::string dead = std::to_string(gone), alive = std::to_string(::getpid());
  const std::vector<fs::path> stale{out / ("summary.json.tmp." + dead + ".3"),
                                    out / "scenarios" / "drive" / ("trace.bench.tmp." + dead + ".0"),
                                    out / "scenarios" / "drive" / ("trace.pcapng.tmp." + dead + ".1.tmp." + dead + ".2")};
  const std::vector<fs::path> kept{out / "summary.json",
                                   out / ("junit.xml.tmp." + alive + ".4"),  // a live process's
                                   out / "scenarios" / "drive" / ("report.json.tmp." + dead + ".5"),  // not the run's
                                   out / ("summary.json.old." + dead + ".6"),  // a previous file
                                   out / "scenarios" / "drive" / ("trace.log.tmp.x" + dead + ".7")};
  for (const auto& p : stale) std::ofstream(p) << "x";
  for (const auto& p : kept) std::ofstream(p) << "x";
  EXPECT_EQ(remove_stale_temporaries(out.string()), stale.size());
  for (const auto& p : stale) EXPECT_FALSE(fs::exists(p)) << p;
  for (const auto& p : kept) EXPECT_TRUE(fs::exists(p)) << p;
  EXPECT_EQ(remove_stale_temporaries(out.string()), 0U);
  fs::remove_all(out);
}

// Telemetry published while two scenarios run side by side (-j 2), paced: a subscriber on
// LCM's UDP multicast, confined to this host (ttl=0), receives every message of each
// scenario's log, on channels with the scenario's name, in the log's order. The port is
// this process's own, so runs of the test side by side do not hear each other.
TEST(Runner, PublishedTelemetryOfTwoScenariosArrivesWholeAndInOrderPerChannel) {
  const fs::path out = fs::temp_directory_path() / ("agv_runner_lcm_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  for (auto& s : c.scenarios) s.duration_ns = 3'000'000'000;
  const std::string url = fmt::format("udpm://239.255.76.67:{}?ttl=0&recv_buf_size=4194304", 20000 + ::getpid() % 20000);
  lcm::LCM sub(url);
  ASSERT_TRUE(sub.good()) << url;
  std::map<std::string, std::vector<std::string>> got;  // channel -> messages in arrival order
  // LCM's C subscription: the C++ wrapper's untyped handler template trips UBSan's vptr
  // check inside lcm-cpp-impl.hpp under the sanitizer preset.
  const auto on_message = [](const lcm_recv_buf_t* rb, const char* channel, void* user) {
    auto* into = static_cast<std::map<std::string, std::vector<std::string>>*>(user);
    (*into)[channel].emplace_back(static_cast<const char*>(rb->data), rb->data_size);
  };
  ASSERT_NE(lcm_subscribe(sub.getUnderlyingLCM(), ".*", +on_message, &got), nullptr);
  std::atomic<bool> done{false};
  std::thread listener([&] {
    // Until the run is over and nothing more arrives for a second.
    while (sub.handleTimeout(1000) > 0 || !done.load()) {
    }
  });
  RunOptions opt;
  opt.out_dir = out.string();
  opt.jobs = 2;
  opt.pace = 4;
  opt.lcm_url = url;
  const CampaignResult r = run_campaign(c, catalogue(), opt);
  done.store(true);
  listener.join();
  ASSERT_EQ(r.scenarios.size(), 2U);
  std::size_t expected_total = 0;
  for (const auto& s : r.scenarios) {
    ASSERT_TRUE(s.error.empty()) << s.error;
    std::map<std::string, std::vector<std::string>> logged;
    lcm::LogFile log((out / "scenarios" / s.name / "telemetry.lcmlog").string(), "r");
    ASSERT_TRUE(log.good());
    while (const lcm::LogEvent* ev = log.readNextEvent()) {
      logged[ev->channel + "/" + s.name].emplace_back(static_cast<const char*>(ev->data), ev->datalen);
      ++expected_total;
    }
    ASSERT_EQ(logged.size(), 6U) << s.name;  // pose, wheels, IMU, laser, bus, verdicts
    for (const auto& [channel, messages] : logged) {
      ASSERT_TRUE(got.count(channel)) << "nothing received on " << channel;
      EXPECT_EQ(got[channel].size(), messages.size()) << channel;
      EXPECT_TRUE(got[channel] == messages) << channel << ": messages lost or out of order";
    }
  }
  std::size_t received_total = 0;
  for (const auto& [channel, messages] : got) {
    EXPECT_NE(channel.find('/'), std::string::npos) << channel << " carries no scenario name";
    received_total += messages.size();
  }
  EXPECT_EQ(received_total, expected_total);
  fs::remove_all(out);
}

// A firmware process runs in real time: a campaign with one cannot run at another pace.
TEST(Runner, RefusesAPaceOtherThanOneForNodesPlayedOutside) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  c.scenarios[1].nodes[1] = NodeMode::external;
  c.scenarios[1].processes[1] = ExternalProcess{{"true"}, false};
  RunOptions opt;
  opt.pace = 2;
  try {
    run_campaign(c, catalogue(), opt);
    FAIL() << "ran at pace 2";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--pace 2: scenario 'supervisor-crash' plays node 2 outside the bench, which runs in real "
                           "time: only --pace 1");
  }
}

// Paced or not, a run gives the same trace: the pacer only chooses when events run.
TEST(Runner, APacedRunGivesTheTraceOfTheVirtualTimeRun) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  c.scenarios[0].duration_ns = 2'000'000'000;
  RunOptions fast, paced;
  fast.stop_when_done = paced.stop_when_done = false;
  paced.pace = 10;
  const ScenarioRun a = run_scenario(c, 0, catalogue(), fast);
  const ScenarioRun b = run_scenario(c, 0, catalogue(), paced);
  EXPECT_FALSE(a.result.realtime);
  EXPECT_TRUE(b.result.realtime);
  EXPECT_GT(b.result.paced_events, 0U);
  ASSERT_GT(a.candump.size(), 1000U);
  EXPECT_TRUE(a.candump == b.candump) << "the paced run's trace differs";
}

TEST(Runner, ShardsSplitTheCampaignAndMergeBack) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/smoke.yaml");
  for (auto& s : c.scenarios) s.duration_ns = 3'000'000'000;
  RunOptions a, b;
  a.shard_index = 1;
  a.shard_count = 2;
  b.shard_index = 2;
  b.shard_count = 2;
  const CampaignResult ra = run_campaign(c, catalogue(), a);
  const CampaignResult rb = run_campaign(c, catalogue(), b);
  ASSERT_EQ(ra.scenarios.size(), 1U);
  ASSERT_EQ(rb.scenarios.size(), 1U);
  EXPECT_EQ(ra.scenarios[0].name, "drive");
  EXPECT_EQ(rb.scenarios[0].name, "supervisor-crash");
  const CampaignResult m = merge_results({rb, ra});
  ASSERT_EQ(m.scenarios.size(), 2U);
  EXPECT_EQ(m.scenarios[0].name, "drive");
  EXPECT_TRUE(m.shard.empty());
  EXPECT_THROW(merge_results({ra, ra}), std::runtime_error);

  // Shard 2 missing: an error naming the shard (1-based) and the scenario ...
  try {
    merge_results({ra});
    ADD_FAILURE() << "a partial merge passed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'supervisor-crash' (shard 2/2)"), std::string::npos) << e.what();
  }
  // ... unless allowed: then it is in the result as not run, and the campaign does not pass.
  const CampaignResult partial = merge_results({ra}, true);
  ASSERT_EQ(partial.scenarios.size(), 2U);
  EXPECT_TRUE(partial.scenarios[1].not_run);
  EXPECT_EQ(partial.scenarios[1].name, "supervisor-crash");
  EXPECT_FALSE(partial.passed());
  EXPECT_NE(partial.shard.find("shard 2/2"), std::string::npos) << partial.shard;

  // Shards of another campaign file, other seeds or another bench version are refused.
  CampaignResult other_file = rb, other_seed = rb, other_version = rb;
  other_file.campaign_sha256 = "0000";
  other_seed.seeds.back() += 1;
  other_version.version = "hilbench 0.0.9";
  for (const CampaignResult* bad : {&other_file, &other_seed, &other_version}) {
    EXPECT_THROW(merge_results({ra, *bad}), std::runtime_error);
    EXPECT_THROW(merge_results({ra, *bad}, true), std::runtime_error);
  }
  EXPECT_FALSE(ra.campaign_sha256.empty());
  ASSERT_EQ(ra.seeds.size(), 2U);
  EXPECT_THROW(parse_shard("3/2"), std::invalid_argument);
  EXPECT_THROW(parse_shard("x"), std::invalid_argument);
  EXPECT_EQ(parse_shard("2/5"), (std::pair<int, int>{2, 5}));
}

}  // namespace

// ---- the firmware's transmit path against the response-time analysis (docs/rta.md) ----

namespace {

struct Ratio {
  double max = 0;
  std::string where;
  int over = 0;  // identifiers above their bound
  void add(double measured_ms, double bound_ms, const std::string& at) {
    const double r = measured_ms / bound_ms;
    if (r > max) {
      max = r;
      where = at;
    }
    if (r > 1.0) ++over;
  }
};

hil::analyzer::RtaReport rta_of(const std::vector<hil::analyzer::TransmitPath>& paths,
                                const hil::analyzer::ErrorModel& errors = {}) {
  hil::analyzer::RtaOptions o;
  o.transmit = paths;
  o.errors = errors;
  return hil::analyzer::analyse(hil::analyzer::make_catalogue(catalogue().db()).rta_messages, o);
}

void judge(const ScenarioResult& r, const hil::analyzer::RtaReport& rta, Ratio& ratio) {
  for (const MessageFigures& m : r.messages) {
    if (m.response_max_ms <= 0) continue;
    const hil::analyzer::RtaResult* b = rta.find(m.id);
    ASSERT_NE(b, nullptr) << m.name;
    ASSERT_TRUE(b->response_ns) << m.name << ": " << b->unbounded_reason;
    ratio.add(m.response_max_ms, static_cast<double>(*b->response_ns) / 1e6, r.name + " " + m.name);
    EXPECT_LE(m.response_max_ms * 1e6, static_cast<double>(*b->response_ns) + 0.5)
        << r.name << " " << m.name << " (" << b->method << ")";
  }
}

void expect(const ScenarioResult& r, const std::string& criterion, bool passed) {
  const CriterionResult* c = find(r, criterion);
  ASSERT_NE(c, nullptr) << criterion;
  EXPECT_EQ(c->passed(), passed) << criterion << ": " << c->measured << " / " << c->limit << ", " << c->evidence;
}

/// `criterion` failed, at its verdict's moment `at_s` (within 50 ms).
void expect_failed_at(const ScenarioResult& r, const std::string& criterion, double at_s) {
  expect(r, criterion, false);
  const CriterionResult* c = find(r, criterion);
  ASSERT_NE(c, nullptr) << criterion;
  EXPECT_NEAR(c->at_s, at_s, 0.05) << criterion;
}

}  // namespace

// Every scenario of the paper campaign without injected bus errors: with the careful
// driver (the default) every identifier's measured response (exact, queue to end of frame)
// stays within the bound of Davis et al. 2007; with the buffer-order firmware within the
// work-conserving bound of its transmit path, while it exceeds the bound of Davis et al.
// 2007 (the inversion is still there to show). Scenarios with bus_off faults are judged,
// careful driver, against the bound with their injected errors (32 per bus_off node).
TEST(Runner, TransmitPathsKeepMeasuredResponsesWithinTheirBounds) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  std::vector<hil::analyzer::TransmitPath> buffer_order;
  for (const char* node : {"WHEEL1", "WHEEL2", "WHEEL3", "WHEEL4", "IMU", "LASER", "RFWIRE", "ULTRASONIC"})
    buffer_order.push_back({node, 3, hil::analyzer::QueuePolicy::buffer_order, false, false});
  const auto ideal = rta_of({});
  const auto work_conserving = rta_of(buffer_order);
  Ratio careful, order_wc, order_ideal, faults;
  int error_free = 0, with_errors = 0;
  for (std::size_t i = 0; i < c.scenarios.size(); ++i) {
    const auto errors = injected_error_model(c.scenarios[i]);
    EXPECT_EQ(c.scenarios[i].tx_policy, TxPolicy::careful);
    const ScenarioResult a = run_scenario(c, static_cast<int>(i), catalogue(), RunOptions{}).result;
    if (errors.any()) {
      ++with_errors;
      judge(a, rta_of({}, errors), faults);
      continue;
    }
    ++error_free;
    judge(a, ideal, careful);
    c.scenarios[i].tx_policy = TxPolicy::buffer_order;
    const ScenarioResult b = run_scenario(c, static_cast<int>(i), catalogue(), RunOptions{}).result;
    judge(b, work_conserving, order_wc);
    for (const MessageFigures& m : b.messages)
      if (m.response_max_ms > 0)
        order_ideal.add(m.response_max_ms, static_cast<double>(*ideal.find(m.id)->response_ns) / 1e6, b.name + " " + m.name);
  }
  std::printf("paper campaign, %d scenarios without injected bus errors: measured / bound, max over IDs and scenarios:\n"
              "  careful driver / Davis 2007 bound:            %.3f (%s)\n"
              "  buffer order / work-conserving bound:         %.3f (%s)\n"
              "  buffer order / Davis 2007 bound:              %.3f (%s), %d IDs x scenarios above it\n"
              "%d scenarios with bus_off faults, careful driver / bound with their errors: %.3f (%s)\n",
              error_free, careful.max, careful.where.c_str(), order_wc.max, order_wc.where.c_str(), order_ideal.max,
              order_ideal.where.c_str(), order_ideal.over, with_errors, faults.max, faults.where.c_str());
  EXPECT_GE(error_free, 5);
  EXPECT_EQ(careful.over, 0);
  EXPECT_EQ(order_wc.over, 0);
  EXPECT_GT(order_ideal.over, 0);  // must fail the bound that assumes no inversion
  EXPECT_EQ(faults.over, 0);
}

// response_within_rta both ways. wheels-2-3-down passes with its 64 bus_off errors in E(t)
// and fails against the error-free bound on the same traffic (the issue counted 13 of 24
// identifiers above it; 11 here). The paper's nominal drive with 5 % of all frames
// corrupted from 1 s on (CRC errors, error frames, retransmissions) passes against the
// bound whose E(t) covers the corruption (injected_error_model: a burst of 205, then one
// every 4.9 ms). Random corruption at this rate stays below even the error-free bound in
// this run (about 95 % of it, printed), so it is no FAIL case.
TEST(Runner, ResponsesUnderInjectedErrorsStayWithinTheErrorAwareBound) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const auto judged = [&](int i, bool errors) {
    // Set as a campaign file would, through the criterion's own reader.
    hil::yaml_input::Collector errs("paper.yaml");
    hil::bench::criteria::ReadContext ctx{errs, &catalogue()};
    hil::bench::criteria::find("response_within_rta")
        ->read(ctx, YAML::Load(errors ? "{errors: true}" : "{errors: false}"), "criteria.response_within_rta",
               c.scenarios[static_cast<std::size_t>(i)].criteria);
    EXPECT_TRUE(errs.errors().empty());
    const ScenarioRun run = run_scenario(c, i, catalogue(), RunOptions{});
    const CriterionResult* r = find(run.result, "response_within_rta");
    EXPECT_NE(r, nullptr);
    std::printf("%s, %s bound: %s %.4g %s (%s)\n", c.scenarios[static_cast<std::size_t>(i)].name.c_str(),
                errors ? "error-aware" : "error-free", std::string(hil::verdict_name(r->verdict)).c_str(), r->measured,
                r->unit.c_str(), r->evidence.c_str());
    return std::make_pair(*r, run.candump);
  };
  const int i = index_of(c, "nominal");
  Scenario& sc = c.scenarios[static_cast<std::size_t>(i)];
  Fault f;
  f.kind = Fault::Kind::frame_corruption;
  f.at_ns = 1'000'000'000;
  f.rate = 0.05;
  sc.faults.push_back(f);
  sc.duration_ns = 12'000'000'000;
  const auto [aware, trace_a] = judged(i, true);
  EXPECT_EQ(aware.verdict, hil::Verdict::pass) << aware.evidence;
  EXPECT_NE(aware.evidence.find("E(t): a burst of"), std::string::npos) << aware.evidence;
  const auto [plain, trace_b] = judged(i, false);
  EXPECT_EQ(trace_a, trace_b);  // the same run, judged two ways
  EXPECT_GT(plain.measured, aware.measured);  // the same responses against a lower bound

  const int w = index_of(c, "wheels-2-3-down");
  const auto [off, t1] = judged(w, true);
  EXPECT_EQ(off.verdict, hil::Verdict::pass) << off.evidence;
  EXPECT_NE(off.evidence.find("a burst of 64 errors"), std::string::npos) << off.evidence;
  const auto [off_plain, t2] = judged(w, false);
  EXPECT_EQ(t1, t2);
  EXPECT_EQ(off_plain.verdict, hil::Verdict::fail) << off_plain.evidence;
  EXPECT_NE(off_plain.evidence.find("over the bound: "), std::string::npos) << off_plain.evidence;
  EXPECT_GT(off_plain.measured, 100.0);
}

// The rough-floor criteria both ways: the paper's scenario passes every one; the same
// scenario with a rough area that feels like the smooth floor (no bumps, no grit: nothing
// for node 5 to feel, though the criteria's ground truth calls it rough) crosses on the
// Mecanum wheels and fails every one. (Grit alone is felt: the encoders and the IMU
// disagree, and the rollers' jerks pass the low vibration limits.)
TEST(Runner, PaperRoughFloorSwitchesCrossesAndSwitchesBack) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const int i = index_of(c, "rough-floor");
  ASSERT_GE(i, 0);
  const ScenarioRun run = run_scenario(c, i, catalogue(), RunOptions{});
  for (const char* k : {"goal_reached", "rough_switch", "no_lateral_on_normal_wheels", "switch_back_on_smooth",
                        "normal_wheels_on_rough", "rough_floor_only_on_rough"})
    expect(run.result, k, true);
  ASSERT_EQ(run.result.wheel_switches.size(), 2U);  // down once, up once: no flapping
  EXPECT_TRUE(run.result.wheel_switches[0].normal);
  EXPECT_FALSE(run.result.wheel_switches[1].normal);
  EXPECT_GT(run.result.wheel_switches[1].x_m, 6.5 + 0.3);  // the rear wheels are past the area
}

// Homing along the RF wire turns the course from sideways to forward at the wire's corners
// at an unchanged speed; node 5 must not take the chassis' roll there for rough floor
// (it did, twice, and the supervisor lowered the normal wheels on smooth floor).
TEST(Runner, PaperLowBatteryHomesOnTheMecanumWheels) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const int i = index_of(c, "low-battery");
  ASSERT_GE(i, 0);
  const ScenarioRun run = run_scenario(c, i, catalogue(), RunOptions{});
  for (const char* k : {"goal_reached", "rf_guidance", "rough_floor_only_on_rough"}) expect(run.result, k, true);
  EXPECT_TRUE(run.result.wheel_switches.empty());
}

// Seeds other than the campaign's (docs/bench.md, "The paper campaign across seeds"). At
// seed 5 the homing's course change at 42.58 s tilts the chassis within 30 ms, before the
// encoders show it: node 5 restarts its steady test on the commands it hears.
ScenarioRun paper_scenario_at_seed(const std::string& name, std::uint64_t seed, InertialRules rules = {}) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const int i = index_of(c, name);
  EXPECT_GE(i, 0);
  Scenario& sc = c.scenarios.at(static_cast<std::size_t>(i));
  sc.seed = seed;
  sc.inertial = rules;
  return run_scenario(c, i, catalogue(), RunOptions{});
}

// Seed 5 is where the false rise was found; with the laser measured when read (another
// noise sequence, docs/plant.md) seed 1 shows it, at the same course change.
TEST(Runner, PaperLowBatteryAtSeeds1And5KeepsRoughFloorOffThroughTheCourseChange) {
  for (std::uint64_t seed : {1, 5}) {
    SCOPED_TRACE(seed);
    const ScenarioRun run = paper_scenario_at_seed("low-battery", seed);
    for (const char* k : {"goal_reached", "rf_guidance", "rough_floor_only_on_rough"}) expect(run.result, k, true);
    EXPECT_TRUE(run.result.wheel_switches.empty());
  }
}

TEST(Runner, PaperLowBatteryAtSeed1WithoutTheCommandRestartSetsRoughFloorOnSmoothFloor) {
  InertialRules rules;
  rules.steady_restart_on_commands = false;  // node 5's earlier rule: the encoders alone
  expect_failed_at(paper_scenario_at_seed("low-battery", 1, rules).result, "rough_floor_only_on_rough", 42.66);
}

// At seeds 1-4 node 5's odometry on the normal wheels (the Mecanum kinematics, and the
// accelerometer whenever the bumps set the slip flag) drifted across the rough area: the
// vehicle stopped where it believed the goal was, 0.35-0.60 m from it.
TEST(Runner, PaperRoughFloorAtSeeds1To4ReachesTheGoal) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE(seed);
    const ScenarioRun run = paper_scenario_at_seed("rough-floor", seed);
    for (const char* k : {"goal_reached", "rough_switch", "no_lateral_on_normal_wheels", "switch_back_on_smooth",
                          "normal_wheels_on_rough", "rough_floor_only_on_rough"})
      expect(run.result, k, true);
  }
}

// At seed 3 with node 5's earlier odometry (the crossing as it was found), the braking
// for the switch back tilted the chassis before the encoders showed it, with the slip
// indicators disagreeing: RoughFloor rose again on smooth floor at 22.88 s, unless the
// commands restart the steady test. (With the new odometry the crossing ends elsewhere
// and no rise comes, with or without the restart.)
TEST(Runner, PaperRoughFloorAtSeed3TheCommandRestartKeepsRoughFloorOffAfterTheSwitchBack) {
  InertialRules rules;
  rules.wheel_set_odometry = false;
  expect(paper_scenario_at_seed("rough-floor", 3, rules).result, "rough_floor_only_on_rough", true);
  rules.steady_restart_on_commands = false;
  expect_failed_at(paper_scenario_at_seed("rough-floor", 3, rules).result, "rough_floor_only_on_rough", 22.88);
}

TEST(Runner, PaperRoughFloorAtSeed2WithTheMecanumOdometryOnTheNormalWheelsMissesTheGoal) {
  InertialRules rules;
  rules.wheel_set_odometry = false;
  const ScenarioRun run = paper_scenario_at_seed("rough-floor", 2, rules);
  expect(run.result, "goal_reached", false);
}

// At seeds 5 and 6 the crossing's turns on the normal wheels skid the chassis sideways
// where no encoder sees it (MAP_POSE 0.31 and 0.15 m off the truth when the last leg
// begins, 0.33 and 0.44 m at the end): node 5 corrects its position from the laser's
// sector minima against the map's box (its near face, and its edge as the scanner passes
// it), and the vehicle stops within 0.3 m of the goal.
TEST(Runner, PaperRoughFloorAtSeeds5And6TheLaserAgainstTheMapReachesTheGoal) {
  for (std::uint64_t seed : {5, 6}) {
    SCOPED_TRACE(seed);
    const ScenarioRun run = paper_scenario_at_seed("rough-floor", seed);
    for (const char* k : {"goal_reached", "rough_switch", "no_lateral_on_normal_wheels", "switch_back_on_smooth",
                          "normal_wheels_on_rough", "rough_floor_only_on_rough"})
      expect(run.result, k, true);
  }
}

TEST(Runner, PaperRoughFloorAtSeed5WithoutTheLaserAgainstTheMapMissesTheGoal) {
  InertialRules rules;
  rules.laser_map_fix = false;  // node 5's earlier rule: the encoders alone on the normal wheels
  const ScenarioRun run = paper_scenario_at_seed("rough-floor", 5, rules);
  expect(run.result, "goal_reached", false);
}

TEST(Runner, PaperRoughFloorThatFeelsSmoothFailsTheRoughCriteria) {
  Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const int i = index_of(c, "rough-floor");
  ASSERT_GE(i, 0);
  RoughPatch& rp = c.scenarios[static_cast<std::size_t>(i)].world.rough.at(0);
  rp.bump_height_m = 0.0;
  rp.friction = -1.0;
  rp.roller_friction = 0.01;  // the smooth floor's (plant WheelSetParams)
  rp.rolling_resistance = 0.005;
  c.scenarios[static_cast<std::size_t>(i)].duration_ns = 20'000'000'000;
  const ScenarioRun run = run_scenario(c, i, catalogue(), RunOptions{});
  EXPECT_TRUE(run.result.wheel_switches.empty());
  for (const char* k : {"rough_switch", "no_lateral_on_normal_wheels", "switch_back_on_smooth", "normal_wheels_on_rough"})
    expect(run.result, k, false);
  // The moment each verdict shows is the one its criterion found: the arrival on the area
  // (1.5 m from the start) and 2 s after it, not the end of the 20 s run, the moment of
  // a criterion that names none in a scenario without faults.
  const CriterionResult* arrive = find(run.result, "rough_switch");
  const CriterionResult* mecanum = find(run.result, "normal_wheels_on_rough");
  ASSERT_TRUE(arrive != nullptr && mecanum != nullptr);
  EXPECT_GT(arrive->at_s, 1.0);
  EXPECT_LT(arrive->at_s, 10.0);
  EXPECT_NEAR(mecanum->at_s - arrive->at_s, 2.0, 0.02);
  EXPECT_DOUBLE_EQ(find(run.result, "switch_back_on_smooth")->at_s, run.result.sim_s);
}

TEST(Runner, PaperRoughFloorInertialDownKeepsTheNormalWheelsDown) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const int i = index_of(c, "rough-floor-inertial-down");
  ASSERT_GE(i, 0);
  const ScenarioRun run = run_scenario(c, i, catalogue(), RunOptions{});
  for (const char* k : {"goal_reached", "rf_guidance", "normal_wheels_on_rough", "no_lateral_on_normal_wheels"})
    expect(run.result, k, true);
  ASSERT_EQ(run.result.wheel_switches.size(), 1U);
  EXPECT_TRUE(run.result.wheel_switches[0].normal);
}

// Whole runs in real time with a firmware process as node 2 and a host delay added to
// every slice's measurement (RunOptions::added_host_delay_ms), as the kernel's schedstat
// would report a firmware kept waiting: the verdicts see it as a measured delay.
namespace host_delay {

std::string certify_like_campaign(const std::string& firmware, const std::string& criteria) {
  return "campaign: host-delay\n"
         "scenarios:\n"
         "  - name: drive\n"
         "    world: {width_m: 10, length_m: 6}\n"
         "    start: {x_m: 1.5, y_m: 3.0, yaw_deg: 0}\n"
         "    mission: [{go_to: [4.5, 3.0], speed_m_s: 0.5}]\n"
         "    seed: 11\n"
         "    duration_s: 3\n"
         "    nodes:\n"
         "      external:\n"
         "        2: {process: [\"" + firmware + "\", --node, \"{node}\", --bus, \"{bus}\", --io, \"{io}\"]}\n"
         "    criteria: " + criteria + "\n";
}

ScenarioResult run_with_delay(const std::string& firmware, const std::string& criteria, double added_ms,
                              double added_wake_ms = 0, PacerWait wait = PacerWait::sleep) {
  const Campaign c = parse_campaign(certify_like_campaign(firmware, criteria), "host-delay.yaml", &catalogue());
  RunOptions opt;
  opt.realtime = true;
  opt.added_host_delay_ms = added_ms;
  opt.added_timer_wake_ms = added_wake_ms;
  opt.pacer.wait = wait;
  return run_scenario(c, 0, catalogue(), opt).result;
}

// certify's own limits (fixtures/campaigns/certify-wheel.yaml).
constexpr const char* kCertifyLimits = "{jitter_max_ms: {\"*\": 8.0}, cycle_time_tolerance_pct: 5, heartbeats_present: true}";
// The same with room for a test machine's own load (this process runs at SCHED_OTHER
// beside other tests): a period std-dev of 25 ms, which a good build's 3 ms plus U stays
// under even with a host delay rms of 10 ms.
constexpr const char* kRoomyLimits = "{jitter_max_ms: {\"*\": 25.0}, cycle_time_tolerance_pct: 5, heartbeats_present: true}";

}  // namespace host_delay

TEST(Runner, AHostDelayMakesATimingVerdictInconclusiveNotFailed) {
  // The good build against limits no process on a shared host can prove (period std-dev
  // 0.001 ms, mean period within 0.0001 %): with 80 ms of host delay in every slice the
  // measurement cannot tell, so the verdicts are INCONCLUSIVE, and none FAILs.
  const ScenarioResult r = host_delay::run_with_delay(
      AGV_WHEEL_NODE, "{jitter_max_ms: {HEARTBEAT_N2: 0.001}, cycle_time_tolerance_pct: 0.0001, heartbeats_present: true}",
      80.0);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_GE(r.host.delay_max_ms, 80.0);
  for (const char* name : {"jitter_max", "cycle_time"}) {
    const CriterionResult* c = find(r, name);
    ASSERT_NE(c, nullptr) << name;
    EXPECT_EQ(c->verdict, Verdict::inconclusive) << name << ": " << c->evidence;
    EXPECT_GT(c->measured, c->limit) << name;  // without U this would be a FAIL
    EXPECT_GT(c->uncertainty, 0.0) << name;
  }
  const CriterionResult* hb = find(r, "heartbeats_present");
  ASSERT_NE(hb, nullptr);
  EXPECT_NE(hb->verdict, Verdict::fail) << hb->evidence;
  for (const auto& c : r.criteria) EXPECT_NE(c.verdict, Verdict::fail) << c.name << ": " << c.evidence;
  EXPECT_EQ(r.verdict, Verdict::inconclusive);
}

TEST(Runner, AHostDelayLeavesARealFaultFailed) {
  // The drift build's status period is 24.6 % long: 80 ms of host delay in every slice
  // gives U of a few percent, and the verdict stays FAIL.
  const ScenarioResult r = host_delay::run_with_delay(AGV_WHEEL_NODE_DRIFT, "{cycle_time_tolerance_pct: 5}", 80.0);
  ASSERT_TRUE(r.error.empty()) << r.error;
  const CriterionResult* c = find(r, "cycle_time");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->verdict, Verdict::fail) << c->evidence;
  EXPECT_GT(c->uncertainty, 0.0);
  EXPECT_GT(c->measured - c->uncertainty, c->limit);
  EXPECT_EQ(r.verdict, Verdict::fail);
}

// The host's timer wake-up latency enters U (criteria::uncertainty::slice_delay_ms): a
// bench that spins to its deadlines (the hybrid wait, certify's default) is on time
// whatever the timers do, so only this term shows that a firmware's timers fired late.
TEST(Runner, TheTimersWakeUpLatencyEntersUAndTheGoodBuildNeverFails) {
  const ScenarioResult r = host_delay::run_with_delay(AGV_WHEEL_NODE, host_delay::kRoomyLimits, 0.0, 1.0,
                                                      PacerWait::hybrid);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.host.pacer_wait, "hybrid");
  EXPECT_GE(r.host.timer_wake_slice_max_ms, 1.0);
  EXPECT_GE(r.host.delay_rms_ms, 1.0);  // every slice's D_j holds the added millisecond
  EXPECT_GE(find(r, "heartbeats_present")->uncertainty, 1.0);  // U = D_max, which holds it too
  EXPECT_GT(find(r, "cycle_time")->uncertainty, 0.0);
  // This process runs at SCHED_OTHER beside other work, so its own delays may leave the
  // verdicts INCONCLUSIVE; never FAIL, and on a quiet host (the delays beside the added
  // millisecond under 3 ms rms) PASS.
  const bool quiet = r.host.delay_rms_ms < 4.0;
  for (const char* name : {"jitter_max", "cycle_time", "heartbeats_present"}) {
    const CriterionResult* c = find(r, name);
    ASSERT_NE(c, nullptr) << name;
    EXPECT_NE(c->verdict, Verdict::fail) << name << ": " << c->evidence;
    if (quiet) {
      EXPECT_EQ(c->verdict, Verdict::pass) << name << ": " << c->evidence;
    }
  }
}

TEST(Runner, TimersThatFireLateMakeAnUnprovableLimitInconclusiveAndLeaveTheDriftFailed) {
  // 80 ms of timer latency in every slice, nothing else added: the limits no shared host
  // can prove become INCONCLUSIVE (without the term the bench, spinning on time, would
  // have measured a near-zero host delay and FAILed them) ...
  const ScenarioResult good = host_delay::run_with_delay(
      AGV_WHEEL_NODE, "{jitter_max_ms: {HEARTBEAT_N2: 0.001}, cycle_time_tolerance_pct: 0.0001}", 0.0, 80.0,
      PacerWait::hybrid);
  ASSERT_TRUE(good.error.empty()) << good.error;
  EXPECT_GE(good.host.delay_max_ms, 80.0);
  for (const char* name : {"jitter_max", "cycle_time"}) {
    const CriterionResult* c = find(good, name);
    ASSERT_NE(c, nullptr) << name;
    EXPECT_EQ(c->verdict, Verdict::inconclusive) << name << ": " << c->evidence;
    EXPECT_GT(c->measured, c->limit) << name;
  }
  // ... and the drift build's real fault FAILs, on cycle_time alone: jitter_max does not.
  const ScenarioResult drift = host_delay::run_with_delay(AGV_WHEEL_NODE_DRIFT, host_delay::kCertifyLimits, 0.0, 80.0,
                                                         PacerWait::hybrid);
  ASSERT_TRUE(drift.error.empty()) << drift.error;
  const CriterionResult* ct = find(drift, "cycle_time");
  ASSERT_NE(ct, nullptr);
  EXPECT_EQ(ct->verdict, Verdict::fail) << ct->evidence;
  EXPECT_GT(ct->measured - ct->uncertainty, ct->limit);
  for (const auto& c : drift.criteria) {
    if (c.name != "cycle_time") {
      EXPECT_NE(c.verdict, Verdict::fail) << c.name << ": " << c.evidence;
    }
  }
}
