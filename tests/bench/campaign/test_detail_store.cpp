// DetailStore (campaign/detail_store.hpp): a stored scenario keeps no per-sample data (a
// few KB whatever its length), its details read back bit for bit (the reports of a stored
// campaign are those of the same campaign in memory), the file has no name in the folder,
// and a failed write or read is an error with errno and the folder.
#include "bench/campaign/detail_store.hpp"

#include <malloc.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bench/campaign/certificate.hpp"
#include "bench/campaign/runner.hpp"

namespace hil::bench {
namespace {

namespace fs = std::filesystem;

// A folder of its own for each test, removed at the end.
struct Folder {
  fs::path path;
  explicit Folder(const std::string& name)
      : path(fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Folder() { fs::remove_all(path); }
};

// A scenario of `seconds` simulated seconds with the details a run gives it: its path and
// load every 100 ms, four signals every 50 ms, 24 messages with histograms, events, and
// two failed verdicts with 120 decoded frames each. Some values are not finite.
ScenarioResult long_scenario(int index, int seconds) {
  ScenarioResult s;
  s.index = index;
  s.name = "s" + std::to_string(index);
  s.description = "a drive";
  s.verdict = Verdict::fail;
  s.sim_s = seconds;
  s.frames = 1000U * static_cast<unsigned>(seconds);
  s.bus_load_mean_pct = 31.5;
  s.bus_load_peak_pct = 47.25;
  s.criteria.push_back({"goal_reached", Verdict::fail, std::numeric_limits<double>::infinity(), 0.3, "m", "not reached", 0, -1, {}});
  s.criteria.push_back({"cycle_time", Verdict::fail, 24.6, 5, "%", "WHEEL2_STATUS 24.6 % late", 0.1, -1, {}});
  s.criteria.push_back({"bus_load_max", Verdict::pass, 47.25, 60, "%", "peak 47 %", 0, -1, {}});
  for (auto& c : s.criteria) {
    if (c.verdict == Verdict::pass) continue;
    c.at_s = 0.75;
    for (int k = 0; k < 120; ++k)
      c.excerpt.push_back("   0.250000 s  0x062  WHEEL2_STATUS  EncoderPulseRate=" + std::to_string(k) + " pulses/s");
    c.messages = {"WHEEL2_STATUS"};
  }
  for (int i = 0; i < seconds * 10; ++i) {
    s.path.push_back({i * 0.1, 1.5 + i * 0.01, 3.0, 0.001 * i});
    s.bus_load.push_back({i * 0.1, 30.0 + i % 7});
  }
  for (const char* name : {"WHEEL1_STATUS", "WHEEL2_STATUS", "WHEEL3_STATUS", "WHEEL4_STATUS"}) {
    SignalTrace t{name, "EncoderPulseRate", "pulses/s", false, {}};
    for (int i = 0; i < seconds * 20; ++i) t.points.emplace_back(i * 0.05, 900.0 + i % 13);
    s.signals.push_back(std::move(t));
  }
  s.signals[1].points[3].second = std::numeric_limits<double>::quiet_NaN();  // a value that did not decode
  for (int m = 0; m < 24; ++m) {
    MessageFigures f;
    f.name = "MSG" + std::to_string(m);
    f.id = 0x40U + static_cast<unsigned>(m);
    f.sender = "WHEEL2";
    f.count = 100;
    f.period_mean_ms = 10.0 + m * 0.001;
    f.period_max_ms = 12.5;
    f.jitter_std_ms = m == 0 ? std::numeric_limits<double>::quiet_NaN() : 0.25;
    f.cycle_ms = 10;
    f.periods = {9.9, 0.05, std::vector<std::uint64_t>(60, 3)};
    f.latencies = {0.2, 0.1, std::vector<std::uint64_t>(40, 2)};
    f.period_series = {{1.0, 10.0}, {2.0, 12.5}};
    s.messages.push_back(std::move(f));
  }
  for (int e = 0; e < 40; ++e) s.events.push_back({e * 0.5, e % 3 == 0 ? EventKind::fault : EventKind::task, "task Drive"});
  s.world.width_m = 10;
  s.world.length_m = 6;
  s.world.obstacles = {{6.0, 4.2, 0.8, 0.8}};
  s.world.rf_wire = {{1.0, 1.0}, {9.0, 1.0}};
  s.start = {1.5, 3.0, 0.0};
  s.targets = {{4.5, 3.0}};
  s.patches = {{{2, 2, 1, 1}, 0.1}};
  s.wheel_switches = {{0.5, 2.0, 3.0, true}};
  return s;
}

CampaignResult campaign_of(int scenarios, int seconds) {
  CampaignResult r;
  r.campaign = "soak";
  r.scenario_count = scenarios;
  for (int i = 0; i < scenarios; ++i) {
    r.scenario_names.push_back("s" + std::to_string(i));
    r.seeds.push_back(static_cast<std::uint64_t>(i));
    r.scenarios.push_back(long_scenario(i, seconds));
  }
  return r;
}

std::size_t heap_in_use() { return mallinfo2().uordblks; }

TEST(DetailStore, AStoredScenarioKeepsNoPerSampleData) {
  Folder dir("agv_details_kept");
  const auto store = DetailStore::open(dir.path.string());
  ScenarioResult s = long_scenario(0, 30);
  store->keep(s);
  ASSERT_TRUE(s.stored);
  EXPECT_EQ(s.path.capacity(), 0U);
  EXPECT_EQ(s.bus_load.capacity(), 0U);
  EXPECT_EQ(s.events.capacity(), 0U);
  EXPECT_EQ(s.messages.capacity(), 0U);
  EXPECT_EQ(s.signals.capacity(), 0U);
  EXPECT_EQ(s.world.obstacles.capacity(), 0U);
  EXPECT_EQ(s.world.rf_wire.capacity(), 0U);
  EXPECT_EQ(s.targets.capacity(), 0U);
  EXPECT_EQ(s.patches.capacity(), 0U);
  EXPECT_EQ(s.wheel_switches.capacity(), 0U);
  for (const auto& c : s.criteria) {
    EXPECT_EQ(c.excerpt.capacity(), 0U) << c.name;
    EXPECT_EQ(c.messages.capacity(), 0U) << c.name;
  }
  // What the tables show stays: the verdicts with their figures, the scenario's figures.
  ASSERT_EQ(s.criteria.size(), 3U);
  EXPECT_EQ(s.criteria[1].evidence, "WHEEL2_STATUS 24.6 % late");
  EXPECT_EQ(s.criteria[1].at_s, 0.75);
  EXPECT_EQ(s.frames, 30000U);
  EXPECT_EQ(bus_load_series_max_pct(s), 36.0);
}

#if !defined(__SANITIZE_ADDRESS__)
// The heap a campaign holds per finished scenario, measured by the allocator: in memory a
// 30 s scenario holds over 100 KB; stored, a few KB (its ScenarioResult, its criteria and
// their texts), and the same for a 120 s one.
TEST(DetailStore, AStoredScenarioHoldsAFewKilobytesWhateverItsLength) {
  Folder dir("agv_details_heap");
  constexpr int kScenarios = 50;
  for (const int seconds : {30, 120}) {
    const auto store = DetailStore::open(dir.path.string());
    const std::size_t before = heap_in_use();
    std::vector<ScenarioResult> kept;
    kept.reserve(kScenarios);
    std::size_t in_memory = 0;
    for (int i = 0; i < kScenarios; ++i) {
      kept.push_back(long_scenario(i, seconds));
      if (i == 0) in_memory = heap_in_use() - before;
      store->keep(kept.back());
    }
    const double per_scenario = static_cast<double>(heap_in_use() - before) / kScenarios;
    EXPECT_GT(in_memory, 100'000U) << seconds << " s";  // what the measurement sees of details held
    EXPECT_LT(per_scenario, 4096.0) << seconds << " s: bytes kept per stored scenario";
    std::printf("%d s scenarios: %zu bytes each in memory, %.0f bytes each stored\n", seconds, in_memory, per_scenario);
  }
}
#endif

TEST(DetailStore, DetailsReadBackBitForBitSoTheReportsAreThoseOfTheCampaignInMemory) {
  Folder dir("agv_details_back");
  const CampaignResult in_memory = campaign_of(3, 5);
  CampaignResult stored = in_memory;
  const auto store = DetailStore::open(dir.path.string());
  for (auto& s : stored.scenarios) store->keep(s);
  for (std::size_t i = 0; i < stored.scenarios.size(); ++i) {
    ScenarioResult storage;
    const ScenarioResult& back = with_details(stored.scenarios[i], storage);
    EXPECT_FALSE(back.stored);
    EXPECT_TRUE(std::isnan(back.signals[1].points[3].second));
    EXPECT_TRUE(std::isinf(back.criteria[0].measured));
    EXPECT_EQ(back.path.size(), 50U);
    EXPECT_EQ(scenario_json(back).dump(), scenario_json(in_memory.scenarios[i]).dump());
  }
  EXPECT_EQ(summary_json_text(stored), summary_json_text(in_memory));
  EXPECT_EQ(junit_xml_text(stored), junit_xml_text(in_memory));
  const std::string page = report_html_text(in_memory);
  EXPECT_EQ(report_html_text(stored), page);
  EXPECT_NE(page.find("EncoderPulseRate=119 pulses/s"), std::string::npos);  // an excerpt is on the page
  // certificate.json's scenarios (with their messages' timing): the same.
  Folder inputs("agv_details_cert");
  for (const char* name : {"fw", "c.yaml", "agv.dbc"}) std::ofstream(inputs.path / name) << name;
  const CertificateInput in{"fw", (inputs.path / "fw").string(), 2, (inputs.path / "c.yaml").string(), "v",
                            (inputs.path / "agv.dbc").string()};
  const nlohmann::json cert = certificate_json(in, stored);
  EXPECT_EQ(cert.at("scenarios").dump(), certificate_json(in, in_memory).at("scenarios").dump());
  EXPECT_NE(cert.at("scenarios").dump().find("MSG23"), std::string::npos);
}

// A pread that counts the records read back (each read whole here).
int g_records_read = 0;
ssize_t counting_pread(int fd, void* buf, std::size_t n, off_t at) {
  ++g_records_read;
  return ::pread(fd, buf, n, at);
}

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(DetailStore, TheCampaignsReportsReadEachScenarioBackOnceForSummaryAndPage) {
  Folder dir("agv_details_once");
  const CampaignResult in_memory = campaign_of(3, 5);
  CampaignResult stored = in_memory;
  DetailStore::Calls calls;
  calls.pread = &counting_pread;
  const auto store = DetailStore::open(dir.path.string(), calls);
  for (auto& s : stored.scenarios) store->keep(s);
  g_records_read = 0;
  write_campaign_outputs(stored, (dir.path / "out").string());
  EXPECT_EQ(g_records_read, 3);  // summary.json and report.html side by side
  EXPECT_EQ(file_text(dir.path / "out" / "summary.json"), summary_json_text(in_memory));
  EXPECT_EQ(file_text(dir.path / "out" / "report.html"), report_html_text(in_memory));
  EXPECT_EQ(file_text(dir.path / "out" / "junit.xml"), junit_xml_text(in_memory));
}

TEST(DetailStore, TheReportsWrittenOneAfterTheOtherReadEachScenarioBackTwice) {
  // The failing side of the count above: each writer alone reads every scenario again.
  Folder dir("agv_details_twice");
  CampaignResult stored = campaign_of(3, 5);
  DetailStore::Calls calls;
  calls.pread = &counting_pread;
  const auto store = DetailStore::open(dir.path.string(), calls);
  for (auto& s : stored.scenarios) store->keep(s);
  g_records_read = 0;
  (void)summary_json_text(stored);
  (void)report_html_text(stored);
  EXPECT_EQ(g_records_read, 6);
}

TEST(SummaryJsonWriter, WritesTheSummaryOfACampaignWithoutScenariosAndRefusesAMiscount) {
  CampaignResult none;
  none.campaign = "empty";
  std::string text;
  SummaryJsonWriter w(none, [&](std::string_view piece) { text.append(piece); });
  w.finish();
  EXPECT_EQ(text, summary_json_text(none));
  EXPECT_NE(text.find("\"scenarios\": []"), std::string::npos);
  const CampaignResult two = campaign_of(2, 1);
  SummaryJsonWriter short_one(two, [](std::string_view) {});
  short_one.scenario(two.scenarios[0]);
  EXPECT_THROW(short_one.finish(), std::logic_error);
  short_one.scenario(two.scenarios[1]);
  EXPECT_THROW(short_one.scenario(two.scenarios[1]), std::logic_error);
  EXPECT_NO_THROW(short_one.finish());
}

TEST(DetailStore, TheRecordHoldsEachSeriesAsOneByteStringAndReadsBackAsTheSummaryObject) {
  const ScenarioResult s = long_scenario(0, 5);
  const nlohmann::json record = scenario_record_json(s);
  EXPECT_TRUE(record.at("path").is_binary());
  EXPECT_EQ(record.at("path").get_binary().size(), s.path.size() * 4 * sizeof(double));
  EXPECT_TRUE(record.at("bus_load").is_binary());
  EXPECT_TRUE(record.at("signals").at(1).at("points").is_binary());
  EXPECT_TRUE(record.at("messages").at(0).at("period_series").is_binary());
  const ScenarioResult back = scenario_from_json(nlohmann::json::from_cbor(nlohmann::json::to_cbor(record)));
  EXPECT_TRUE(std::isnan(back.signals[1].points[3].second));
  EXPECT_EQ(scenario_json(back).dump(), scenario_json(s).dump());
  // summary.json's object itself keeps arrays, and reads back the same way.
  EXPECT_TRUE(scenario_json(s).at("path").is_array());
}

TEST(DetailStore, ARecordWithASeriesOfPartialSamplesDoesNotReadBack) {
  nlohmann::json record = scenario_record_json(long_scenario(0, 1));
  record["path"] = nlohmann::json::binary(std::vector<std::uint8_t>(3 * sizeof(double)));  // 3 of 4 numbers
  EXPECT_THROW((void)scenario_from_json(record), std::runtime_error);
}

TEST(DetailStore, TheFileHasNoNameInTheFolder) {
  Folder dir("agv_details_nameless");
  const auto store = DetailStore::open(dir.path.string());
  ScenarioResult s = long_scenario(0, 5);
  store->keep(s);
  EXPECT_GT(store->size(), 10'000U);
  EXPECT_TRUE(fs::is_empty(dir.path));
}

ssize_t full_disk(int, const void*, std::size_t, off_t) {
  errno = ENOSPC;
  return -1;
}
ssize_t short_then_io_error(int fd, void* buf, std::size_t n, off_t at) {
  static int calls = 0;
  if (calls++ % 2 == 0) return ::pread(fd, buf, std::min<std::size_t>(n, 7), at);  // short reads are read on
  errno = EIO;
  return -1;
}

// `call` throws a std::system_error with `error` whose text holds every one of `texts`.
template <typename Call>
void expect_system_error(Call&& call, int error, std::initializer_list<std::string> texts) {
  try {
    call();
    ADD_FAILURE() << "expected a system_error";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), error);
    for (const std::string& t : texts) EXPECT_NE(std::string(e.what()).find(t), std::string::npos) << e.what();
  }
}

TEST(DetailStore, AFailedWriteIsAnErrorWithErrnoAndTheResultKeepsItsDetails) {
  Folder dir("agv_details_enospc");
  DetailStore::Calls calls;
  calls.pwrite = &full_disk;
  const auto store = DetailStore::open(dir.path.string(), calls);
  ScenarioResult s = long_scenario(0, 5);
  expect_system_error([&] { store->keep(s); }, ENOSPC,
                      {dir.path.string() + ": cannot write the details of scenario 's0'", "No space left on device"});
  EXPECT_FALSE(s.stored);
  EXPECT_EQ(s.path.size(), 50U);
  EXPECT_EQ(s.criteria[0].excerpt.size(), 120U);
}

TEST(DetailStore, AFailedReadBackIsAnErrorWithErrno) {
  Folder dir("agv_details_eio");
  DetailStore::Calls calls;
  calls.pread = &short_then_io_error;
  const auto store = DetailStore::open(dir.path.string(), calls);
  ScenarioResult s = long_scenario(0, 5);
  store->keep(s);
  ScenarioResult storage;
  expect_system_error([&] { with_details(s, storage); }, EIO, {"cannot read the details of scenario 's0' back"});
}

}  // namespace
}  // namespace hil::bench
