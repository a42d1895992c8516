#include "bench/campaign/campaign.hpp"
#include "bench/campaign/criteria/criterion.hpp"
#include "bench/campaign/criteria/table.hpp"

#include <algorithm>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace {

using namespace hil::bench;

const Scenario& by_name(const Campaign& c, const std::string& name) {
  auto it = std::find_if(c.scenarios.begin(), c.scenarios.end(),
                         [&](const Scenario& s) { return s.name == name; });
  if (it == c.scenarios.end()) throw std::runtime_error("no scenario " + name);
  return *it;
}

// The setting of criterion `key` in the scenario as its unit writes it; "" when not judged.
std::string setting_of(const Scenario& s, std::string_view key) {
  const criteria::Criterion* c = criteria::find(key);
  if (c == nullptr) throw std::runtime_error("no criterion " + std::string(key));
  return c->describe(s);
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
  EXPECT_EQ(setting_of(s24, "no_commands_to"), "[2, 4]");
  // Defaults merged: criteria from defaults plus the scenario's own.
  EXPECT_EQ(setting_of(s24, "no_collision"), "true");
  EXPECT_EQ(setting_of(s24, "goal_reached"), "{at: the last target, within_m: 0.5, within_s: 140}");
  EXPECT_EQ(s24.mission.size(), 3U);
  EXPECT_EQ(s24.seed, 20070101U);
  // The nominal scenario overrides one field of goal_reached only.
  const Scenario& nom = by_name(c, "nominal");
  EXPECT_EQ(setting_of(nom, "goal_reached"), "{at: the last target, within_m: 0.3, within_s: 60}");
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
  ASSERT_NE(s.criteria.find<double>("cycle_time_tolerance_pct"), nullptr);
  EXPECT_EQ(*s.criteria.find<double>("cycle_time_tolerance_pct"), 5.0);
  EXPECT_EQ(setting_of(s, "heartbeats_present"), "true");
  EXPECT_EQ(setting_of(s, "no_collision"), "");  // not asked for
  EXPECT_EQ(setting_of(s, "single_supervisor"), "true");  // on by default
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
    // Node 6 beside node 3 on can1 is no error: several real nodes share an interface
    // (bench/campaign/senders.hpp tells their frames apart).
    EXPECT_EQ(all.find("external.6"), std::string::npos) << all;
  }
}

// The binomial bound, on cases worked by hand: 10 frames hit with probability 1/2 each:
// P(X > 9) = 1/1024 = 0.000977, P(X > 8) = 11/1024 = 0.0107; P(X > 10) = 0.
TEST(Campaign, CorruptedFramesBoundIsTheBinomialQuantile) {
  EXPECT_EQ(corrupted_frames_bound(10, 0.5, 1e-3), 9);
  EXPECT_EQ(corrupted_frames_bound(10, 0.5, 0.011), 8);
  EXPECT_EQ(corrupted_frames_bound(10, 0.5, 1e-4), 10);
  EXPECT_EQ(corrupted_frames_bound(2660, 0.0, 1e-9), 0);
  EXPECT_EQ(corrupted_frames_bound(2660, 1.0, 1e-9), 2660);
  // 2660 frames at p = 0.01 (mean 26.6): the bound against a sum of the terms by the
  // recurrence pmf(j + 1) = pmf(j) (n - j) / (j + 1) p / (1 - p), not the log-gamma form.
  const std::int64_t n = 2660;
  const double p = 0.01;
  const std::int64_t k = corrupted_frames_bound(n, p, 1e-9);
  std::vector<double> pmf(static_cast<std::size_t>(n) + 1);
  pmf[0] = std::pow(1 - p, static_cast<double>(n));
  for (std::int64_t j = 0; j < n; ++j)
    pmf[static_cast<std::size_t>(j + 1)] = pmf[static_cast<std::size_t>(j)] * static_cast<double>(n - j) / static_cast<double>(j + 1) * p / (1 - p);
  auto above = [&](std::int64_t x) {
    double t = 0;
    for (std::int64_t j = n; j > x; --j) t += pmf[static_cast<std::size_t>(j)];
    return t;
  };
  EXPECT_LE(above(k), 1e-9);
  EXPECT_GT(above(k - 1), 1e-9);
  EXPECT_GT(k, 27);   // well above the mean
  EXPECT_LT(k, 100);
  EXPECT_THROW(corrupted_frames_bound(10, 1.5, 1e-9), std::invalid_argument);
  EXPECT_THROW(corrupted_frames_bound(10, 0.5, 0.0), std::invalid_argument);
}

