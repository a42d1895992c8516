#include "bench/campaign/results.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "analyzer/html_plot.hpp"
#include "bench/campaign/campaign.hpp"
#include "bench/campaign/detail_store.hpp"
#include "can/atomic_file.hpp"

namespace hil::bench {

using nlohmann::json;
// junit.xml escapes as the HTML pages do (one escape: analyzer/html_plot.hpp).
using analyzer::html::escape;

Verdict CampaignResult::verdict() const {
  if (scenarios.empty()) return Verdict::fail;
  Verdict v = Verdict::pass;
  for (const auto& s : scenarios) v = worst(v, s.not_run ? Verdict::fail : s.verdict);
  return v;
}

json host_timing_json(const HostTiming& h) {
  if (h.slices == 0) return nullptr;
  return {{"slices", h.slices},
          {"delay_rms_ms", h.delay_rms_ms},
          {"delay_max_ms", h.delay_max_ms},
          {"firmware_run_queue_wait_ms", h.fw_wait_ms},
          {"firmware_run_queue_wait_slice_max_ms", h.fw_wait_slice_max_ms},
          {"bench_lateness_slice_max_ms", h.bench_late_slice_max_ms},
          {"timer_wake_slice_max_ms", h.timer_wake_slice_max_ms},
          {"bench_scheduling", h.bench_scheduling},
          {"firmware_scheduling", h.fw_scheduling},
          {"scheduling_requested", h.scheduling_requested},
          {"scheduling_refused", h.scheduling_refused},
          {"socket_to_stamp_max_ms", h.stamp_delay_max_ms},
          {"frames_kernel_stamped", h.frames_kernel_stamped},
          {"frames_without_kernel_stamp", h.frames_unstamped},
          {"pacer_wait", h.pacer_wait},
          {"pacer_spin_ms", h.pacer_spin_ms},
          {"pacer_margin_us", h.pacer_margin_us}};
}

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == 0) return "0";
  // Four significant digits, never an exponent, trailing zeros dropped.
  const int magnitude = static_cast<int>(std::floor(std::log10(std::abs(v))));
  const int decimals = std::clamp(3 - magnitude, 0, 6);
  std::string t = fmt::format("{:.{}f}", v, decimals);
  if (t.find('.') != std::string::npos) {
    while (t.back() == '0') t.pop_back();
    if (t.back() == '.') t.pop_back();
  }
  if (t == "-0") t = "0";
  return t;
}

std::string format_measure(const CriterionResult& c) {
  const std::string unit = c.unit.empty() ? "" : " " + c.unit;
  std::string o = format_number(c.measured);
  if (c.uncertainty > 0) o += " ± " + format_number(c.uncertainty);
  return o + unit + ", limit " + format_number(c.limit) + unit;
}

std::string_view to_string(EventKind kind) {
  switch (kind) {
    case EventKind::fault: return "fault";
    case EventKind::node_failed: return "node_failed";
    case EventKind::collision: return "collision";
    case EventKind::controller: return "controller";
    case EventKind::supervisor: return "supervisor";
    case EventKind::task: return "task";
    case EventKind::wheel_set: return "wheel_set";
    case EventKind::floor: return "floor";
    case EventKind::note: return "note";
  }
  return "note";
}

std::optional<EventKind> event_kind_from(std::string_view name) {
  for (const EventKind k : {EventKind::fault, EventKind::node_failed, EventKind::collision, EventKind::controller,
                            EventKind::supervisor, EventKind::task, EventKind::wheel_set, EventKind::floor, EventKind::note})
    if (to_string(k) == name) return k;
  return std::nullopt;
}

bool is_fault(EventKind kind) {
  return kind == EventKind::fault || kind == EventKind::node_failed || kind == EventKind::collision ||
         kind == EventKind::controller;
}

std::string Event::line() const { return fmt::format("{:9.3f} s  {}", t_s, what); }

double CampaignResult::sim_s() const {
  double t = 0;
  for (const auto& s : scenarios) t += s.sim_s;
  return t;
}

json message_timing_json(const MessageFigures& m) {
  return {{"name", m.name},
          {"id", m.id},
          {"sender", m.sender},
          {"count", m.count},
          {"period_mean_ms", m.period_mean_ms},
          {"period_max_ms", m.period_max_ms},
          {"jitter_std_ms", m.jitter_std_ms},
          {"cycle_ms", m.cycle_ms}};
}

namespace {

json rect_json(const Rect& r) { return {{"x_m", r.x_m}, {"y_m", r.y_m}, {"w_m", r.w_m}, {"h_m", r.h_m}}; }
Rect rect_from(const json& j) {
  return {j.at("x_m").get<double>(), j.at("y_m").get<double>(), j.at("w_m").get<double>(),
          j.at("h_m").get<double>()};
}
json point_json(const Vec2& p) { return json::array({p.x_m, p.y_m}); }
Vec2 point_from(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }
// JSON has no infinity: non-finite measurements are written as null.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double number_from(const json& j) {
  return j.is_null() ? std::numeric_limits<double>::infinity() : j.get<double>();
}

