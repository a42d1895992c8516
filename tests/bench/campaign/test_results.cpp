// Reports (campaign/results.hpp): inconclusive everywhere, every failed criterion in the
// JUnit failure, numbers to their precision.
#include "bench/campaign/results.hpp"
#include "bench/campaign/certificate.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace hil::bench {
namespace {

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CampaignResult two_scenarios(Verdict second) {
  CampaignResult r;
  r.campaign = "c";
  r.scenario_count = 2;
  ScenarioResult a;
  a.index = 0;
  a.name = "a";
  a.verdict = Verdict::pass;
  a.criteria.push_back({"goal_reached", Verdict::pass, 7.130000000000001, 12, "s", "e", 0, -1, {}});
  ScenarioResult b;
  b.index = 1;
  b.name = "b";
  b.verdict = second;
  b.criteria.push_back({"jitter_max", second, 10.81, 8, "ms", "HEARTBEAT_N2", second == Verdict::inconclusive ? 9.8 : 0, -1, {}});
  b.criteria.push_back({"cycle_time", second, 24.6, 5, "%", "WHEEL2_STATUS", 0.1, -1, {}});
  r.scenarios = {a, b};
  return r;
}

TEST(Results, NumbersToTheirPrecision) {
  EXPECT_EQ(format_number(7.130000000000001), "7.13");
  EXPECT_EQ(format_number(1520.0), "1520");
  EXPECT_EQ(format_number(0.0), "0");
  EXPECT_EQ(format_number(0.012345), "0.01235");
  EXPECT_EQ(format_number(-2.5), "-2.5");
  EXPECT_EQ(format_number(std::numeric_limits<double>::infinity()), "inf");
  const std::string t = summary_table(two_scenarios(Verdict::fail));
  EXPECT_NE(t.find("goal_reached 7.13/12 s"), std::string::npos) << t;
  EXPECT_EQ(t.find("e+"), std::string::npos) << t;
}

TEST(Results, InconclusiveIsAVerdictOfItsOwnInEveryReport) {
  const CampaignResult r = two_scenarios(Verdict::inconclusive);
  EXPECT_EQ(r.verdict(), Verdict::inconclusive);
  const nlohmann::json j = to_json(r);
  EXPECT_EQ(j["verdict"], "inconclusive");
  EXPECT_EQ(j["inconclusive"], 1);
  EXPECT_EQ(j["scenarios"][1]["criteria"][0]["verdict"], "inconclusive");
  EXPECT_EQ(j["scenarios"][1]["criteria"][0]["uncertainty"], 9.8);
  const CampaignResult back = campaign_from_json(j, "summary.json");
  EXPECT_EQ(back.scenarios[1].verdict, Verdict::inconclusive);
  EXPECT_EQ(back.scenarios[1].criteria[0].verdict, Verdict::inconclusive);
  EXPECT_EQ(back.scenarios[1].criteria[0].uncertainty, 9.8);
  EXPECT_NE(summary_table(r).find("INCONCLUSIVE"), std::string::npos);
  EXPECT_NE(summary_table(r).find("?jitter_max 10.81±9.8/8 ms"), std::string::npos) << summary_table(r);

  const auto dir = std::filesystem::temp_directory_path() / "test_results_inconclusive";
  std::filesystem::create_directories(dir);
  write_junit_xml(r, (dir / "junit.xml").string());
  const std::string x = slurp((dir / "junit.xml").string());
  EXPECT_NE(x.find("errors=\"1\""), std::string::npos) << x;
  EXPECT_NE(x.find("<error type=\"inconclusive\" message=\"inconclusive"), std::string::npos) << x;
  EXPECT_EQ(x.find("<failure"), std::string::npos) << x;
  write_report_html(r, (dir / "report.html").string());
  EXPECT_NE(slurp((dir / "report.html").string()).find("INCONCLUSIVE"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Results, JUnitFailureListsEveryFailedCriterion) {
  const CampaignResult r = two_scenarios(Verdict::fail);
  EXPECT_EQ(r.verdict(), Verdict::fail);
  const auto dir = std::filesystem::temp_directory_path() / "test_results_fail";
  std::filesystem::create_directories(dir);
  write_junit_xml(r, (dir / "junit.xml").string());
  const std::string x = slurp((dir / "junit.xml").string());
  const auto at = x.find("<failure message=\"");
  ASSERT_NE(at, std::string::npos) << x;
  const std::string msg = x.substr(at, x.find('>', at) - at);
  EXPECT_NE(msg.find("jitter_max: measured 10.81 ms, limit 8 ms"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cycle_time: measured 24.6 ± 0.1 %, limit 5 %"), std::string::npos) << msg;
  std::filesystem::remove_all(dir);
}

TEST(Results, ACampaignWithAFailureIsNotInconclusive) {
  CampaignResult r = two_scenarios(Verdict::inconclusive);
  r.scenarios[0].verdict = Verdict::fail;
  EXPECT_EQ(r.verdict(), Verdict::fail);
  r.scenarios[0].verdict = Verdict::pass;
  r.scenarios[1].verdict = Verdict::pass;
  EXPECT_EQ(r.verdict(), Verdict::pass);
}

TEST(Results, JUnitEscapesAsThePagesDo) {
  // One escape for XML and HTML: the apostrophe as &#39; and no control character (XML
  // 1.0 allows none but tab and line ends).
  CampaignResult r = two_scenarios(Verdict::pass);
  r.scenarios[1].error = "node 2's firmware wrote \x01\x1b[0m";
  const std::string x = junit_xml_text(r);
  EXPECT_NE(x.find("node 2&#39;s firmware wrote ??[0m"), std::string::npos) << x;
  EXPECT_EQ(x.find("&apos;"), std::string::npos) << x;
  EXPECT_EQ(x.find('\x01'), std::string::npos);
  EXPECT_EQ(x.find('\x1b'), std::string::npos);
}

TEST(Results, SummaryKeepsWhatThePageDraws) {
  CampaignResult r = two_scenarios(Verdict::fail);
  ScenarioResult& b = r.scenarios[1];
  b.events = {{1.5, EventKind::fault, "fault: node 3 crashes"}, {2.25, EventKind::task, "task Drive"}};
  b.criteria[1].at_s = 4.5;
  b.criteria[1].excerpt = {"   4.000000 s  0x062  WHEEL2_STATUS"};
  b.criteria[1].messages = {"WHEEL2_STATUS"};
  MessageFigures m;
  m.name = "WHEEL2_STATUS";
  m.id = 0x62;
  m.count = 3;
  m.periods = {9.9, 0.05, {1, 2}};
  m.period_series = {{0.01, 10}, {0.02, 10.25}};
  b.messages = {m};
  b.signals.push_back({"TASK", "Task", "", true, {{0, 1}, {6.1, 2}}});
  const CampaignResult back = campaign_from_json(to_json(r), "summary.json");
  const ScenarioResult& bb = back.scenarios[1];
  ASSERT_EQ(bb.events.size(), 2U);
  EXPECT_EQ(bb.events[0].kind, EventKind::fault);
  EXPECT_EQ(bb.events[1].kind, EventKind::task);
  EXPECT_EQ(bb.events[1].line(), "    2.250 s  task Drive");
  EXPECT_EQ(bb.criteria[1].at_s, 4.5);
  EXPECT_EQ(bb.criteria[1].excerpt, b.criteria[1].excerpt);
  EXPECT_EQ(bb.criteria[1].messages, b.criteria[1].messages);
  EXPECT_EQ(bb.criteria[0].at_s, -1);
  ASSERT_EQ(bb.messages.size(), 1U);
  EXPECT_EQ(bb.messages[0].periods.counts, m.periods.counts);
  EXPECT_EQ(bb.messages[0].period_series, m.period_series);
  ASSERT_EQ(bb.signals.size(), 1U);
  EXPECT_EQ(bb.signals[0].points, b.signals[0].points);
  EXPECT_TRUE(bb.signals[0].step);
  // An event of no known kind is refused, naming the file.
  nlohmann::json j = to_json(r);
  j["scenarios"][1]["events"][0]["kind"] = "weather";
  try {
    campaign_from_json(j, "s.json");
    ADD_FAILURE() << "an unknown event kind was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("s.json: scenario 'b': unknown event kind 'weather'"), std::string::npos) << e.what();
  }
}

// A message's timing figures have one home (message_timing_json): summary.json's entry
// holds them and adds its own; certificate.json's bus.messages entry is exactly them.
TEST(Results, MessageTimingFieldsHaveOneHome) {
  CampaignResult r = two_scenarios(Verdict::pass);
  MessageFigures m;
  m.name = "WHEEL2_STATUS";
  m.id = 0x62;
  m.sender = "WHEEL2";
  m.count = 300;
  m.period_mean_ms = 10.02;
  m.period_max_ms = 11.5;
  m.jitter_std_ms = 0.31;
  m.cycle_ms = 10;
  m.response_max_ms = 0.9;
  r.scenarios[1].messages = {m};
  const nlohmann::json timing = message_timing_json(m);
  ASSERT_EQ(timing.size(), 8U);
  EXPECT_EQ(timing.at("jitter_std_ms"), 0.31);
  const nlohmann::json summary = to_json(r).at("scenarios").at(1).at("messages").at(0);
  for (const auto& [key, value] : timing.items()) EXPECT_EQ(summary.at(key), value) << key;
  EXPECT_EQ(summary.at("response_max_ms"), 0.9);  // summary.json's own
  const std::string fixture = AGV_FIXTURES_DIR "/agv.dbc";  // any file: its hash is taken
  const nlohmann::json cert = certificate_json({"fw", fixture, 2, fixture, "test", fixture}, r);
  EXPECT_EQ(cert.at("scenarios").at(1).at("bus").at("messages").at(0), timing);
}

// summary.json is written a member and a scenario at a time (write_summary_json): its
// text is the dump of the whole summary, byte for byte, with and without scenarios.
TEST(Results, TheSummaryWrittenInPiecesIsTheDumpOfTheWholeSummary) {
  CampaignResult r = two_scenarios(Verdict::inconclusive);
  r.scenario_names = {"a", "b"};
  r.seeds = {1, 2};
  r.wall_s = 0.25;
  ScenarioResult& b = r.scenarios[1];
  b.description = "with \"quotes\", a tab\t and a newline\n";
  b.events = {{1.5, EventKind::fault, "fault: node 3 crashes"}};
  b.criteria[1].excerpt = {"   4.000000 s  0x062  WHEEL2_STATUS", "   4.010000 s  0x063"};
  b.path = {{0, 1, 2, 3}, {0.1, 1.5, 2, 3}};
  b.world.obstacles = {{1, 2, 3, 4}};
  std::size_t pieces = 0;
  std::string text;
  write_summary_json(r, [&](std::string_view piece) {
    text.append(piece);
    ++pieces;
  });
  EXPECT_EQ(text, to_json(r).dump(1) + "\n");
  EXPECT_GT(pieces, 20U);  // not one text
  EXPECT_EQ(summary_json_text(r), text);
  CampaignResult none;
  none.campaign = "empty";
  EXPECT_EQ(summary_json_text(none), to_json(none).dump(1) + "\n");
  EXPECT_NE(summary_json_text(none).find("\"scenarios\": [],"), std::string::npos);
}

}  // namespace
}  // namespace hil::bench
