// Requirement files: parsing with located errors, and verdicts against hand-built traces.

#include "analyzer/requirements.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "can/frame_length.hpp"

namespace hil::analyzer {
namespace {

constexpr TimeNs kMs = 1'000'000;

const Check* find(const std::vector<Check>& checks, const std::string& name) {
  for (const Check& c : checks)
    if (c.name == name) return &c;
  return nullptr;
}

std::string error_of(const std::string& text) {
  try {
    parse_requirements(text, "req.yaml");
  } catch (const RequirementsError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Requirements, ParsesEveryKey) {
  const Requirements r = parse_requirements(R"(
bus:
  load_mean_max: 0.5
  load_peak_max:
    - {window_ms: 100, max: 0.7}
errors:
  error_frames_max: 0
  bus_errors_max: 2
  bus_off_max: 0
  bus_off_duration_max_ms: 100
ids:
  - id: 0x101
    cycle_ms: 10
    jitter_std_max_us: 200
    latency_max_us: 2000
    within_rta_bound: true
  - id: 0x18FF0001
    extended: true
    missed_max: 1
all_ids:
  gap_max_ms: 50
)", "req.yaml");
  ASSERT_TRUE(r.load_mean_max);
  EXPECT_DOUBLE_EQ(r.load_mean_max->value, 0.5);
  EXPECT_EQ(r.load_mean_max->mark.line, 3);  // line 1 is the empty line after R"(
  ASSERT_EQ(r.load_peak_max.size(), 1U);
  EXPECT_EQ(r.load_peak_max[0].window_ns, 100 * kMs);
  EXPECT_DOUBLE_EQ(r.bus_errors_max->value, 2);
  ASSERT_EQ(r.ids.size(), 2U);
  EXPECT_EQ(r.ids[0].id, 0x101U);
  EXPECT_TRUE(r.ids[0].limits.within_rta_bound.has_value());
  EXPECT_EQ(r.ids[1].id, 0x18FF0001U);
  EXPECT_TRUE(r.ids[1].extended);
  ASSERT_TRUE(r.all_ids && r.all_ids->gap_max_ms);
}

TEST(Requirements, ErrorsNameFileLineColumnAndKey) {
  // "laod_peak_max" sits on line 3, column 3 (1-based).
  EXPECT_EQ(error_of("bus:\n  load_mean_max: 0.5\n  laod_peak_max: 1\n").rfind(
                "req.yaml:3:3: error: unknown key 'laod_peak_max' in bus", 0),
            0U);
  const std::string type = error_of("ids:\n  - id: 0x101\n    latency_max_us: fast\n");
  EXPECT_NE(type.find("req.yaml:3:21: error: 'latency_max_us' expects a number, found 'fast'"), std::string::npos) << type;
  const std::string syntax = error_of("bus:\n  load_mean_max: [0.5\n");
  EXPECT_EQ(syntax.rfind("req.yaml:", 0), 0U) << syntax;
  EXPECT_NE(syntax.find("error:"), std::string::npos);
  EXPECT_NE(error_of("ids:\n  - latency_max_us: 5\n").find("needs an 'id'"), std::string::npos);
  EXPECT_NE(error_of("ids:\n  - id: 0x800\n").find("does not fit 11 bits"), std::string::npos);
  EXPECT_NE(error_of("ids:\n  - id: 0x1\n  - id: 1\n").find("listed twice"), std::string::npos);
  EXPECT_NE(error_of("bus:\n  load_mean_max: -1\n").find("non-negative"), std::string::npos);
  EXPECT_NE(error_of("- 1\n").find("mapping"), std::string::npos);
  EXPECT_NE(error_of("ids:\n  - id: zz\n").find("req.yaml:2:9:"), std::string::npos);
}

TEST(Requirements, FixtureFilesLoadOrFailWithLocation) {
  const std::string dir = std::string(AGV_FIXTURES_DIR) + "/requirements/";
  EXPECT_NO_THROW(load_requirements(dir + "agv.yaml"));
  try {
    load_requirements(dir + "bad_unknown_key.yaml");
    FAIL() << "expected an error";
  } catch (const RequirementsError& e) {
    EXPECT_NE(std::string(e.what()).find("bad_unknown_key.yaml:3:3: error: unknown key 'laod_peak_max'"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(load_requirements(dir + "bad_type.yaml"), RequirementsError);
  EXPECT_THROW(load_requirements(dir + "bad_syntax.yaml"), RequirementsError);
  try {
    load_requirements(dir + "does_not_exist.yaml");
    FAIL() << "expected an error";
  } catch (const RequirementsError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open: No such file or directory"), std::string::npos);
  }
}

// ID 0x101 ends at 0, 10, 20, 31 ms: periods 10, 10, 11 ms, mean 31/3 ms, deviations
// -1/3, -1/3, +2/3 ms, population std sqrt((1/9 + 1/9 + 4/9) / 3) = sqrt(2/9) ms
// = 471.4 us; peak-to-peak 1 ms; longest gap 11 ms; with cycle 10 ms nothing missed.
TEST(Requirements, VerdictsWithMeasuredValueAndLimit) {
  const Requirements req = parse_requirements(R"(
bus:
  load_mean_max: 0.5
errors:
  error_frames_max: 0
ids:
  - id: 0x101
    cycle_ms: 10
    jitter_std_max_us: 500
    jitter_pp_max_us: 900
    gap_max_ms: 10.5
    missed_max: 0
    within_rta_bound: true
  - id: 0x102
    latency_max_us: 100
)", "req.yaml");
  MetricsEngine engine;
  apply_cycle_times(req, engine);
  const can::Frame f = can::Frame::make_data(0x101, std::vector<std::uint8_t>{1, 2});
  for (TimeNs t : {0, 10, 20, 31}) {
    Record r;
    r.frame.frame = f;
    r.frame.time_ns = t * kMs;
    engine.add(r);
  }
  const Metrics m = engine.finish();
  const std::vector<Check> checks = evaluate(req, m, nullptr);
  ASSERT_EQ(checks.size(), 8U);

  EXPECT_TRUE(find(checks, "bus.load_mean")->passed);
  EXPECT_TRUE(find(checks, "errors.error_frames")->passed);
  const Check* std_check = find(checks, "id.0x101.jitter_std_max");
  ASSERT_NE(std_check, nullptr);
  EXPECT_TRUE(std_check->passed);
  EXPECT_NEAR(*std_check->measured, std::sqrt(2.0 / 9.0) * 1000.0, 1e-6);
  EXPECT_EQ(std_check->unit, "us");
  EXPECT_EQ(std_check->mark.line, 9);
  const Check* pp = find(checks, "id.0x101.jitter_pp_max");
  EXPECT_FALSE(pp->passed);
  EXPECT_DOUBLE_EQ(*pp->measured, 1000.0);
  EXPECT_DOUBLE_EQ(pp->limit, 900.0);
  EXPECT_EQ(pp->detail, "period peak-to-peak 1000 us > limit 900 us");
  EXPECT_FALSE(find(checks, "id.0x101.gap_max")->passed);
  EXPECT_DOUBLE_EQ(*find(checks, "id.0x101.gap_max")->measured, 11.0);
  EXPECT_TRUE(find(checks, "id.0x101.missed_max")->passed);
  const Check* rta = find(checks, "id.0x101.within_rta_bound");
  EXPECT_FALSE(rta->passed);
  EXPECT_FALSE(rta->measured.has_value());
  EXPECT_NE(rta->detail.find("no DBC given"), std::string::npos);
  const Check* absent = find(checks, "id.0x102.present");
  ASSERT_NE(absent, nullptr);
  EXPECT_FALSE(absent->passed);

  // With the RTA of the one-message set {0x101, 2 bytes, 10 ms}: C = 75 bits = 600 us,
  // no blocking or interference, R = 600 us. The estimated response of a frame after an
  // idle bus is its own SOF..end, (L - 3) x 8 us <= 72 x 8 = 576 us: within the bound.
  RtaMessage msg;
  msg.id = 0x101;
  msg.data_bytes = 2;
  msg.period_ns = 10 * kMs;
  const RtaReport report = analyse({msg});
  ASSERT_EQ(report.results[0].response_ns, 600'000);
  const std::vector<Check> with_rta = evaluate(req, m, &report);
  const Check* bound = find(with_rta, "id.0x101.within_rta_bound");
  EXPECT_TRUE(bound->passed) << bound->detail;
  EXPECT_DOUBLE_EQ(bound->limit, 600.0);
}


TEST(Requirements, RtaSectionParsesOrFailsWithLocation) {
  const Requirements r = parse_requirements(R"(rta:
  errors: {burst: 2, interval_ms: 10, error_frame_bits: 29}
  messages:
    - {id: 0x010, min_interval_ms: 20, jitter_us: 100, deadline_ms: 5}
  nodes:
    - {node: WHEEL1, tx_buffers: 3, policy: buffer-order, abort: false, txp_by_id: false}
  estimate_over_bound: fail
)", "req.yaml", nullptr, RequirementsUse::rta_inputs);
  EXPECT_EQ(r.rta.errors.burst, 2);
  EXPECT_DOUBLE_EQ(r.rta.errors.interval_ns, 10e6);
  EXPECT_EQ(r.rta.errors.error_frame_bits, 29);
  ASSERT_EQ(r.rta.messages.size(), 1U);
  EXPECT_DOUBLE_EQ(*r.rta.messages[0].min_interval_ns, 20e6);
  EXPECT_DOUBLE_EQ(*r.rta.messages[0].jitter_ns, 100e3);
  EXPECT_DOUBLE_EQ(*r.rta.messages[0].deadline_ns, 5e6);
  ASSERT_EQ(r.rta.nodes.size(), 1U);
  EXPECT_EQ(r.rta.nodes[0].node, "WHEEL1");
  EXPECT_EQ(r.rta.nodes[0].policy, QueuePolicy::buffer_order);
  EXPECT_FALSE(r.rta.nodes[0].abort);
  EXPECT_FALSE(r.rta.nodes[0].txp_by_id);
  EXPECT_TRUE(r.rta.estimate_over_bound_fails);

  EXPECT_EQ(error_of("rta:\n  nodes:\n    - {node: A, policy: lifo}\n"),
            "req.yaml:3:25: error: 'policy' expects priority, fifo or buffer-order, found 'lifo'");
  EXPECT_EQ(error_of("rta:\n  errors: {burst: 1.5}\n"), "req.yaml:2:19: error: 'burst' expects an integer 0..1000");
  EXPECT_EQ(error_of("rta:\n  messages:\n    - {id: 0x10, min_interval_ms: 0}\n"),
            "req.yaml:3:35: error: 'min_interval_ms' must be positive");
  EXPECT_EQ(error_of("rta:\n  estimate_over_bound: maybe\n"),
            "req.yaml:2:24: error: 'estimate_over_bound' expects warn or fail, found 'maybe'");
  EXPECT_EQ(error_of("rta:\n  nodes:\n    - {node: A}\n    - {node: A}\n"), "req.yaml:4:7: error: node 'A' is listed twice");
}

namespace {
// Node 1 sends 0x042, 0x043, 0x044, 0x041 back to back (8 zero bytes each); `exact` gives
// the records queue times (0x041 queued at 0.5 ms, after 0x042 started).
Metrics node1_trace(bool exact) {
  MetricsEngine engine;
  const std::uint8_t zeros[8] = {};
  TimeNs sof = 0;
  for (std::uint32_t id : {0x042U, 0x043U, 0x044U, 0x041U}) {
    Record r;
    r.frame.frame = can::Frame::make_data(id, zeros);
    const int bits = can::frame_bits_exact(r.frame.frame);
    r.frame.time_ns = sof + (bits - 3) * 8'000;
    if (exact) {
      r.queued_ns = id == 0x041 ? 500'000 : 0;
      r.sof_ns = sof;
      r.node = 1;
    }
    engine.add(r);
    sof += bits * 8'000;
  }
  return engine.finish();
}

RtaReport node1_rta() {
  std::vector<RtaMessage> set;
  for (std::uint32_t id : {0x041U, 0x042U, 0x043U, 0x044U}) {
    RtaMessage m;
    m.id = id;
    m.period_ns = 25e6;
    set.push_back(m);
  }
  return analyse(set);  // 0x041: B + C = 2160 us
}
}  // namespace

// A measured (exact) response above the bound fails and names the frames of its own node
// that went first; an estimated one is a warning unless the requirements ask for a failure.
TEST(Requirements, OverTheBoundExactFailsEstimateWarns) {
  const RtaReport rta = node1_rta();
  ASSERT_EQ(rta.find(0x041)->response_ns, 2'160'000);
  const Requirements req = parse_requirements("ids:\n  - {id: 0x041, within_rta_bound: true}\n", "req.yaml");

  const std::vector<Check> exact = evaluate(req, node1_trace(true), &rta);
  const Check* e = find(exact, "id.0x041.within_rta_bound");
  ASSERT_NE(e, nullptr);
  EXPECT_FALSE(e->passed);
  EXPECT_FALSE(e->warning);
  EXPECT_FALSE(e->estimated);
  EXPECT_NE(e->detail.find("0x041 waited behind 0x043, 0x044 of node 1"), std::string::npos) << e->detail;

  const std::vector<Check> estimated = evaluate(req, node1_trace(false), &rta);
  const Check* w = find(estimated, "id.0x041.within_rta_bound");
  ASSERT_NE(w, nullptr);
  ASSERT_TRUE(w->measured);
  EXPECT_GT(*w->measured, 2160.0);
  EXPECT_TRUE(w->passed);
  EXPECT_TRUE(w->warning);
  EXPECT_TRUE(w->estimated);
  EXPECT_NE(w->detail.find("estimated"), std::string::npos);

  const Requirements strict = parse_requirements(
      "ids:\n  - {id: 0x041, within_rta_bound: true}\nrta:\n  estimate_over_bound: fail\n", "req.yaml");
  const auto f_checks = evaluate(strict, node1_trace(false), &rta);
  const Check* f = find(f_checks, "id.0x041.within_rta_bound");
  ASSERT_NE(f, nullptr);
  EXPECT_FALSE(f->passed);
  EXPECT_FALSE(f->warning);

  // Within the bound: a pass, estimated or not.
  RtaMessage alone;
  alone.id = 0x041;
  alone.period_ns = 25e6;
  const std::vector<RtaMessage> loose_set = {alone};
  RtaOptions o;
  o.errors.burst = 10;  // a bound far above anything in the trace
  const RtaReport loose = analyse(loose_set, o);
  EXPECT_TRUE(find(evaluate(req, node1_trace(true), &loose), "id.0x041.within_rta_bound")->passed);
  const auto p_checks = evaluate(req, node1_trace(false), &loose);
  const Check* p = find(p_checks, "id.0x041.within_rta_bound");
  EXPECT_TRUE(p->passed);
  EXPECT_FALSE(p->warning);
  EXPECT_TRUE(p->estimated);
}


const hil::can::Database& agv_dbc() {
  static const hil::can::Database db = hil::can::load_dbc(AGV_FIXTURES_DIR "/agv.dbc");
  return db;
}

std::string error_with_dbc(const std::string& text) {
  try {
    parse_requirements(text, "req.yaml", &agv_dbc());
  } catch (const RequirementsError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Requirements, AMessageAndANodeOfTheDbcAreResolvedByName) {
  const Requirements r = parse_requirements(
      "ids:\n  - {id: WHEEL1_CMD, gap_max_ms: 100}\nrta:\n  nodes:\n    - {node: WHEEL1, tx_buffers: 3}\n",
      "req.yaml", &agv_dbc());
  ASSERT_EQ(r.ids.size(), 1U);
  EXPECT_EQ(r.ids[0].id, 0x041U);
  EXPECT_FALSE(r.ids[0].extended);
}

// The fuzz target's seeds that use the DBC's names (tests/fuzz_regressions/fuzz_requirements,
// read there with fixtures/agv.dbc): one resolves every kind of name, so the fuzzer starts
// from inputs that reach past resolution; the near misses stop at the first with its
// nearest name; neither reads without the DBC.
TEST(Requirements, FuzzSeedsWithNamesResolveAgainstTheDbc) {
  const std::string dir = AGV_SOURCE_DIR "/tests/fuzz_regressions/fuzz_requirements/";
  const Requirements r = load_requirements(dir + "names.yaml", &agv_dbc());
  ASSERT_EQ(r.ids.size(), 3U);
  EXPECT_EQ(r.ids[0].id, 0x041U);  // WHEEL1_CMD
  EXPECT_EQ(r.ids[1].id, 0x020U);  // TASK
  EXPECT_EQ(r.plot_signals.size(), 2U);
  EXPECT_THROW(load_requirements(dir + "names.yaml"), RequirementsError);
  try {
    load_requirements(dir + "misspelt-names.yaml", &agv_dbc());
    ADD_FAILURE() << "misspelt names were accepted";
  } catch (const RequirementsError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean WHEEL1_CMD?"), std::string::npos) << e.what();
  }
}

TEST(Requirements, AnUnknownNameIsAnErrorWithTheNearestName) {
  EXPECT_EQ(error_with_dbc("ids:\n  - {id: WHEEL1_CDM, gap_max_ms: 100}\n"),
            "req.yaml:2:10: error: unknown message 'WHEEL1_CDM' (did you mean WHEEL1_CMD?)");
  EXPECT_EQ(error_with_dbc("bus: {load_mean_max: 0.5}\nrta:\n  nodes:\n    - {node: WHEL2}\n"),
            "req.yaml:4:14: error: unknown node 'WHEL2' (did you mean WHEEL2?)");
  // Nothing near: no suggestion.
  EXPECT_EQ(error_with_dbc("ids:\n  - {id: NOSUCHMSG, jitter_std_max_us: 2}\n"),
            "req.yaml:2:10: error: unknown message 'NOSUCHMSG'");
  // Without a DBC a name cannot be resolved.
  EXPECT_NE(error_of("ids:\n  - {id: WHEEL1_CMD, gap_max_ms: 100}\n").find("give the DBC (--dbc)"), std::string::npos);
}

TEST(Requirements, PlotSignalsAreResolvedAgainstTheDbcWithTheNearestName) {
  const Requirements r = parse_requirements(
      "bus: {load_mean_max: 0.5}\nplot_signals: [TASK.Task, WHEEL1_STATUS.EncoderPulseRate]\n", "req.yaml", &agv_dbc());
  ASSERT_EQ(r.plot_signals.size(), 2U);
  EXPECT_EQ(r.plot_signals[1].text(), "WHEEL1_STATUS.EncoderPulseRate");
  EXPECT_EQ(error_with_dbc("bus: {load_mean_max: 0.5}\nplot_signals: [TASK.Task, WHEEL1_STATS.EncoderPulseRate]\n"),
            "req.yaml:2:27: error: plot_signals: unknown message 'WHEEL1_STATS' (did you mean WHEEL1_STATUS?)");
  EXPECT_EQ(error_with_dbc("bus: {load_mean_max: 0.5}\nplot_signals:\n  - TASK.Tsk\n"),
            "req.yaml:3:5: error: plot_signals: message TASK has no signal 'Tsk' (did you mean Task?)");
  EXPECT_EQ(error_with_dbc("bus: {load_mean_max: 0.5}\nplot_signals: [TASK]\n"),
            "req.yaml:2:16: error: 'plot_signals' expects MESSAGE.Signal, got 'TASK'");
  EXPECT_EQ(error_with_dbc("bus: {load_mean_max: 0.5}\nplot_signals: TASK.Task\n"),
            "req.yaml:2:15: error: 'plot_signals' expects a list of MESSAGE.Signal names");
  EXPECT_EQ(error_with_dbc("bus: {load_mean_max: 0.5}\nplot_signals: [TASK.Task, TASK.Task]\n"),
            "req.yaml:2:27: error: plot_signals: TASK.Task is listed twice");
  // Without a DBC the names cannot be resolved; plot_signals alone checks nothing.
  EXPECT_NE(error_of("bus: {load_mean_max: 0.5}\nplot_signals: [TASK.Task]\n").find("give the DBC (--dbc)"),
            std::string::npos);
  EXPECT_NE(error_with_dbc("plot_signals: [TASK.Task]\n").find("no limit"), std::string::npos);
}

TEST(Requirements, AFileThatAsksForNothingIsAnError) {
  EXPECT_EQ(error_of(""), "req.yaml:1:1: error: the file holds no requirement, so it would check nothing");
  EXPECT_EQ(error_of("# only a comment\n"), "req.yaml:1:1: error: the file holds no requirement, so it would check nothing");
  EXPECT_NE(error_of("interface: can0\nall_ids: {cycle_ms: 10}\n").find("no limit"), std::string::npos);
  EXPECT_NE(error_of("rta:\n  errors: {burst: 1}\n").find("no limit"), std::string::npos);
  // The same rta-only file is what `cananalyze rta` reads.
  EXPECT_NO_THROW(parse_requirements("rta:\n  errors: {burst: 1}\n", "req.yaml", nullptr, RequirementsUse::rta_inputs));
  // One limit is enough.
  EXPECT_EQ(error_of("errors: {bus_off_max: 0}\n"), "no error");
}

}  // namespace
}  // namespace hil::analyzer