json bins_json(const MessageFigures::Bins& b) { return {{"low_ms", b.low_ms}, {"width_ms", b.width_ms}, {"counts", b.counts}}; }
MessageFigures::Bins bins_from(const json& j) {
  return {j.at("low_ms").get<double>(), j.at("width_ms").get<double>(), j.at("counts").get<std::vector<std::uint64_t>>()};
}
// A DetailStore's record (scenario_record_json) holds each series of numbers (points,
// path, bus load) as one byte string of the doubles as they are in memory, read back by
// the same process: one value where summary.json has an array per sample, bit for bit.
json packed(const std::vector<double>& values) {
  json::binary_t bytes(std::vector<std::uint8_t>(values.size() * sizeof(double)));
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return json::binary(std::move(bytes));
}
// The doubles of a packed series, `width` per sample; throws std::runtime_error if the
// bytes are not whole samples.
std::vector<double> unpacked(const json& j, std::size_t width) {
  const json::binary_t& bytes = j.get_binary();
  if (bytes.size() % (width * sizeof(double)) != 0) throw std::runtime_error("a packed series of partial samples");
  std::vector<double> values(bytes.size() / sizeof(double));
  if (!values.empty()) std::memcpy(values.data(), bytes.data(), bytes.size());
  return values;
}

json points_json(const std::vector<std::pair<double, double>>& pts, bool pack) {
  if (pack) {
    std::vector<double> v;
    v.reserve(2 * pts.size());
    for (const auto& [x, y] : pts) v.insert(v.end(), {x, y});
    return packed(v);
  }
  json a = json::array();
  for (const auto& [x, y] : pts) a.push_back({x, y});
  return a;
}
std::vector<std::pair<double, double>> points_from(const json& j) {
  std::vector<std::pair<double, double>> out;
  if (j.is_binary()) {
    const std::vector<double> v = unpacked(j, 2);
    out.reserve(v.size() / 2);
    for (std::size_t i = 0; i < v.size(); i += 2) out.emplace_back(v[i], v[i + 1]);
    return out;
  }
  out.reserve(j.size());
  for (const auto& p : j) out.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
  return out;
}

// What report.html shows beyond the verdicts (per-message timing, signals), kept so that
// `hilbench merge` draws the page a one-process run draws.
json message_json(const MessageFigures& m, bool pack) {
  json j = message_timing_json(m);  // the fields certificate.json has too
  j["response_max_ms"] = m.response_max_ms;
  j["longest_gap_at_s"] = m.longest_gap_at_s;
  j["periods"] = bins_json(m.periods);
  j["latencies"] = bins_json(m.latencies);
  j["period_series"] = points_json(m.period_series, pack);
  return j;
}
MessageFigures message_from(const json& j) {
  MessageFigures m;
  m.name = j.at("name").get<std::string>();
  m.id = j.at("id").get<std::uint32_t>();
  m.sender = j.value("sender", "");
  m.count = j.at("count").get<std::uint64_t>();
  m.period_mean_ms = j.at("period_mean_ms").get<double>();
  m.period_max_ms = j.at("period_max_ms").get<double>();
  m.jitter_std_ms = j.at("jitter_std_ms").get<double>();
  m.cycle_ms = j.at("cycle_ms").get<double>();
  m.response_max_ms = j.at("response_max_ms").get<double>();
  m.longest_gap_at_s = j.at("longest_gap_at_s").get<double>();
  m.periods = bins_from(j.at("periods"));
  m.latencies = bins_from(j.at("latencies"));
  if (const auto ps = j.find("period_series"); ps != j.end()) m.period_series = points_from(*ps);
  return m;
}

}  // namespace

