#include "bench/campaign/campaign.hpp"

#include <algorithm>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

namespace {

using namespace hil::bench;

const Scenario& by_name(const Campaign& c, const std::string& name) {
  auto it = std::find_if(c.scenarios.begin(), c.scenarios.end(),
                         [&](const Scenario& s) { return s.name == name; });
  if (it == c.scenarios.end()) throw std::runtime_error("no scenario " + name);
  return *it;
}

TEST(Campaign, PaperFileHoldsThePapersCases) {
  const Campaign c = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  EXPECT_EQ(c.name, "paper");
  for (const char* n : {"nominal", "wheels-2-4-down", "wheels-2-3-down", "wheels-3-4-down",
                        "worst-case", "blind-stop-recover", "inertial-down", "slip-patch",
                        "low-battery"}) {
    EXPECT_NO_THROW(by_name(c, n)) << n;
  }
  const Scenario& s24 = by_name(c, "wheels-2-4-down");
  ASSERT_EQ(s24.faults.size(), 2U);
  EXPECT_EQ(s24.faults[0].kind, Fault::Kind::bus_off);
  EXPECT_EQ(s24.faults[0].node, 2);
  EXPECT_EQ(s24.faults[0].at_ns, 1'000'000'000);
  EXPECT_EQ(s24.criteria.no_commands_to, (std::vector<int>{2, 4}));
  // Defaults merged: criteria from defaults plus the scenario's own.
  EXPECT_TRUE(s24.criteria.no_collision);
  ASSERT_TRUE(s24.criteria.goal_reached);
  EXPECT_DOUBLE_EQ(s24.criteria.goal_reached->within_s, 140.0);
  EXPECT_EQ(s24.mission.size(), 3U);
  EXPECT_EQ(s24.seed, 20070101U);
  // The nominal scenario overrides one field of goal_reached only.
  const Scenario& nom = by_name(c, "nominal");
  EXPECT_DOUBLE_EQ(nom.criteria.goal_reached->within_s, 60.0);
  EXPECT_DOUBLE_EQ(nom.criteria.goal_reached->within_m, 0.3);
  EXPECT_EQ(nom.world.obstacles.size(), 3U);
  EXPECT_EQ(nom.world.rf_wire.size(), 3U);
  EXPECT_EQ(nom.duration_ns, 150'000'000'000);
  EXPECT_EQ(nom.laser.baud, 38400U);
  const Scenario& blind = by_name(c, "blind-stop-recover");
  ASSERT_EQ(blind.faults.size(), 2U);
  ASSERT_TRUE(blind.faults[1].until_ns);
  EXPECT_EQ(*blind.faults[1].until_ns, 20'000'000'000);
  const Scenario& inert = by_name(c, "inertial-down");
  EXPECT_DOUBLE_EQ(inert.start.y_m, 1.0);
  EXPECT_EQ(inert.mission.size(), 2U);
}

// Line/column of an error message "FILE:LINE:COL: KEY: ...".
bool has_error(const CampaignError& e, const std::string& where, const std::string& key) {
  for (const auto& m : e.errors()) {
    if (m.find(where) != std::string::npos && m.find(key) != std::string::npos) return true;
  }
  return false;
}

TEST(Campaign, ErrorsNameLineAndKey) {
  const std::string text =
      "campaign: broken\n"                                        // 1
      "scenarios:\n"                                              // 2
      "  - name: a\n"                                             // 3
      "    world: {width_m: 20, length_m: 12}\n"                  // 4
      "    start: {x_m: 1, y_m: 1}\n"                             // 5
      "    mission: [{go_to: [3, 3]}]\n"                          // 6
      "    duraton_s: 10\n"                                       // 7  misspelt key
      "    faults:\n"                                             // 8
      "      - {kind: bus_off, node: 9, at_s: 1}\n"               // 9  node out of range
      "      - {kind: meteor, at_s: 2}\n"                         // 10 unknown fault
      "      - {kind: frame_corruption, rate: fast, at_s: 1}\n"   // 11 not a number
      "    criteria:\n"                                           // 12
      "      no_collision: maybe\n";                              // 13 not a bool
  try {
    parse_campaign(text, "broken.yaml");
    FAIL() << "no error reported";
  } catch (const CampaignError& e) {
    EXPECT_TRUE(has_error(e, "broken.yaml:7:5:", "duraton_s")) << e.what();
    EXPECT_TRUE(has_error(e, "broken.yaml:9:", "faults[0].node")) << e.what();
    EXPECT_TRUE(has_error(e, "broken.yaml:10:", "faults[1].kind")) << e.what();
    EXPECT_TRUE(has_error(e, "broken.yaml:11:", "faults[2].rate")) << e.what();
    EXPECT_TRUE(has_error(e, "broken.yaml:13:", "no_collision")) << e.what();
    EXPECT_EQ(e.errors().size(), 5U) << e.what();
  }
}

TEST(Campaign, SyntaxErrorIsLocated) {
  try {
    parse_campaign("campaign: x\nscenarios: [\n  {name: a,\n", "s.yaml");
    FAIL();
  } catch (const CampaignError& e) {
    ASSERT_EQ(e.errors().size(), 1U);
    EXPECT_NE(e.errors()[0].find("s.yaml:"), std::string::npos);
    EXPECT_NE(e.errors()[0].find("YAML syntax"), std::string::npos);
  }
}

// Scenario names name folders: the safe set passes, anything that could leave --out, hide
// or pass the length fails, with the name's own location.
TEST(Campaign, ScenarioNamesAreSafeFolderNames) {
  for (const std::string& ok : std::initializer_list<std::string>{"nominal", "wheels-2-4-down", "a.b_c-1", "9", std::string(kMaxScenarioNameChars, 'x')}) {
    EXPECT_EQ(scenario_name_problem(ok), "") << ok;
  }
  for (const std::string& bad : std::initializer_list<std::string>{"", ".", "..", "../x", "a/b", ".hidden", "-rf", "_x", "a b", "a\\b", "a\nb", "ü",
                                std::string(kMaxScenarioNameChars + 1, 'x')}) {
    EXPECT_NE(scenario_name_problem(bad), "") << bad;
  }
  const std::string file =
      "campaign: x\ndefaults:\n  world: {width_m: 20, length_m: 12}\n  start: {x_m: 2.0, y_m: 3.0}\n"
      "  mission: [{go_to: [9.0, 3.0]}]\nscenarios:\n  - name: good\n  - name: ../../../x\n";
  try {
    parse_campaign(file, "n.yaml");
    FAIL() << "a path as a scenario name was accepted";
  } catch (const CampaignError& e) {
    ASSERT_EQ(e.errors().size(), 1U) << e.what();
    EXPECT_EQ(e.errors()[0].rfind("n.yaml:8:11: error: scenarios[1].name: '.' at character 1 is not allowed", 0), 0U)
        << e.errors()[0];
  }
}

TEST(Campaign, MissingRequiredKeysAndBadReferences) {
  const std::string text =
      "campaign: c\n"
      "defaults:\n"
      "  world: {width_m: 20, length_m: 12}\n"
      "  start: {x_m: 1, y_m: 1, yaw_deg: 90}\n"
      "scenarios:\n"
      "  - name: a\n"                                             // 6: no mission
      "  - name: a\n"                                             // 7: duplicate
      "    mission: [{go_to: [1, 2]}]\n"
      "    nodes: {absent: [3]}\n"
      "    faults: [{kind: node_crash, node: 3, at_s: 1, until_s: 0.5}]\n";  // 10
  try {
    parse_campaign(text, "c.yaml");
    FAIL();
  } catch (const CampaignError& e) {
    EXPECT_TRUE(has_error(e, "c.yaml:6:", "mission")) << e.what();
    EXPECT_TRUE(has_error(e, "c.yaml:7:", "duplicate")) << e.what();
    EXPECT_TRUE(has_error(e, "c.yaml:10:", "until_s")) << e.what();
    EXPECT_TRUE(has_error(e, "c.yaml:10:", "not emulated")) << e.what();
  }
}

TEST(Campaign, ValidMinimalFileAndUnits) {
  const Campaign c = parse_campaign(
      "campaign: m\n"
      "scenarios:\n"
      "  - name: only\n"
      "    world: {width_m: 5, length_m: 5}\n"
      "    start: {x_m: 1, y_m: 2, yaw_deg: 90}\n"
      "    mission: [{go_to: {x_m: 3, y_m: 4}, speed_m_s: 0.2}, {wait_s: 1.5}, {home: true}]\n"
      "    nodes: {external: [3], absent: [8]}\n"
      "    duration_s: 2.5\n",
      "m.yaml");
  ASSERT_EQ(c.scenarios.size(), 1U);
  const Scenario& s = c.scenarios[0];
  EXPECT_NEAR(s.start.yaw_rad, std::numbers::pi / 2, 1e-12);  // 90 deg
  EXPECT_EQ(s.duration_ns, 2'500'000'000);
  EXPECT_EQ(s.nodes[2], NodeMode::external);
  EXPECT_EQ(s.nodes[7], NodeMode::absent);
  EXPECT_EQ(s.nodes[0], NodeMode::emulated);
  ASSERT_EQ(s.mission.size(), 3U);
  EXPECT_EQ(s.mission[1].kind, Task::Kind::wait);
  EXPECT_DOUBLE_EQ(s.mission[1].wait_s, 1.5);
  EXPECT_EQ(s.mission[2].kind, Task::Kind::home);
  EXPECT_DOUBLE_EQ(s.mission[0].target.y_m, 4.0);
}

}  // namespace

namespace hil::bench {
namespace {

TEST(Campaign, ExternalNodeAsAProcessAndCertificationCriteria) {
  const Campaign c = parse_campaign(
      "campaign: m\n"
      "scenarios:\n"
      "  - name: only\n"
      "    world: {width_m: 5, length_m: 5}\n"
      "    start: {x_m: 1, y_m: 2}\n"
      "    mission: [{go_to: [3, 2]}]\n"
      "    nodes: {external: {2: {process: [fw, --node, '{node}', --bus, '{bus}'], restart: true}}, absent: [8]}\n"
      "    criteria: {cycle_time_tolerance_pct: 5, heartbeats_present: true}\n",
      "m.yaml");
  const Scenario& s = c.scenarios.at(0);
  EXPECT_EQ(s.nodes[1], NodeMode::external);
  EXPECT_EQ(s.nodes[7], NodeMode::absent);
  ASSERT_TRUE(s.processes[1].has_value());
  EXPECT_FALSE(s.processes[0].has_value());
  EXPECT_EQ(s.processes[1]->argv, (std::vector<std::string>{"fw", "--node", "{node}", "--bus", "{bus}"}));
  EXPECT_TRUE(s.processes[1]->restart);
  EXPECT_EQ(s.criteria.cycle_time_tolerance_pct, 5.0);
  EXPECT_TRUE(s.criteria.heartbeats_present);
}

TEST(Campaign, ExternalProcessErrorsAreLocated) {
  try {
    parse_campaign(
        "campaign: m\n"
        "scenarios:\n"
        "  - name: only\n"
        "    world: {width_m: 5, length_m: 5}\n"
        "    start: {x_m: 1, y_m: 2}\n"
        "    mission: [{go_to: [3, 2]}]\n"
        "    nodes:\n"
        "      external: {9: {process: [fw]}, 2: {process: [], restrat: true}}\n",
        "m.yaml");
    FAIL() << "no error";
  } catch (const CampaignError& e) {
    const std::string all = e.what();
    EXPECT_NE(all.find("m.yaml:8:18: error: scenarios[only].nodes.external: 9 is out of range"), std::string::npos) << all;
    EXPECT_NE(all.find("restrat: unknown key"), std::string::npos) << all;
    EXPECT_NE(all.find("external.2.process: expected a non-empty list"), std::string::npos) << all;
  }
}

TEST(Campaign, ExternalNodeOnSocketCan) {
  const Campaign c = parse_campaign(
      "campaign: m\n"
      "scenarios:\n"
      "  - name: only\n"
      "    world: {width_m: 5, length_m: 5}\n"
      "    start: {x_m: 1, y_m: 2}\n"
      "    mission: [{go_to: [3, 2]}]\n"
      "    nodes:\n"
      "      external:\n"
      "        1: socketcan:can0\n"
      "        3: {socketcan: can1, io: socketcan:vcan0, io_period_ms: 2}\n"
      "        8: socketcan:can2\n",
      "m.yaml");
  const Scenario& s = c.scenarios.at(0);
  for (std::size_t i : {0U, 2U, 7U}) {
    EXPECT_EQ(s.nodes[i], NodeMode::external) << i;
    EXPECT_TRUE(s.played_outside(i)) << i;
    EXPECT_FALSE(s.processes[i].has_value()) << i;
  }
  EXPECT_FALSE(s.played_outside(1));
  ASSERT_TRUE(s.interfaces[0] && s.interfaces[2] && s.interfaces[7]);
  // A wheel node's I/O shares its bus unless told otherwise; the bench picks the period.
  EXPECT_EQ(s.interfaces[0]->bus, "can0");
  EXPECT_EQ(s.interfaces[0]->io, "can0");
  EXPECT_EQ(s.interfaces[0]->io_period_ns, 0);
  EXPECT_EQ(s.interfaces[2]->bus, "can1");
  EXPECT_EQ(s.interfaces[2]->io, "vcan0");
  EXPECT_EQ(s.interfaces[2]->io_period_ns, 2'000'000);
  // Node 8 (ultrasonic) has no plant I/O on CAN.
  EXPECT_EQ(s.interfaces[7]->bus, "can2");
  EXPECT_TRUE(s.interfaces[7]->io.empty());
}

TEST(Campaign, ExternalSocketCanErrorsAreLocated) {
  try {
    parse_campaign(
        "campaign: m\n"
        "scenarios:\n"
        "  - name: only\n"
        "    world: {width_m: 5, length_m: 5}\n"
        "    start: {x_m: 1, y_m: 2}\n"
        "    mission: [{go_to: [3, 2]}]\n"
        "    nodes:\n"
        "      external:\n"
        "        1: can0\n"
        "        2: socketcan:a/b\n"
        "        3: {socketcan: can1, io: socketcan:vcan0}\n"
        "        4: {socketcan: can4, io: vcan0}\n"
        "        5: {socketcan: can3, io: socketcan:vcan0}\n"
        "        6: {socketcan: can1}\n",
        "m.yaml");
    FAIL() << "no error";
  } catch (const CampaignError& e) {
    const std::string all = e.what();
    EXPECT_NE(all.find("m.yaml:9:12: error: scenarios[only].nodes.external.1: expected socketcan:IFACE"), std::string::npos) << all;
    EXPECT_NE(all.find("m.yaml:10:12: error: scenarios[only].nodes.external.2: expected socketcan:IFACE"), std::string::npos) << all;
    EXPECT_NE(all.find("external.4.io: expected socketcan:IFACE"), std::string::npos) << all;
    EXPECT_NE(all.find("external.5.io: only wheel nodes (1-4) have plant I/O"), std::string::npos) << all;
    EXPECT_NE(all.find("m.yaml:14:12: error: scenarios[only].nodes.external.6: node 3 is on can1 too: one external node per interface"), std::string::npos) << all;
  }
}

// plot_signals: the defaults when none are named, the file's own (from defaults or the
// scenario) otherwise; each checked against the catalogue before a run.
TEST(Campaign, PlotSignalsDefaultOrNamedAndCheckedAgainstTheCatalogue) {
  const can::Database dbc = can::load_dbc(AGV_FIXTURES_DIR "/agv.dbc");
  const Campaign paper = load_campaign(AGV_FIXTURES_DIR "/campaigns/paper.yaml");
  const auto defaults = plot_signals_of(paper.scenarios.front());
  ASSERT_EQ(defaults.size(), 7U);
  EXPECT_EQ(defaults[0].message, "WHEEL1_STATUS");
  EXPECT_EQ(defaults[4].signal, "NoLoadVoltage");
  EXPECT_TRUE(check_plot_signals(paper, dbc).empty());

  const Campaign named = load_campaign(AGV_FIXTURES_DIR "/campaigns/report-failing.yaml");
  const auto own = plot_signals_of(named.scenarios.back());
  ASSERT_EQ(own.size(), 6U);
  EXPECT_EQ(own[2].message, "WHEEL1_CMD");
  EXPECT_EQ(own[2].signal, "TargetSpeed");
  EXPECT_GT(own[2].line, 0);
  EXPECT_TRUE(check_plot_signals(named, dbc).empty());

  const std::string text = R"(campaign: x
defaults:
  world: {width_m: 20, length_m: 12}
  start: {x_m: 2.0, y_m: 3.0, yaw_deg: 0}
  mission:
    - {go_to: [9.0, 3.0], speed_m_s: 0.5}
scenarios:
  - name: a
    plot_signals: [TASK.Task, NOPE.Task, TASK.Nope]
)";
  Campaign bad = parse_campaign(text, "x.yaml");
  bad.path = "x.yaml";
  const auto errors = check_plot_signals(bad, dbc);
  ASSERT_EQ(errors.size(), 2U);
  EXPECT_EQ(errors[0], "x.yaml:9:31: error: scenarios[a].plot_signals: the catalogue has no message 'NOPE'");
  EXPECT_EQ(errors[1], "x.yaml:9:42: error: scenarios[a].plot_signals: message TASK has no signal 'Nope'");
  try {
    parse_campaign("campaign: x\nscenarios:\n  - name: a\n    plot_signals: TASK.Task\n", "y.yaml");
    ADD_FAILURE() << "a scalar plot_signals was accepted";
  } catch (const CampaignError& e) {
    bool found = false;
    for (const auto& err : e.errors()) found = found || err.find("plot_signals: expected a list of MESSAGE.Signal names") != std::string::npos;
    EXPECT_TRUE(found) << e.what();
  }
}

}  // namespace
}  // namespace hil::bench
