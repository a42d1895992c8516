// hilbench's report.html (campaign/report_page.cpp): every verdict that did not pass links
// to its evidence and the evidence is on the page; one load scale for every scenario with
// the criterion's limit; faults as markers; failing messages first; the certify page's
// build hash, attempts and periods of the build under test.
#include "bench/campaign/results.hpp"

#include <regex>

#include <fmt/format.h>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace hil::bench {
namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

void expect_links_resolve(const std::string& html) {
  std::set<std::string> ids;
  static const std::regex kId(" id=\"([^\"]+)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), kId); it != std::sregex_iterator(); ++it)
    ids.insert((*it)[1].str());
  static const std::regex kHref("href=\"#([^\"]+)\"");
  std::size_t links = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), kHref); it != std::sregex_iterator(); ++it, ++links)
    EXPECT_TRUE(ids.count((*it)[1].str())) << "link to #" << (*it)[1].str() << " has no element";
  EXPECT_GT(links, 0U);
}

MessageFigures message(const std::string& name, std::uint32_t id, double cycle_ms, double period_max_ms) {
  MessageFigures m;
  m.name = name;
  m.id = id;
  m.sender = "WHEEL2";
  m.count = 100;
  m.period_mean_ms = cycle_ms;
  m.period_max_ms = period_max_ms;
  m.cycle_ms = cycle_ms;
  m.periods = {cycle_ms - 0.1, 0.05, {10, 80, 10}};
  m.latencies = {0.2, 0.1, {50, 50}};
  m.period_series = {{1.0, cycle_ms}, {5.0, period_max_ms}, {9.0, cycle_ms}};
  return m;
}

CampaignResult campaign(Verdict second) {
  CampaignResult r;
  r.campaign = "c";
  r.campaign_sha256 = "ab12";
  r.scenario_count = 2;
  ScenarioResult a;
  a.index = 0;
  a.name = "quiet";
  a.verdict = Verdict::pass;
  a.sim_s = 10;
  a.criteria.push_back({"goal_reached", Verdict::pass, 7.1, 12, "s", "reached", 0, -1, {}});
  for (int i = 0; i < 100; ++i) a.bus_load.push_back({i * 0.1, 20.0});
  a.messages.push_back(message("WHEEL2_STATUS", 0x62, 10, 10.2));
  ScenarioResult b;
  b.index = 1;
  b.name = "busy";
  b.verdict = second;
  b.sim_s = 10;
  CriterionResult load{"bus_load_max", Verdict::pass, 64, 70, "%", "peak 64 %", 0, -1, {}};
  CriterionResult cycle{"cycle_time", second, 24.6, 5, "%", "WHEEL2_STATUS 24.6 % late", 0.1, -1, {}};
  if (second != Verdict::pass) {
    cycle.at_s = 5.2;
    cycle.excerpt = {"   4.700000 s  0x062  WHEEL2_STATUS  EncoderPulseRate=12 pulses/s"};
    cycle.messages = {"WHEEL2_STATUS"};
  }
  b.criteria = {load, cycle};
  for (int i = 0; i < 100; ++i) b.bus_load.push_back({i * 0.1, i == 50 ? 64.0 : 40.0});
  b.events = {{5.0, EventKind::fault, "fault: bit errors on every frame of node 2"}, {6.1, EventKind::task, "task Drive"}};
  b.messages = {message("TASK", 0x20, 100, 100.5), message("WHEEL2_STATUS", 0x62, 10, 12.4)};
  b.messages[0].sender = "WHEEL1";
  b.signals.push_back({"TASK", "Task", "", true, {{0, 1}, {6.1, 2}, {10, 2}}});
  b.signals.push_back({"WHEEL1_STATUS", "EncoderPulseRate", "pulses/s", false, {{0, 0}, {5, 900}, {10, 950}}});
  b.signals.push_back({"WHEEL2_STATUS", "EncoderPulseRate", "pulses/s", false, {{0, 0}, {5, 880}, {10, 0}}});
  r.scenarios = {a, b};
  return r;
}