namespace {
// scenario_json, or with `pack` the record of a DetailStore (its series packed).
json scenario_json_of(const ScenarioResult& stored_or_not, bool pack) {
  ScenarioResult storage;
  const ScenarioResult& s = with_details(stored_or_not, storage);
  json crit = json::array();
  for (const auto& c : s.criteria) {
    json cj = {{"criterion", c.name}, {"verdict", verdict_name(c.verdict)}, {"passed", c.passed()},
               {"measured", number(c.measured)}, {"uncertainty", number(c.uncertainty)},
               {"limit", number(c.limit)}, {"unit", c.unit}, {"evidence", c.evidence}, {"messages", c.messages}};
    if (c.at_s >= 0) cj["evidence_at_s"] = c.at_s;
    if (!c.excerpt.empty()) cj["excerpt"] = c.excerpt;
    crit.push_back(std::move(cj));
  }
  json events = json::array();
  for (const Event& e : s.events) events.push_back({{"t_s", e.t_s}, {"kind", to_string(e.kind)}, {"what", e.what}});
  json messages = json::array();
  for (const MessageFigures& m : s.messages) messages.push_back(message_json(m, pack));
  json signals = json::array();
  for (const SignalTrace& t : s.signals)
    signals.push_back({{"message", t.message}, {"signal", t.signal}, {"unit", t.unit}, {"step", t.step},
                       {"points", points_json(t.points, pack)}});
  json path = json::array();
  json load = json::array();
  if (pack) {
    std::vector<double> v;
    v.reserve(4 * s.path.size());
    for (const auto& p : s.path) v.insert(v.end(), {p.t_s, p.x_m, p.y_m, p.yaw_rad});
    path = packed(v);
    v.clear();
    for (const auto& l : s.bus_load) v.insert(v.end(), {l.t_s, l.load_pct});
    load = packed(v);
  } else {
    for (const auto& p : s.path) path.push_back({p.t_s, p.x_m, p.y_m, p.yaw_rad});
    for (const auto& l : s.bus_load) load.push_back({l.t_s, l.load_pct});
  }
  json world = {{"width_m", s.world.width_m},
                {"length_m", s.world.length_m},
                {"obstacles", json::array()},
                {"rf_wire", json::array()},
                {"charger", point_json(s.world.charger)}};
  for (const auto& o : s.world.obstacles) world["obstacles"].push_back(rect_json(o));
  for (const auto& p : s.world.rf_wire) world["rf_wire"].push_back(point_json(p));
  world["rough"] = json::array();
  for (const auto& rp : s.world.rough) {
    json r = rect_json(rp.area);
    r["bump_height_m"] = rp.bump_height_m;
    world["rough"].push_back(r);
  }
  json switches = json::array();
  for (const auto& w : s.wheel_switches) switches.push_back({w.t_s, w.x_m, w.y_m, w.normal ? "normal" : "mecanum"});
  json patches = json::array();
  for (const auto& p : s.patches) {
    json r = rect_json(p.area);
    r["friction"] = p.friction;
    patches.push_back(r);
  }
  json targets = json::array();
  for (const auto& t : s.targets) targets.push_back(point_json(t));
  return {{"index", s.index},
          {"name", s.name},
          {"description", s.description},
          {"verdict", s.not_run ? std::string_view("not_run") : verdict_name(s.verdict)},
          {"error", s.error},
          {"not_run", s.not_run},
          {"criteria", crit},
          {"sim_s", s.sim_s},
          {"wall_s", s.wall_s},
          {"frames", s.frames},
          {"error_frames", s.error_frames},
          {"bus_load_mean_pct", s.bus_load_mean_pct},
          {"bus_load_peak_pct", s.bus_load_peak_pct},
          {"events", events},
          {"messages", messages},
          {"signals", signals},
          {"start", {s.start.x_m, s.start.y_m, s.start.yaw_rad}},
          {"targets", targets},
          {"world", world},
          {"patches", patches},
          {"wheel_switches", switches},
          {"path", path},
          {"bus_load", load},
          {"realtime", s.realtime ? json{{"lateness_mean_ms", s.lateness_mean_ms},
                                         {"lateness_max_ms", s.lateness_max_ms},
                                         {"lateness_max_at_s", s.lateness_max_at_s},
                                         {"late_events_1ms", s.late_events_1ms},
                                         {"events", s.paced_events}}
                                  : json(nullptr)},
          {"host_timing", host_timing_json(s.host)}};
}
}  // namespace