TEST(Campaign, InjectedErrorsBecomeTheErrorModel) {
  const Campaign c = parse_campaign(
      "campaign: m\n"
      "defaults: {world: {width_m: 5, length_m: 5}, start: {x_m: 1, y_m: 2}, mission: [{go_to: [3, 2]}]}\n"
      "scenarios:\n"
      "  - name: clean\n"
      "  - name: off\n"
      "    faults: [{kind: bus_off, node: 2, at_s: 1}, {kind: bus_off, node: 3, at_s: 1}]\n"
      "  - name: noisy\n"
      "    faults: [{kind: frame_corruption, rate: 0.004, at_s: 1}, {kind: frame_corruption, rate: 0.006, at_s: 2},\n"
      "             {kind: bus_off, node: 4, at_s: 1}]\n"
      "    criteria: {response_within_rta: {exceedance: 1e-6, window_s: 0.5}}\n"
      "  - name: judged\n"
      "    criteria: {response_within_rta: true}\n",
      "m.yaml");
  EXPECT_FALSE(injected_error_model(c.scenarios[0]).any());
  EXPECT_EQ(injected_error_model(c.scenarios[1]).burst, 64);
  EXPECT_EQ(injected_error_model(c.scenarios[1]).interval_ns, 0);
  // The rates add up (0.01); 1 s at 125 kbit/s holds at most floor(1e9 / 376000) + 1 = 2660
  // frames of 47 bits.
  const auto noisy = injected_error_model(c.scenarios[2]);
  const std::int64_t k = corrupted_frames_bound(2660, 0.01, 1e-9);
  EXPECT_EQ(noisy.burst, 32 + k);
  EXPECT_DOUBLE_EQ(noisy.interval_ns, 1e9 / static_cast<double>(k));
  // The criterion's own window and exceedance: 0.5 s holds 1330 frames.
  EXPECT_EQ(setting_of(c.scenarios[2], "response_within_rta"), "{errors: true, exceedance: 1e-06, window_s: 0.5}");
  const auto half = injected_error_model(c.scenarios[2], {1e-6, 0.5e9, 125'000});
  EXPECT_EQ(half.burst, 32 + corrupted_frames_bound(1330, 0.01, 1e-6));
  EXPECT_EQ(setting_of(c.scenarios[0], "response_within_rta"), "");
  EXPECT_EQ(setting_of(c.scenarios[3], "response_within_rta"), "{errors: true, exceedance: 1e-09, window_s: 1}");
}

TEST(Campaign, ResponseWithinRtaErrorsAreLocated) {
  try {
    parse_campaign(
        "campaign: m\n"
        "defaults: {world: {width_m: 5, length_m: 5}, start: {x_m: 1, y_m: 2}, mission: [{go_to: [3, 2]}]}\n"
        "scenarios:\n"
        "  - name: a\n"
        "    criteria: {response_within_rta: {errors: maybe, exceedance: 2}}\n"
        "  - name: b\n"
        "    criteria: {response_within_rta: {window: 1}}\n",
        "m.yaml");
    FAIL() << "no error";
  } catch (const CampaignError& e) {
    const std::string all = e.what();
    EXPECT_NE(all.find("scenarios[a].criteria.response_within_rta.errors"), std::string::npos) << all;
    EXPECT_NE(all.find("scenarios[a].criteria.response_within_rta.exceedance"), std::string::npos) << all;
    EXPECT_NE(all.find("scenarios[b].criteria.response_within_rta"), std::string::npos) << all;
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
  EXPECT_EQ(errors[0], "x.yaml:9:31: error: scenarios[a].plot_signals: unknown message 'NOPE'");
  EXPECT_EQ(errors[1], "x.yaml:9:42: error: scenarios[a].plot_signals: message TASK has no signal 'Nope'");
  // The resolver cananalyze's requirements use: the nearest name when one is near.
  std::string near = text;
  near.replace(near.find("TASK.Nope]"), 10, "TASK.Nope, TASK.Tsk]");
  Campaign slip = parse_campaign(near, "x.yaml");
  slip.path = "x.yaml";
  const auto slips = check_plot_signals(slip, dbc);
  ASSERT_EQ(slips.size(), 3U);
  EXPECT_EQ(slips[2], "x.yaml:9:53: error: scenarios[a].plot_signals: message TASK has no signal 'Tsk' (did you mean Task?)");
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
