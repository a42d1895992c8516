// Reports (campaign/results.hpp): inconclusive everywhere, every failed criterion in the
// JUnit failure, numbers to their precision.
#include "bench/campaign/results.hpp"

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

}  // namespace
}  // namespace hil::bench