ScenarioResult scenario_from_json(const json& j) {
  ScenarioResult s;
  s.index = j.at("index").get<int>();
  s.name = j.at("name").get<std::string>();
  s.description = j.value("description", "");
  const std::string verdict = j.at("verdict").get<std::string>();
  if (verdict != "not_run" && !verdict_from_name(verdict)) {
    throw std::runtime_error(fmt::format("scenario '{}': unknown verdict '{}'", s.name, verdict));
  }
  s.verdict = verdict_from_name(verdict).value_or(Verdict::fail);
  s.error = j.value("error", "");
  s.not_run = j.value("not_run", false);
  for (const auto& c : j.at("criteria")) {
    Verdict cv = c.value("passed", false) ? Verdict::pass : Verdict::fail;
    if (const auto it = c.find("verdict"); it != c.end()) {
      const auto parsed = verdict_from_name(it->get<std::string>());
      if (!parsed) throw std::runtime_error(fmt::format("criterion '{}': unknown verdict '{}'", c.at("criterion").get<std::string>(), it->get<std::string>()));
      cv = *parsed;
    }
    const auto u = c.find("uncertainty");
    s.criteria.push_back({c.at("criterion").get<std::string>(), cv, number_from(c.at("measured")),
                          number_from(c.at("limit")), c.value("unit", ""), c.value("evidence", ""),
                          u == c.end() ? 0.0 : number_from(*u), c.value("evidence_at_s", -1.0),
                          c.value("excerpt", std::vector<std::string>{}), c.value("messages", std::vector<std::string>{})});
  }
  s.sim_s = j.value("sim_s", 0.0);
  s.wall_s = j.value("wall_s", 0.0);
  s.frames = j.value("frames", std::uint64_t{0});
  s.error_frames = j.value("error_frames", std::uint64_t{0});
  s.bus_load_mean_pct = j.value("bus_load_mean_pct", 0.0);
  s.bus_load_peak_pct = j.value("bus_load_peak_pct", 0.0);
  if (const auto ev = j.find("events"); ev != j.end()) {
    for (const auto& e : *ev) {
      const std::string kind = e.at("kind").get<std::string>();
      const auto k = event_kind_from(kind);
      if (!k) throw std::runtime_error(fmt::format("scenario '{}': unknown event kind '{}'", s.name, kind));
      s.events.push_back({e.at("t_s").get<double>(), *k, e.at("what").get<std::string>()});
    }
  }
  if (const auto ms = j.find("messages"); ms != j.end())
    for (const auto& m : *ms) s.messages.push_back(message_from(m));
  if (const auto sg = j.find("signals"); sg != j.end())
    for (const auto& t : *sg)
      s.signals.push_back({t.at("message").get<std::string>(), t.at("signal").get<std::string>(), t.value("unit", ""),
                           t.value("step", false), points_from(t.at("points"))});
  if (const auto rt = j.find("realtime"); rt != j.end() && rt->is_object()) {
    s.realtime = true;
    s.lateness_mean_ms = rt->value("lateness_mean_ms", 0.0);
    s.lateness_max_ms = rt->value("lateness_max_ms", 0.0);
    s.lateness_max_at_s = rt->value("lateness_max_at_s", 0.0);
    s.late_events_1ms = rt->value("late_events_1ms", std::uint64_t{0});
    s.paced_events = rt->value("events", std::uint64_t{0});
  }
  if (const auto ht = j.find("host_timing"); ht != j.end() && ht->is_object()) {
    s.host.slices = ht->value("slices", 0);
    s.host.delay_rms_ms = ht->value("delay_rms_ms", 0.0);
    s.host.delay_max_ms = ht->value("delay_max_ms", 0.0);
    s.host.fw_wait_ms = ht->value("firmware_run_queue_wait_ms", 0.0);
    s.host.fw_wait_slice_max_ms = ht->value("firmware_run_queue_wait_slice_max_ms", 0.0);
    s.host.bench_late_slice_max_ms = ht->value("bench_lateness_slice_max_ms", 0.0);
    s.host.timer_wake_slice_max_ms = ht->value("timer_wake_slice_max_ms", 0.0);
    s.host.bench_scheduling = ht->value("bench_scheduling", "");
    s.host.fw_scheduling = ht->value("firmware_scheduling", "");
    s.host.scheduling_requested = ht->value("scheduling_requested", "");
    s.host.scheduling_refused = ht->value("scheduling_refused", std::vector<std::string>{});
    s.host.stamp_delay_max_ms = ht->value("socket_to_stamp_max_ms", 0.0);
    s.host.frames_kernel_stamped = ht->value("frames_kernel_stamped", std::uint64_t{0});
    s.host.frames_unstamped = ht->value("frames_without_kernel_stamp", std::uint64_t{0});
    s.host.pacer_wait = ht->value("pacer_wait", "");
    s.host.pacer_spin_ms = ht->value("pacer_spin_ms", 0.0);
    s.host.pacer_margin_us = ht->value("pacer_margin_us", 0.0);
  }
  const auto& st = j.at("start");
  s.start = {st.at(0).get<double>(), st.at(1).get<double>(), st.at(2).get<double>()};
  for (const auto& t : j.at("targets")) s.targets.push_back(point_from(t));
  const auto& w = j.at("world");
  s.world.width_m = w.at("width_m").get<double>();
  s.world.length_m = w.at("length_m").get<double>();
  for (const auto& o : w.at("obstacles")) s.world.obstacles.push_back(rect_from(o));
  for (const auto& p : w.at("rf_wire")) s.world.rf_wire.push_back(point_from(p));
  s.world.charger = point_from(w.at("charger"));
  if (const auto rough = w.find("rough"); rough != w.end()) {
    for (const auto& r : *rough) {
      RoughPatch rp;
      rp.area = rect_from(r);
      rp.bump_height_m = r.value("bump_height_m", rp.bump_height_m);
      s.world.rough.push_back(rp);
    }
  }
  if (const auto sw = j.find("wheel_switches"); sw != j.end()) {
    for (const auto& e : *sw) {
      s.wheel_switches.push_back({e.at(0).get<double>(), e.at(1).get<double>(), e.at(2).get<double>(),
                                  e.at(3).get<std::string>() == "normal"});
    }
  }
  for (const auto& p : j.at("patches")) s.patches.push_back({rect_from(p), p.at("friction").get<double>()});
  if (const json& path = j.at("path"); path.is_binary()) {
    const std::vector<double> v = unpacked(path, 4);
    s.path.reserve(v.size() / 4);
    for (std::size_t i = 0; i < v.size(); i += 4) s.path.push_back({v[i], v[i + 1], v[i + 2], v[i + 3]});
  } else {
    for (const auto& p : path) {
      s.path.push_back({p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>(),
                        p.at(3).get<double>()});
    }
  }
  if (const json& load = j.at("bus_load"); load.is_binary()) {
    const std::vector<double> v = unpacked(load, 2);
    s.bus_load.reserve(v.size() / 2);
    for (std::size_t i = 0; i < v.size(); i += 2) s.bus_load.push_back({v[i], v[i + 1]});
  } else {
    for (const auto& l : load) s.bus_load.push_back({l.at(0).get<double>(), l.at(1).get<double>()});
  }
  return s;
}