TEST(ReportPage, AFailedVerdictLinksToItsEvidence) {
  const std::string html = report_html_text(campaign(Verdict::fail));
  EXPECT_NE(html.find("<a class=\"evidence\" href=\"#s1-ev-1\">evidence</a>"), std::string::npos);
  const auto ev = html.find("<div class=\"evidence\" id=\"s1-ev-1\">");
  ASSERT_NE(ev, std::string::npos);
  EXPECT_NE(html.find("The moment: 5.200 s.", ev), std::string::npos);
  EXPECT_NE(html.find("0x062  WHEEL2_STATUS  EncoderPulseRate=12 pulses/s", ev), std::string::npos);
  EXPECT_NE(html.find("Shown in <a href=\"#s1-timing\">", ev), std::string::npos);
  // The failing verdict is listed first in the verdicts table.
  const auto table = html.find("id=\"verdicts\"");
  EXPECT_LT(html.find("cycle_time", table), html.find("goal_reached", table));
  expect_links_resolve(html);
}

TEST(ReportPage, APassingCampaignLinksNoEvidence) {
  const std::string html = report_html_text(campaign(Verdict::pass));
  EXPECT_EQ(html.find("class=\"evidence\""), std::string::npos);
  EXPECT_EQ(html.find("<tr class=\"failing\""), std::string::npos);
  expect_links_resolve(html);
}

TEST(ReportPage, OneLoadScaleForEveryScenarioWithTheLimitAndTheFaults) {
  const std::string html = report_html_text(campaign(Verdict::fail));
  // The top is the largest limit (70 %) for both scenarios, also the quiet one at 20 %.
  const auto quiet = html.find("id=\"s0-load\""), busy = html.find("id=\"s1-load\"");
  ASSERT_NE(quiet, std::string::npos);
  ASSERT_NE(busy, std::string::npos);
  const std::string q = html.substr(quiet, html.find("</figure>", quiet) - quiet);
  const std::string b = html.substr(busy, html.find("</figure>", busy) - busy);
  EXPECT_NE(q.find(">70</text>"), std::string::npos);
  EXPECT_NE(b.find(">70</text>"), std::string::npos);
  EXPECT_EQ(q.find(">80</text>"), std::string::npos);
  // The limit line only where the criterion is.
  EXPECT_EQ(count(b, "class=\"limit\""), 1U);
  EXPECT_EQ(count(q, "class=\"limit\""), 0U);
  EXPECT_NE(b.find(">time since scenario start [s]</text>"), std::string::npos);
  EXPECT_NE(b.find(">bus load [%]</text>"), std::string::npos);
  // The fault and the task change are markers on the load and the signal plots.
  EXPECT_EQ(count(b, "class=\"marker fault\""), 1U);
  EXPECT_EQ(count(b, "class=\"marker state\""), 1U);
  EXPECT_EQ(count(q, "class=\"marker"), 0U);
  EXPECT_EQ(count(html, "class=\"marker fault\""), 3U);  // load + two signal plots of busy
}

TEST(ReportPage, SignalsShareAPlotPerUnit) {
  const std::string html = report_html_text(campaign(Verdict::fail));
  EXPECT_NE(html.find("id=\"s1-signals-0\""), std::string::npos);  // TASK.Task
  EXPECT_NE(html.find("id=\"s1-signals-1\""), std::string::npos);  // both wheel speeds
  EXPECT_EQ(html.find("id=\"s1-signals-2\""), std::string::npos);
  const auto wheels = html.find("id=\"s1-signals-1\"");
  const std::string w = html.substr(wheels, html.find("</figure>", wheels) - wheels);
  EXPECT_NE(w.find(">signal [pulses/s]</text>"), std::string::npos);
  EXPECT_NE(w.find("class=\"legend\""), std::string::npos);
  EXPECT_NE(w.find(">WHEEL2_STATUS.EncoderPulseRate</text>"), std::string::npos);
  EXPECT_NE(html.find("No signals decoded."), std::string::npos);  // the quiet scenario has none
}

TEST(ReportPage, FailingMessagesComeFirstWithTheirHistograms) {
  const std::string html = report_html_text(campaign(Verdict::fail));
  const auto table = html.find("id=\"s1-timing\"");
  ASSERT_NE(table, std::string::npos);
  const auto wheel = html.find("<tr id=\"s1-msg-WHEEL2_STATUS\" class=\"failing\"", table);
  ASSERT_NE(wheel, std::string::npos);
  EXPECT_LT(wheel, html.find("<tr id=\"s1-msg-TASK\"", table));
  EXPECT_NE(html.find("id=\"s1-hist-WHEEL2_STATUS-period\""), std::string::npos);
  EXPECT_NE(html.find("cycle time 10 ms"), std::string::npos);
  // In the passing campaign the same message is not marked.
  EXPECT_EQ(report_html_text(campaign(Verdict::pass)).find("class=\"failing\""), std::string::npos);
}

