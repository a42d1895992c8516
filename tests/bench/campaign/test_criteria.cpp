#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "bench/campaign/criteria/rough_floor_only_on_rough.hpp"
#include "bench/campaign/criteria/single_supervisor.hpp"

#include "bench/campaign/campaign.hpp"

namespace {

using namespace hil::bench;

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The "Criteria" section of docs/bench.md, up to the next section.
std::string criteria_section() {
  const std::string doc = read_file(AGV_SOURCE_DIR "/docs/bench.md");
  const auto at = doc.find("\n## Criteria\n");
  if (at == std::string::npos) return {};
  const auto end = doc.find("\n## ", at + 1);
  return doc.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

TEST(CriteriaTable, NamesAndKeysAreUniqueAndEveryOneHasItsDocumentation) {
  std::set<std::string_view> names, keys;
  for (const criteria::Criterion* c : criteria::table()) {
    EXPECT_TRUE(names.insert(c->name).second) << c->name;
    if (!c->key.empty()) {
      EXPECT_TRUE(keys.insert(c->key).second) << c->key;
    }
    EXPECT_FALSE(c->doc.empty()) << c->name;
  }
  EXPECT_EQ(criteria::campaign_keys().size(), keys.size());
}

TEST(CriteriaTable, DocsBenchHoldsTheListTheTableGenerates) {
  // docs/bench.md's list of criteria is the table's own text (key, verdict, what it reads,
  // default, documentation), so the doc cannot drift from the code.
  const std::string section = criteria_section();
  ASSERT_FALSE(section.empty()) << "docs/bench.md has no '## Criteria' section";
  const std::string list = criteria::doc_list();
  EXPECT_NE(section.find("\n\n" + list), std::string::npos)
      << "the list of criteria in docs/bench.md is not the table's; put this list there:\n"
      << list;
  for (const criteria::Criterion* c : criteria::table()) {
    const std::string line = c->key.empty() ? fmt::format("- `{}` (", c->name)
                                            : fmt::format("- `{}` (verdict `{}`;", c->key, c->name);
    EXPECT_NE(list.find(line), std::string::npos) << line;
  }
}

TEST(CriteriaTable, DocsCheckFailsForADocThatDriftedFromTheTable) {
  // The check above must be able to fail: a line of the list with other words is not in
  // the section, nor is a key no criterion has.
  std::string drifted = criteria::doc_list();
  drifted.replace(drifted.find(": "), 2, ": in the past, ");
  EXPECT_EQ(criteria_section().find(drifted), std::string::npos);
  EXPECT_EQ(criteria_section().find("- `no_such_criterion`"), std::string::npos);
}

std::string campaign_with_criterion(const std::string& key_and_value) {
  return "campaign: t\nscenarios:\n  - name: s\n    world: {width_m: 10, length_m: 10}\n"
         "    start: {x_m: 1, y_m: 1, yaw_deg: 0}\n    mission: [{wait_s: 1}]\n    criteria:\n      " +
         key_and_value + "\n";
}

TEST(CriteriaTable, TheCampaignReaderAcceptsTheTablesKeys) {
  EXPECT_NO_THROW(parse_campaign(campaign_with_criterion("heartbeats_present: true"), "t.yaml"));
  EXPECT_NO_THROW(parse_campaign(campaign_with_criterion("bus_load_max_pct: 50"), "t.yaml"));
}

TEST(CriteriaTable, TheCampaignReaderRefusesAKeyNotInTheTableAndListsTheTable) {
  try {
    parse_campaign(campaign_with_criterion("bus_lod_max_pct: 50"), "t.yaml");
    FAIL() << "a criterion key outside the table was accepted";
  } catch (const CampaignError& e) {
    ASSERT_EQ(e.errors().size(), 1U);
    std::string list;
    for (const std::string& k : criteria::campaign_keys()) list += (list.empty() ? "" : ", ") + k;
    EXPECT_EQ(e.errors()[0], "t.yaml:8:7: error: scenarios[s].criteria.bus_lod_max_pct: unknown key (expected one of: " +
                                 list + ")");
  }
}

TEST(CriteriaVerdict, OnlyPassIsAPassedResult) {
  using criteria::Verdict;
  EXPECT_TRUE(criteria::to_result(criteria::judge("x", true, 1, 2, "s", "e")).passed());
  EXPECT_FALSE(criteria::to_result(criteria::judge("x", false, 3, 2, "s", "e")).passed());
  criteria::Judgement j = criteria::judge("x", true, 1, 2, "s", "e");
  j.verdict = Verdict::inconclusive;
  EXPECT_FALSE(criteria::to_result(j).passed());
}

}  // namespace

namespace {
using hil::bench::criteria::TaskIssue;
using hil::bench::criteria::measure_supervisors;
using hil::bench::criteria::kHandoverWindowNs;
constexpr std::int64_t kTaskPeriod = 100'000'000;

std::vector<TaskIssue> every_100ms(int node, std::int64_t from_ns, std::int64_t to_ns) {
  std::vector<TaskIssue> v;
  for (std::int64_t t = from_ns; t < to_ns; t += kTaskPeriod) v.push_back({t, node});
  return v;
}
std::vector<TaskIssue> joined(std::vector<TaskIssue> a, const std::vector<TaskIssue>& b) {
  a.insert(a.end(), b.begin(), b.end());
  std::sort(a.begin(), a.end(), [](const TaskIssue& x, const TaskIssue& y) { return x.t_ns < y.t_ns; });
  return a;
}
}  // namespace

TEST(SingleSupervisor, OneIssuerAndAFailoverAfterTheTimeoutPass) {
  EXPECT_EQ(measure_supervisors(every_100ms(1, 0, 10'000'000'000), kTaskPeriod).longest_ns, 0);
  // Node 1 stops at 3 s, node 2 takes over after the heartbeat timeout.
  const auto o = measure_supervisors(joined(every_100ms(1, 0, 3'000'000'000), every_100ms(2, 3'650'000'000, 9'000'000'000)),
                                     kTaskPeriod);
  EXPECT_EQ(o.longest_ns, 0);
  EXPECT_EQ(o.changes, 1);
  EXPECT_EQ(o.issuers, 2);
}

TEST(SingleSupervisor, AHandoverInsideTheWindowPassesAndOneBeyondItFails) {
  // Node 2 leads; node 1 is back and issues from 5.02 s; node 2's last TASK at 5.04 s.
  const auto ok = measure_supervisors(
      joined(every_100ms(2, 40'000'000, 5'100'000'000), every_100ms(1, 5'020'000'000, 9'000'000'000)), kTaskPeriod);
  EXPECT_EQ(ok.longest_ns, 20'000'000);
  EXPECT_LE(ok.longest_ns, kHandoverWindowNs);
  // Node 2 goes on for 200 ms more: beyond the window.
  const auto late = measure_supervisors(
      joined(every_100ms(2, 40'000'000, 5'300'000'000), every_100ms(1, 5'020'000'000, 9'000'000'000)), kTaskPeriod);
  EXPECT_GT(late.longest_ns, kHandoverWindowNs);
}

TEST(SingleSupervisor, ASecondIssuerFailsEvenForOneFrame) {
  const auto both = measure_supervisors(joined(every_100ms(1, 0, 10'000'000'000), every_100ms(8, 4'010'000'000, 10'000'000'000)),
                                        kTaskPeriod);
  EXPECT_GT(both.longest_ns, kHandoverWindowNs);
  EXPECT_EQ(both.first, 1);
  EXPECT_EQ(both.second, 8);
  const auto stray = measure_supervisors(joined(every_100ms(1, 0, 10'000'000'000), {{4'010'000'000, 6}}), kTaskPeriod);
  EXPECT_EQ(stray.longest_ns, kTaskPeriod);
  EXPECT_GT(stray.longest_ns, kHandoverWindowNs);
}

TEST(SingleSupervisor, OnByDefaultAndTurnedOffByTheCampaign) {
  const hil::bench::criteria::Criterion* c = hil::bench::criteria::find("single_supervisor");
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->on_by_default());
  EXPECT_EQ(c->describe(hil::bench::Scenario{}), "true");
  const auto off = parse_campaign(campaign_with_criterion("single_supervisor: false"), "t.yaml");
  EXPECT_TRUE(off.scenarios.at(0).criteria.mentions("single_supervisor"));
  EXPECT_EQ(c->describe(off.scenarios.at(0)), "");
}

namespace {
using hil::bench::criteria::measure_false_rough;
using hil::bench::run::Truth;

// Ground truth every 10 ms for 30 s, with wheels on rough floor from `from_s` to `to_s`.
std::vector<Truth> truth_with_rough(double from_s, double to_s) {
  std::vector<Truth> v;
  for (std::int64_t t = 0; t <= 30'000'000'000; t += 10'000'000) {
    const double s = static_cast<double>(t) / 1e9;
    v.push_back(Truth{t, 0, 0, 0, 0.4, s >= from_s && s < to_s ? 2 : 0, false});
  }
  return v;
}
// IMU_MOTION with RoughFloor=1 every 25 ms from `from_s` to `to_s`.
std::vector<std::int64_t> rough_frames(double from_s, double to_s, std::vector<std::int64_t> v = {}) {
  for (std::int64_t t = static_cast<std::int64_t>(from_s * 1e9); t < static_cast<std::int64_t>(to_s * 1e9);
       t += 25'000'000)
    v.push_back(t);
  return v;
}
}  // namespace

TEST(RoughFloorOnlyOnRough, AFlagRaisedOnRoughFloorAndHeldBeyondItPasses) {
  // On rough floor from 4 s to 9 s; the flag from 4.3 s (the detector's window), held
  // until 10.5 s (its release after a second of quiet motion on smooth floor).
  const auto r = measure_false_rough(rough_frames(4.3, 10.5), truth_with_rough(4.0, 9.0));
  EXPECT_EQ(r.rises, 1);
  EXPECT_EQ(r.false_rises, 0);
  // Raised 0.45 s after the last wheel left the area: still within the window.
  EXPECT_EQ(measure_false_rough(rough_frames(9.45, 11.0), truth_with_rough(4.0, 9.0)).false_rises, 0);
  EXPECT_EQ(measure_false_rough({}, truth_with_rough(4.0, 9.0)).rises, 0);
}

TEST(RoughFloorOnlyOnRough, AFlagRaisedOnSmoothFloorFails) {
  // The rough area crossed from 4 s to 9 s, then two rises on smooth floor (as the homing
  // vehicle's corners of the RF wire gave): both counted, the first named.
  const auto frames = rough_frames(19.86, 24.8, rough_frames(4.3, 10.5));
  const auto r = measure_false_rough(rough_frames(25.5, 26.0, frames), truth_with_rough(4.0, 9.0));
  EXPECT_EQ(r.rises, 3);
  EXPECT_EQ(r.false_rises, 2);
  EXPECT_EQ(r.first_false_ns, 19'860'000'000);
  // 0.6 s after the area: beyond the window.
  EXPECT_EQ(measure_false_rough(rough_frames(9.6, 11.0), truth_with_rough(4.0, 9.0)).false_rises, 1);
}