json scenario_json(const ScenarioResult& s) { return scenario_json_of(s, false); }
json scenario_record_json(const ScenarioResult& s) { return scenario_json_of(s, true); }

void move_details(ScenarioResult& from, ScenarioResult& to) {
  // Assigned from std::exchange: `from` is left with no storage at all, not merely empty.
  to.path = std::exchange(from.path, {});
  to.bus_load = std::exchange(from.bus_load, {});
  to.events = std::exchange(from.events, {});
  to.messages = std::exchange(from.messages, {});
  to.signals = std::exchange(from.signals, {});
  to.world = std::exchange(from.world, {});
  to.start = std::exchange(from.start, {});
  to.targets = std::exchange(from.targets, {});
  to.patches = std::exchange(from.patches, {});
  to.wheel_switches = std::exchange(from.wheel_switches, {});
  if (to.criteria.size() < from.criteria.size()) to.criteria.resize(from.criteria.size());
  for (std::size_t k = 0; k < from.criteria.size(); ++k) {
    to.criteria[k].excerpt = std::exchange(from.criteria[k].excerpt, {});
    to.criteria[k].messages = std::exchange(from.criteria[k].messages, {});
  }
}

const ScenarioResult& with_details(const ScenarioResult& s, ScenarioResult& storage) {
  if (!s.stored) return s;
  storage = s.stored->store->details(s);
  return storage;
}

double bus_load_series_max_pct(const ScenarioResult& s) {
  if (s.stored) return s.stored->bus_load_max_pct;
  double top = 0;
  for (const auto& l : s.bus_load) top = std::max(top, l.load_pct);
  return top;
}

namespace {

// summary.json but its scenarios (an empty array in their place).
json summary_head(const CampaignResult& r) {
  int passed = 0, inconclusive = 0;
  for (const auto& s : r.scenarios) {
    if (s.not_run) continue;
    passed += s.verdict == Verdict::pass ? 1 : 0;
    inconclusive += s.verdict == Verdict::inconclusive ? 1 : 0;
  }
  return {{"format", "hilbench-summary-1"},
          {"campaign", r.campaign},
          {"source", r.source},
          {"shard", r.shard},
          {"scenario_count", r.scenario_count},
          {"campaign_sha256", r.campaign_sha256},
          {"version", r.version},
          {"scenario_names", r.scenario_names},
          {"seeds", r.seeds},
          {"verdict", verdict_name(r.verdict())},
          {"passed", passed},
          {"inconclusive", inconclusive},
          {"failed", static_cast<int>(r.scenarios.size()) - passed - inconclusive},
          {"sim_s", r.sim_s()},
          {"wall_s", r.wall_s},
          {"real_time_factor", r.wall_s > 0 ? r.sim_s() / r.wall_s : 0.0},
          {"scenarios", json::array()}};
}

}  // namespace

json to_json(const CampaignResult& r) {
  json j = summary_head(r);
  json& scenarios = j["scenarios"];
  for (const auto& s : r.scenarios) scenarios.push_back(scenario_json(s));
  return j;
}