TEST(ReportPage, MarkersTakeTheirKindFromTheEventNotItsWords) {
  CampaignResult r = campaign(Verdict::pass);
  // A fault whose words name none ("stops"), a task whose words name one ("failed").
  r.scenarios[1].events = {{2.0, EventKind::node_failed, "node 3 stops"}, {4.0, EventKind::task, "task FailedHome"}};
  const std::string html = report_html_text(r);
  const auto busy = html.find("id=\"s1-load\"");
  const std::string b = html.substr(busy, html.find("</figure>", busy) - busy);
  EXPECT_EQ(count(b, "class=\"marker fault\""), 1U);
  EXPECT_EQ(count(b, "class=\"marker state\""), 1U);
  EXPECT_NE(b.find("2.000 s: node 3 stops"), std::string::npos);
  EXPECT_NE(html.find("<li class=\"event node_failed\">"), std::string::npos);
}

TEST(ReportPage, AFailingRowIsOneAVerdictNames) {
  // A message with a long period that no verdict names is not marked; nor one that a
  // failed verdict's evidence mentions without naming it among its messages.
  CampaignResult r = campaign(Verdict::fail);
  r.scenarios[1].messages[0].period_max_ms = 300;  // TASK, 3 x its cycle time
  r.scenarios[1].criteria[1].evidence = "WHEEL2_STATUS 24.6 % late; TASK fine";
  const std::string html = report_html_text(r);
  const auto table = html.find("id=\"s1-timing\"");
  ASSERT_NE(table, std::string::npos);
  EXPECT_NE(html.find("<tr id=\"s1-msg-WHEEL2_STATUS\" class=\"failing\"", table), std::string::npos);
  EXPECT_NE(html.find("<tr id=\"s1-msg-TASK\" data-detail", table), std::string::npos);
  EXPECT_EQ(html.find("<tr id=\"s1-msg-TASK\" class=\"failing\""), std::string::npos);
  // The row says which verdict names it.
  EXPECT_NE(html.find("title=\"cycle_time FAIL: WHEEL2_STATUS 24.6 % late; TASK fine\"", table), std::string::npos);
}

// Scenario k of `r` alone, as shard k+1 of N writes it into summary.json and merge reads it.
CampaignResult shard_of(const CampaignResult& r, std::size_t k) {
  CampaignResult s = r;
  s.shard = fmt::format("{}/{}", k + 1, r.scenarios.size());
  s.scenarios = {r.scenarios[k]};
  return campaign_from_json(to_json(s), "summary.json");
}

TEST(ReportPage, AMergedPageIsThePageOfOneProcess) {
  for (const Verdict v : {Verdict::fail, Verdict::pass}) {
    const CampaignResult whole = campaign(v);
    const CampaignResult merged = merge_results({shard_of(whole, 1), shard_of(whole, 0)});
    const std::string one = report_html_text(whole), joined = report_html_text(merged);
    EXPECT_EQ(one, joined);
    EXPECT_NE(joined.find("id=\"s1-hist-WHEEL2_STATUS-period\""), std::string::npos);
    EXPECT_NE(joined.find("id=\"s1-signals-1\""), std::string::npos);
    if (v == Verdict::fail) {
      EXPECT_NE(joined.find("0x062  WHEEL2_STATUS  EncoderPulseRate=12 pulses/s"), std::string::npos);
      EXPECT_NE(joined.find("<tr id=\"s1-msg-WHEEL2_STATUS\" class=\"failing\""), std::string::npos);
    }
  }
}