CampaignResult campaign_from_json(const json& j, const std::string& source) {
  try {
    if (j.value("format", "") != "hilbench-summary-1") {
      throw std::runtime_error("not a hilbench summary (format hilbench-summary-1)");
    }
    CampaignResult r;
    r.campaign = j.at("campaign").get<std::string>();
    r.source = j.value("source", "");
    r.shard = j.value("shard", "");
    r.scenario_count = j.at("scenario_count").get<int>();
    r.campaign_sha256 = j.value("campaign_sha256", "");
    r.version = j.value("version", "");
    r.scenario_names = j.value("scenario_names", std::vector<std::string>{});
    r.seeds = j.value("seeds", std::vector<std::uint64_t>{});
    r.wall_s = j.value("wall_s", 0.0);
    for (const auto& s : j.at("scenarios")) r.scenarios.push_back(scenario_from_json(s));
    // Scenario names become folder names (scenarios/NAME): checked as the campaign reader
    // checks them, so no path is built from unchecked text.
    for (std::size_t i = 0; i < r.scenarios.size(); ++i) {
      if (const std::string why = scenario_name_problem(r.scenarios[i].name); !why.empty()) {
        throw std::runtime_error(fmt::format("scenarios[{}].name: {}", i, why));
      }
    }
    for (std::size_t i = 0; i < r.scenario_names.size(); ++i) {
      if (const std::string why = scenario_name_problem(r.scenario_names[i]); !why.empty()) {
        throw std::runtime_error(fmt::format("scenario_names[{}]: {}", i, why));
      }
    }
    return r;
  } catch (const json::exception& e) {
    throw std::runtime_error(fmt::format("{}: {}", source, e.what()));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(fmt::format("{}: {}", source, e.what()));
  }
}

namespace {

// `text` (a value's dump(1)) as it is written nested `depth` levels deep: every line after
// the first indented by `depth` more spaces (dump never puts a raw newline in a string).
// Built in one piece and written once.
void write_nested(const TextSink& out, const std::string& text, std::size_t depth) {
  std::string nested;
  nested.reserve(text.size() + text.size() / 8 * depth + depth);
  std::size_t at = 0;
  for (std::size_t nl = text.find('\n'); nl != std::string::npos; nl = text.find('\n', at)) {
    nested.append(text, at, nl + 1 - at);
    nested.append(depth, ' ');
    at = nl + 1;
  }
  nested.append(text, at, std::string::npos);
  out(nested);
}

std::string collect(const std::function<void(const TextSink&)>& write) {
  std::string text;
  write([&](std::string_view piece) { text.append(piece); });
  return text;
}

}  // namespace

// to_json(r).dump(1), written a member at a time and the scenarios one by one, each
// built only while it is written. The head's members are in key order (nlohmann's
// objects are sorted), "scenarios" among them: the constructor writes those before it.
SummaryJsonWriter::SummaryJsonWriter(const CampaignResult& r, TextSink out)
    : out_(std::move(out)), count_(r.scenarios.size()) {
  const json head = summary_head(r);
  out_("{\n");
  bool after = false;  // the members after "scenarios" go to tail_
  std::size_t left = head.size();
  for (const auto& [key, value] : head.items()) {
    --left;
    if (key == "scenarios") {
      out_(" " + json(key).dump() + ": ");
      if (count_ > 0) out_("[\n");
      tail_ = count_ > 0 ? " ]" : "[]";
      tail_ += left > 0 ? ",\n" : "\n";
      after = true;
      continue;
    }
    const TextSink to_tail = [&](std::string_view piece) { tail_.append(piece); };
    const TextSink& sink = after ? to_tail : out_;
    sink(" " + json(key).dump() + ": ");
    write_nested(sink, value.dump(1), 1);
    sink(left > 0 ? ",\n" : "\n");
  }
  tail_ += "}\n";
}

void SummaryJsonWriter::scenario(const ScenarioResult& full) {
  if (done_ >= count_) throw std::logic_error("SummaryJsonWriter: more scenarios than the campaign has");
  // dump(1) nested two levels deep, as the whole summary's dump(1) writes a member of its
  // "scenarios": the value moved (not copied) into two arrays, dumped with nlohmann's public
  // dump(), and the arrays' own lines cut off.
  json wrapped = json::array();
  wrapped.push_back(json::array());
  wrapped[0].push_back(scenario_json(full));
  const std::string text = wrapped.dump(1);
  constexpr std::string_view kOpen = "[\n [\n", kClose = "\n ]\n]";
  if (!text.starts_with(kOpen) || !text.ends_with(kClose)) throw std::logic_error("SummaryJsonWriter: unexpected dump layout");
  out_(std::string_view(text).substr(kOpen.size(), text.size() - kOpen.size() - kClose.size()));
  out_(++done_ < count_ ? ",\n" : "\n");
}

void SummaryJsonWriter::finish() {
  if (done_ != count_) throw std::logic_error("SummaryJsonWriter: finished before every scenario was written");
  out_(tail_);
}

void write_summary_json(const CampaignResult& r, const TextSink& out) {
  SummaryJsonWriter w(r, out);
  for (const auto& s : r.scenarios) {
    ScenarioResult storage;
    w.scenario(with_details(s, storage));
  }
  w.finish();
}

std::string summary_json_text(const CampaignResult& r) {
  return collect([&](const TextSink& out) { write_summary_json(r, out); });
}

std::string junit_xml_text(const CampaignResult& r) {
  return collect([&](const TextSink& out) { write_junit_xml(r, out); });
}

std::string report_html_text(const CampaignResult& r) {
  return collect([&](const TextSink& out) { write_report_html(r, out); });
}

void write_summary_json(const CampaignResult& r, const std::string& path) {
  can::AtomicFile f(path);
  write_summary_json(r, [&](std::string_view piece) { f.write(piece); });
  f.commit();
}

void write_junit_xml(const CampaignResult& r, const std::string& path) {
  can::AtomicFile f(path);
  write_junit_xml(r, [&](std::string_view piece) { f.write(piece); });
  f.commit();
}

void write_report_html(const CampaignResult& r, const std::string& path) {
  can::AtomicFile f(path);
  write_report_html(r, [&](std::string_view piece) { f.write(piece); });
  f.commit();
}

void write_junit_xml(const CampaignResult& r, const TextSink& out) {
  // An inconclusive scenario is a JUnit error (the test could not decide), with the
  // criteria that could not be decided and why.
  int failures = 0, errors = 0, skipped = 0;
  double time = 0;
  for (const auto& s : r.scenarios) {
    if (s.not_run) ++skipped;
    else if (!s.error.empty()) ++errors;
    else if (s.verdict == Verdict::fail) ++failures;
    else if (s.verdict == Verdict::inconclusive) ++errors;
    time += s.wall_s;
  }
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";  // the head, then one testcase at a time
  x += fmt::format("<testsuites name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{}\" skipped=\"{}\" time=\"{:.3f}\">\n",
                   escape(r.campaign), r.scenarios.size(), failures, errors, skipped, time);
  x += fmt::format("  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{}\" skipped=\"{}\" time=\"{:.3f}\">\n",
                   escape(r.campaign), r.scenarios.size(), failures, errors, skipped, time);
  out(x);
  for (const auto& s : r.scenarios) {
    x = fmt::format("    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3f}\">\n",
                     escape(r.campaign), escape(s.name), s.wall_s);
    std::string detail;
    for (const auto& c : s.criteria) {
      detail += fmt::format("{} {}: measured {} - {}\n", verdict_label(c.verdict), c.name, format_measure(c), c.evidence);
    }
    // Every criterion with the scenario's verdict, in the message a CI server shows.
    auto listed = [&](Verdict which) {
      std::string m;
      for (const auto& c : s.criteria) {
        if (c.verdict == which) m += fmt::format("{}{}: measured {}", m.empty() ? "" : "; ", c.name, format_measure(c));
      }
      return m;
    };
    if (s.not_run) {
      x += fmt::format("      <skipped message=\"{}\"/>\n", escape(s.error));
    } else if (!s.error.empty()) {
      x += fmt::format("      <error message=\"{}\"/>\n", escape(s.error));
    } else if (s.verdict == Verdict::fail) {
      x += fmt::format("      <failure message=\"{}\">{}</failure>\n", escape(listed(Verdict::fail)), escape(detail));
    } else if (s.verdict == Verdict::inconclusive) {
      x += fmt::format("      <error type=\"inconclusive\" message=\"{}\">{}</error>\n",
                       escape("inconclusive: the measurement's uncertainty straddles the limit: " + listed(Verdict::inconclusive)),
                       escape(detail));
    }
    x += fmt::format("      <system-out>{}</system-out>\n", escape(detail));
    x += "    </testcase>\n";
    out(x);
  }
  out("  </testsuite>\n</testsuites>\n");
}