// The verdict table is written a scenario's rows at a time: still one table, its failing
// rows first in campaign order, then the rest in campaign order.
TEST(ReportPage, TheVerdictTableInPiecesListsFailingRowsFirstInCampaignOrder) {
  CampaignResult r = campaign(Verdict::fail);
  ScenarioResult c = r.scenarios[1];
  c.index = 2;
  c.name = "again";
  r.scenarios.push_back(c);
  const std::string html = report_html_text(r);
  const auto begin = html.find("<table class=\"sortable\" id=\"verdicts\">");
  ASSERT_NE(begin, std::string::npos);
  const auto end = html.find("</tbody></table>\n<div class=\"detail\" id=\"verdicts-detail\" hidden></div>\n", begin);
  ASSERT_NE(end, std::string::npos);
  const std::string table = html.substr(begin, end - begin);
  EXPECT_EQ(count(table, "<table"), 1U);
  EXPECT_EQ(count(html, "id=\"verdicts\""), 1U);
  std::vector<std::string> rows;  // "scenario criterion" of each row, in order
  static const std::regex kRow("<tr( class=\"failing\")?[^>]*><td[^>]*>(?:<span class=\"sign\"[^<]*</span> )?<a href=\"#s\\d+\">([^<]+)</a></td><td[^>]*>([^<]*)</td>");
  for (auto it = std::sregex_iterator(table.begin(), table.end(), kRow); it != std::sregex_iterator(); ++it)
    rows.push_back(std::string((*it)[1].matched ? "! " : "") + (*it)[2].str() + " " + (*it)[3].str());
  EXPECT_EQ(rows, (std::vector<std::string>{"! busy cycle_time", "! again cycle_time", "quiet goal_reached",
                                            "busy bus_load_max", "again bus_load_max"}));
}

TEST(ReportPage, TheCertifyPageShowsTheBuildAndEveryAttempt) {
  CampaignResult r = campaign(Verdict::pass);
  EXPECT_EQ(report_html_text(r).find("id=\"certification\""), std::string::npos);
  Certification c;
  c.firmware_path = "/fw/wheel_node";
  c.firmware_sha256 = "0123456789abcdef";
  c.node = 2;
  c.node_name = "WHEEL2";
  c.attempts = {{1, "2026-01-01T00:00:00Z", Verdict::inconclusive, {{"quiet", Verdict::pass}, {"busy", Verdict::inconclusive}}},
                {2, "2026-01-01T00:01:00Z", Verdict::pass, {{"quiet", Verdict::pass}, {"busy", Verdict::pass}}}};
  r.certification = c;
  const std::string html = report_html_text(r);
  EXPECT_NE(html.find("<code id=\"build-sha256\">0123456789abcdef</code>"), std::string::npos);
  EXPECT_NE(html.find("<code id=\"campaign-sha256\">ab12</code>"), std::string::npos);
  const auto attempts = html.find("id=\"attempts\"");
  ASSERT_NE(attempts, std::string::npos);
  EXPECT_NE(html.find("2026-01-01T00:01:00Z", attempts), std::string::npos);
  EXPECT_NE(html.find("busy <span class=\"inconclusive\">INCONCLUSIVE</span>", attempts), std::string::npos);
  // A plot of the period over time per message of WHEEL2 in every scenario, against its
  // cycle time: +- the cycle_time tolerance where the scenario has it (busy: 5 %).
  EXPECT_EQ(count(html, "id=\"s0-cert-WHEEL2_STATUS\""), 1U);
  EXPECT_EQ(count(html, "id=\"s1-cert-WHEEL2_STATUS\""), 1U);
  EXPECT_EQ(html.find("cert-TASK"), std::string::npos);  // sent by another node
  const auto busy = html.find("id=\"s1-cert-WHEEL2_STATUS\"");
  const std::string b = html.substr(busy, html.find("</figure>", busy) - busy);
  EXPECT_NE(b.find(">time since scenario start [s]</text>"), std::string::npos);
  EXPECT_NE(b.find(">period [ms]</text>"), std::string::npos);
  EXPECT_EQ(count(b, "class=\"limit\""), 2U);
  EXPECT_NE(b.find("cycle + 5 % = 10.5 ms"), std::string::npos);
  EXPECT_NE(b.find("cycle - 5 % = 9.5 ms"), std::string::npos);
  EXPECT_EQ(count(b, "class=\"marker fault\""), 1U);  // the injected fault at 5 s
  EXPECT_EQ(b.find("class=\"bar\""), std::string::npos);  // not a histogram
  const auto quiet = html.find("id=\"s0-cert-WHEEL2_STATUS\"");
  const std::string q = html.substr(quiet, html.find("</figure>", quiet) - quiet);
  EXPECT_EQ(count(q, "class=\"limit\""), 1U);  // no cycle_time: the cycle time alone
  EXPECT_NE(q.find("cycle time 10 ms"), std::string::npos);
  expect_links_resolve(html);
}

}  // namespace
}  // namespace hil::bench