std::string summary_table(const CampaignResult& r) {
  std::size_t w = 8;
  for (const auto& s : r.scenarios) w = std::max(w, s.name.size());
  std::string o = fmt::format("{:<{}}  {:<12}  {}\n", "scenario", w, "verdict", "criteria (measured / limit)");
  for (const auto& s : r.scenarios) {
    std::string crit;
    if (s.not_run) crit = s.error;
    else if (!s.error.empty()) crit = "error: " + s.error;
    // "!" marks a failed criterion, "?" an inconclusive one; "± U" its uncertainty.
    for (const auto& c : s.criteria) {
      crit += fmt::format("{}{}{} {}{}/{}{}", crit.empty() ? "" : ", ",
                          c.verdict == Verdict::fail ? "!" : c.verdict == Verdict::inconclusive ? "?" : "", c.name,
                          format_number(c.measured), c.uncertainty > 0 ? "±" + format_number(c.uncertainty) : "",
                          format_number(c.limit), c.unit.empty() ? "" : " " + c.unit);
    }
    o += fmt::format("{:<{}}  {:<12}  {}\n", s.name, w, s.not_run ? "NOT RUN" : verdict_label(s.verdict), crit);
  }
  int passed = 0, inconclusive = 0;
  for (const auto& s : r.scenarios) {
    if (s.not_run) continue;
    passed += s.verdict == Verdict::pass ? 1 : 0;
    inconclusive += s.verdict == Verdict::inconclusive ? 1 : 0;
  }
  o += fmt::format("{} of {} scenarios passed{}; {:.1f} s simulated in {:.2f} s ({:.0f}x real time)\n", passed,
                   r.scenarios.size(), inconclusive ? fmt::format(", {} inconclusive", inconclusive) : "", r.sim_s(),
                   r.wall_s, r.wall_s > 0 ? r.sim_s() / r.wall_s : 0.0);
  return o;
}

CampaignResult merge_results(const std::vector<CampaignResult>& shards, bool allow_partial) {
  if (shards.empty()) throw std::runtime_error("merge: no shard results given");
  const CampaignResult& first = shards.front();
  CampaignResult m;
  m.campaign = first.campaign;
  m.source = first.source;
  m.scenario_count = first.scenario_count;
  m.campaign_sha256 = first.campaign_sha256;
  m.version = first.version;
  m.scenario_names = first.scenario_names;
  m.seeds = first.seeds;
  int shard_count = 1;
  std::set<int> seen;
  for (const auto& s : shards) {
    const std::string which = s.shard.empty() ? "the whole campaign" : "shard " + s.shard;
    if (s.campaign != m.campaign || s.scenario_count != m.scenario_count) {
      throw std::runtime_error(fmt::format("merge: {} of campaign '{}' ({} scenarios) does not belong with "
                                           "'{}' ({} scenarios)",
                                           which, s.campaign, s.scenario_count, m.campaign, m.scenario_count));
    }
    if (s.campaign_sha256 != m.campaign_sha256) {
      throw std::runtime_error(fmt::format("merge: {} ran a different campaign file (sha256 {}, not {})", which,
                                           s.campaign_sha256.empty() ? "unknown" : s.campaign_sha256,
                                           m.campaign_sha256.empty() ? "unknown" : m.campaign_sha256));
    }
    if (s.seeds != m.seeds) {
      throw std::runtime_error(fmt::format("merge: {} ran with other seeds ({}, not {})", which,
                                           fmt::join(s.seeds, " "), fmt::join(m.seeds, " ")));
    }
    if (s.version != m.version) {
      throw std::runtime_error(fmt::format("merge: {} was run by '{}', not '{}'", which, s.version, m.version));
    }
    if (const auto slash = s.shard.find('/'); slash != std::string::npos) {
      shard_count = std::max(shard_count, std::stoi(s.shard.substr(slash + 1)));
    }
    m.wall_s = std::max(m.wall_s, s.wall_s);  // shards run side by side
    for (const auto& sc : s.scenarios) {
      if (!seen.insert(sc.index).second) {
        throw std::runtime_error(fmt::format("merge: scenario '{}' appears in two shards", sc.name));
      }
      m.scenarios.push_back(sc);
    }
  }
  std::vector<std::string> missing;
  for (int i = 0; i < m.scenario_count; ++i) {
    if (seen.count(i)) continue;
    const std::string name =
        static_cast<std::size_t>(i) < m.scenario_names.size() ? m.scenario_names[static_cast<std::size_t>(i)]
                                                               : fmt::format("scenario {}", i + 1);
    missing.push_back(fmt::format("'{}' (shard {}/{})", name, i % shard_count + 1, shard_count));
    if (allow_partial) {
      ScenarioResult nr;
      nr.index = i;
      nr.name = name;
      nr.not_run = true;
      nr.error = fmt::format("not run: shard {}/{} missing from the merge", i % shard_count + 1, shard_count);
      m.scenarios.push_back(nr);
    }
  }
  if (!missing.empty() && !allow_partial) {
    throw std::runtime_error(fmt::format("merge: {} of {} scenarios missing: {} (--allow-partial merges them as not run)",
                                         missing.size(), m.scenario_count, fmt::join(missing, ", ")));
  }
  std::sort(m.scenarios.begin(), m.scenarios.end(),
            [](const ScenarioResult& a, const ScenarioResult& b) { return a.index < b.index; });
  if (!missing.empty()) m.shard = fmt::format("partial: not run {}", fmt::join(missing, ", "));
  return m;
}

}  // namespace hil::bench
