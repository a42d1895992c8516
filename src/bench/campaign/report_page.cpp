// hilbench's report.html (and the certify page, the same page with the build under test
// first): drawn through the analyzer's plotting module (analyzer/html_plot.hpp,
// analyzer/html_page.hpp), which cananalyze's report uses too. Every time axis is in s
// since the scenario's start; faults are red markers and state changes grey ones on all
// of them; each failed or inconclusive verdict links to its evidence.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <optional>
#include <set>

#include <fmt/compile.h>
#include <fmt/format.h>

#include "analyzer/html_page.hpp"
#include "analyzer/html_plot.hpp"
#include "bench/campaign/results.hpp"

namespace hil::bench {
namespace {

namespace html = analyzer::html;
using html::escape;

std::string verdict_class(const ScenarioResult& s) { return s.not_run ? "fail" : std::string(verdict_name(s.verdict)); }
std::string verdict_text(const ScenarioResult& s) { return s.not_run ? "NOT RUN" : std::string(verdict_label(s.verdict)); }

// Every event on every time axis, by its kind: faults red, state changes grey.
std::vector<html::Marker> markers_of(const ScenarioResult& s) {
  std::vector<html::Marker> out;
  for (const Event& e : s.events)
    out.push_back({e.t_s, e.what, is_fault(e.kind) ? html::Marker::Kind::fault : html::Marker::Kind::state});
  return out;
}

std::string anchor(const ScenarioResult& s, const std::string& what) { return fmt::format("s{}-{}", s.index, what); }

// Which plot shows a criterion.
std::string plot_of(const ScenarioResult& s, const std::string& criterion) {
  static const std::map<std::string, std::string> kPlot = {
      {"bus_load_max", "load"},         {"cycle_time", "timing"},       {"jitter_max", "timing"},
      {"latency_max", "timing"},        {"heartbeats_present", "timing"}, {"realtime_kept", "realtime"},
      {"goal_reached", "floor"},        {"no_collision", "floor"},      {"min_obstacle_clearance", "floor"},
      {"rf_guidance", "floor"},         {"normal_wheels_on_rough", "floor"}, {"rough_switch", "floor"},
      {"no_lateral_on_normal_wheels", "floor"}, {"switch_back_on_smooth", "floor"}, {"no_error_passive", "load"}};
  const auto it = kPlot.find(criterion);
  if (it != kPlot.end()) return anchor(s, it->second);
  return s.signals.empty() ? anchor(s, "floor") : anchor(s, "signals-0");
}

std::string floor_plot(const ScenarioResult& s) {
  html::MapFrame f;
  f.x0 = 0;
  f.x1 = std::max(1.0, s.world.width_m);
  f.y0 = 0;
  f.y1 = std::max(1.0, s.world.length_m);
  f.scale = std::clamp(800.0 / std::max(f.x1, f.y1), 10.0, 60.0);
  std::string o;
  const auto X = [&](double x) { return f.px(x); };
  const auto Y = [&](double y) { return f.py(y); };
  for (const auto& p : s.patches)
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#9cd3f5\" fill-opacity=\"0.6\">"
                     "<title>low friction mu={}</title></rect>"),
                     X(p.area.x_m), Y(p.area.y_m + p.area.h_m), p.area.w_m * f.scale, p.area.h_m * f.scale, p.friction);
  for (const auto& rp : s.world.rough)
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#d9c39a\" fill-opacity=\"0.6\" "
                     "stroke=\"#a08050\" stroke-dasharray=\"3 3\"><title>rough floor (bumps {:.0f} mm)</title></rect>"),
                     X(rp.area.x_m), Y(rp.area.y_m + rp.area.h_m), rp.area.w_m * f.scale, rp.area.h_m * f.scale,
                     rp.bump_height_m * 1000);
  for (const auto& r : s.world.obstacles)
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#555\"><title>obstacle</title></rect>"),
                     X(r.x_m), Y(r.y_m + r.h_m), r.w_m * f.scale, r.h_m * f.scale);
  if (s.world.rf_wire.size() >= 2) {
    std::string pts;
    for (const auto& p : s.world.rf_wire) fmt::format_to(std::back_inserter(pts), FMT_COMPILE("{:.1f},{:.1f} "), X(p.x_m), Y(p.y_m));
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<polyline points=\"{}\" fill=\"none\" stroke=\"#e69500\" stroke-width=\"3\" stroke-dasharray=\"8 4\">"
                     "<title>RF guide wire</title></polyline>"), pts);
  }
  fmt::format_to(std::back_inserter(o), FMT_COMPILE("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"12\" height=\"12\" fill=\"#2a2\"><title>charger</title></rect>"),
                   X(s.world.charger.x_m) - 6, Y(s.world.charger.y_m) - 6);
  for (const auto& t : s.targets)
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"6\" fill=\"none\" stroke=\"#c00\" stroke-width=\"2\">"
                     "<title>target ({}, {}) m</title></circle>"),
                     X(t.x_m), Y(t.y_m), html::format_number(t.x_m), html::format_number(t.y_m));
  if (!s.path.empty()) {
    std::string pts;
    for (const auto& p : s.path) fmt::format_to(std::back_inserter(pts), FMT_COMPILE("{:.1f},{:.1f} "), X(p.x_m), Y(p.y_m));
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<polyline points=\"{}\" fill=\"none\" stroke=\"#1f4fbf\" stroke-width=\"2\"><title>path</title></polyline>"), pts);
    // A tick every 5 s of the run, labelled, so the path reads against the time plots.
    for (const auto& p : s.path) {
      const double k = p.t_s / 5.0;
      if (p.t_s <= 0 || std::abs(k - std::round(k)) > 0.011) continue;
      fmt::format_to(std::back_inserter(o), FMT_COMPILE("<circle cx=\"{0:.1f}\" cy=\"{1:.1f}\" r=\"2.5\" fill=\"#1f4fbf\"/><text x=\"{2:.1f}\" y=\"{3:.1f}\" "
                       "font-size=\"9\" fill=\"#1f4fbf\">{4} s</text>"),
                       X(p.x_m), Y(p.y_m), X(p.x_m) + 4, Y(p.y_m) - 4, html::format_number(std::round(p.t_s)));
    }
    const auto& e = s.path.back();
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"5\" fill=\"#1f4fbf\"><title>end {} s</title></circle>"), X(e.x_m),
                     Y(e.y_m), html::format_fixed(e.t_s, 2));
  }
  for (const auto& ws : s.wheel_switches) {
    const double cx = X(ws.x_m), cy = Y(ws.y_m);
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<polygon points=\"{:.1f},{:.1f} {:.1f},{:.1f} {:.1f},{:.1f} {:.1f},{:.1f}\" fill=\"{}\" stroke=\"#000\" "
                     "class=\"wheel-switch\"><title>{} s: {} wheels</title></polygon>"),
                     cx, cy - 7, cx + 7, cy, cx, cy + 7, cx - 7, cy, ws.normal ? "#8b5a2b" : "#3b7dd8",
                     html::format_fixed(ws.t_s, 2), ws.normal ? "normal" : "Mecanum");
  }
  fmt::format_to(std::back_inserter(o), FMT_COMPILE("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"5\" fill=\"#000\"><title>start</title></circle>"), X(s.start.x_m),
                   Y(s.start.y_m));
  return html::render_map(anchor(s, "floor"), s.name + ": path over the floor plan (ticks every 5 s)", f, o,
                          {{"#000", "start"},
                           {"#1f4fbf", "path"},
                           {"#fff", "target (red ring)"},
                           {"#555", "obstacle"},
                           {"#e69500", "RF wire"},
                           {"#2a2", "charger"},
                           {"#9cd3f5", "low friction"},
                           {"#d9c39a", "rough"},
                           {"#8b5a2b", "to normal wheels"},
                           {"#3b7dd8", "to Mecanum"}});
}

std::string load_plot(const ScenarioResult& s, double top_pct) {
  html::LinePlot p;
  p.id = anchor(s, "load");
  p.title = s.name + ": bus load over 100 ms windows";
  p.x = {"time since scenario start", "s", 0, std::max(0.1, s.sim_s), true};
  p.y = {"bus load", "%", 0, top_pct, true};
  html::Series load{"load (100 ms windows)", "#b03060", {}, false, "load"};
  for (const auto& l : s.bus_load) load.points.emplace_back(l.t_s + 0.05, l.load_pct);
  p.series.push_back(std::move(load));
  for (const auto& c : s.criteria)
    if (c.name == "bus_load_max") p.y_limits.push_back({c.limit, fmt::format("limit {} %", html::format_number(c.limit))});
  p.markers = markers_of(s);
  html::ZoomData z{p.id, {"time [s]", "load [%]"}, {}, "time since scenario start [s]", "bus load [%]"};
  for (const auto& [x, y] : p.series[0].points) z.rows.push_back({x, y});
  return html::render(p) + html::render(z);
}

// One plot per unit for the continuous signals (the four wheel speeds share one), one per
// held signal (task, flags): analyzer/html_page.hpp draws them for both reports.
std::string signal_plots(const ScenarioResult& s) {
  if (s.signals.empty()) return "<p>No signals decoded.</p>\n";
  std::vector<html::SignalSeries> series;
  for (const SignalTrace& t : s.signals) series.push_back({t.name(), t.signal, t.unit, t.step, t.points});
  return html::render_signal_plots(anchor(s, "signals"), s.name + ": ", series, markers_of(s),
                                   {"time since scenario start", "s", 0, std::max(0.1, s.sim_s), true});
}

html::HistogramPlot bins_plot(const std::string& id, const std::string& title, const std::string& what,
                              const MessageFigures::Bins& b) {
  html::HistogramPlot h;
  h.id = id;
  h.title = title;
  h.x = {what, "ms"};
  h.y = {"frames", ""};
  for (std::size_t i = 0; i < b.counts.size(); ++i)
    h.bins.push_back({b.low_ms + static_cast<double>(i) * b.width_ms, b.low_ms + static_cast<double>(i + 1) * b.width_ms,
                      static_cast<double>(b.counts[i])});
  return h;
}

// A message's row fails when a verdict that did not pass names it among its messages
// (CriterionResult::messages); `why` says which and how.
bool message_failing(const ScenarioResult& s, const MessageFigures& m, std::string& why) {
  for (const auto& c : s.criteria) {
    if (c.verdict == Verdict::pass) continue;
    if (std::find(c.messages.begin(), c.messages.end(), m.name) == c.messages.end()) continue;
    fmt::format_to(std::back_inserter(why), FMT_COMPILE("{}{} {}: {}"), why.empty() ? "" : "; ", c.name, verdict_label(c.verdict), c.evidence);
  }
  return !why.empty();
}

std::string timing_section(const ScenarioResult& s) {
  if (s.messages.empty()) return "<p id=\"" + anchor(s, "timing") + "\">No catalogue message on the bus.</p>\n";
  html::Table t;
  t.id = anchor(s, "timing");
  t.caption = s.name + ": timing per message (failing rows first; a click on a row shows its histograms)";
  t.columns = {{"id", true},           {"name", false},          {"sender", false},          {"count", true},
               {"cycle [ms]", true},   {"period mean [ms]", true}, {"period max [ms]", true}, {"jitter std [ms]", true},
               {"response max [ms]", true}};
  std::string hists;
  for (const MessageFigures& m : s.messages) {
    html::Row r;
    r.failing = message_failing(s, m, r.why);
    r.id = anchor(s, "msg-" + m.name);
    const std::string hist = anchor(s, "hist-" + m.name);
    if (!m.periods.counts.empty() || !m.latencies.counts.empty()) r.detail = hist;
    r.cells = {{fmt::format("0x{:03X}", m.id), static_cast<double>(m.id)},
               html::Cell::text(m.name),
               html::Cell::text(m.sender),
               html::Cell::number(static_cast<double>(m.count), 0),
               m.cycle_ms > 0 ? html::Cell::number(m.cycle_ms, 1) : html::Cell::blank(),
               html::Cell::number(m.period_mean_ms, 3),
               html::Cell::number(m.period_max_ms, 3),
               html::Cell::number(m.jitter_std_ms, 3),
               m.response_max_ms > 0 ? html::Cell::number(m.response_max_ms, 3) : html::Cell::blank()};
    if (!r.detail.empty()) {
      fmt::format_to(std::back_inserter(hists), FMT_COMPILE("<div class=\"hists\" id=\"{}\"><h4>{} 0x{:03X}</h4>"), hist, escape(m.name), m.id);
      if (!m.periods.counts.empty()) {
        auto h = bins_plot(hist + "-period", s.name + ": " + m.name + " periods", "period", m.periods);
        if (m.cycle_ms > 0) h.x_limits.push_back({m.cycle_ms, fmt::format("cycle time {} ms", html::format_number(m.cycle_ms))});
        hists += html::render(h);
      }
      if (!m.latencies.counts.empty()) {
        auto h = bins_plot(hist + "-latency", s.name + ": " + m.name + " latency, queue to SOF", "latency", m.latencies);
        h.colour = "#1f77b4";
        hists += html::render(h);
      }
      hists += "</div>\n";
    }
    t.rows.push_back(std::move(r));
  }
  return html::render(t) + "<details><summary>Histograms of every message</summary>\n" + hists + "</details>\n";
}

std::string evidence_block(const ScenarioResult& s, std::size_t k) {
  const CriterionResult& c = s.criteria[k];
  std::string o = fmt::format("<div class=\"evidence\" id=\"{}\"><h4><span class=\"{}\">{}</span> {}: {}</h4><p>{} "
                              "Shown in <a href=\"#{}\">this plot</a>.",
                              anchor(s, fmt::format("ev-{}", k)), verdict_name(c.verdict), verdict_label(c.verdict),
                              escape(c.name), escape(format_measure(c)), escape(c.evidence), plot_of(s, c.name));
  if (c.at_s >= 0) fmt::format_to(std::back_inserter(o), FMT_COMPILE(" The moment: {} s."), html::format_fixed(c.at_s, 3));
  o += "</p>";
  if (!c.excerpt.empty()) {
    fmt::format_to(std::back_inserter(o), FMT_COMPILE("<p>The frames within &plusmn;0.5 s of {} s, decoded:</p><pre class=\"excerpt\">"), html::format_fixed(c.at_s, 3));
    for (const std::string& line : c.excerpt) o += escape(line) + "\n";
    o += "</pre>";
  } else {
    o += "<p>No frame within &plusmn;0.5 s of the moment.</p>";
  }
  return o + "</div>\n";
}

void write_certification_section(const CampaignResult& r, const TextSink& out) {
  const Certification& c = *r.certification;
  std::string o = "<section id=\"certification\"><h2>Certification</h2>\n<table>";
  const auto row = [&](const std::string& k, const std::string& v) { o += "<tr><th>" + k + "</th><td>" + v + "</td></tr>"; };
  row("firmware (build under test)", "<code>" + escape(c.firmware_path) + "</code>");
  row("build SHA-256", "<code id=\"build-sha256\">" + escape(c.firmware_sha256) + "</code>");
  row("node", fmt::format("{} ({})", c.node, escape(c.node_name)));
  row("campaign SHA-256", "<code id=\"campaign-sha256\">" + escape(r.campaign_sha256) + "</code>");
  if (!c.dbc_path.empty()) row("catalogue", "<code>" + escape(c.dbc_path) + "</code> SHA-256 <code>" + escape(c.dbc_sha256) + "</code>");
  row("bench", escape(r.version));
  o += "</table>\n";
  html::Table t;
  t.id = "attempts";
  t.caption = "Attempts (an inconclusive attempt is run again)";
  t.filter = false;
  t.columns = {{"attempt", true}, {"started (UTC)", false}, {"verdict", false}, {"scenarios", false}};
  for (const auto& a : c.attempts) {
    html::Row row_;
    row_.failing = a.verdict == Verdict::fail;
    if (row_.failing) row_.why = "failed";
    std::string sc;
    for (const auto& [name, v] : a.scenarios)
      fmt::format_to(std::back_inserter(sc), FMT_COMPILE("{}{} <span class=\"{}\">{}</span>"), sc.empty() ? "" : ", ", escape(name), verdict_name(v), verdict_label(v));
    row_.cells = {html::Cell::number(a.number, 0), html::Cell::text(a.started_utc),
                  {fmt::format("<span class=\"{}\">{}</span>", verdict_name(a.verdict), verdict_label(a.verdict)),
                   std::nullopt},
                  {sc, std::nullopt}};
    t.rows.push_back(std::move(row_));
  }
  o += html::render(t);
  o += "<h3>Periods of the messages of the build under test over time, against their cycle times</h3>\n";
  out(o);
  bool any = false;
  for (const auto& stored : r.scenarios) {
    ScenarioResult storage;
    const ScenarioResult& s = with_details(stored, storage);
    o.clear();
    // The tolerance of cycle_time (percent of the cycle time) gives the limit lines.
    std::optional<double> tolerance_pct;
    for (const auto& cr : s.criteria)
      if (cr.name == "cycle_time" && std::isfinite(cr.limit)) tolerance_pct = cr.limit;
    const auto markers = markers_of(s);
    for (const MessageFigures& m : s.messages) {
      if (m.sender != c.node_name || m.period_series.empty()) continue;
      any = true;
      html::LinePlot p;
      p.id = anchor(s, "cert-" + m.name);
      p.title = fmt::format("{}: {} period over time (cycle time {} ms{})", s.name, m.name, html::format_number(m.cycle_ms),
                            tolerance_pct ? fmt::format(", tolerance {} %", html::format_number(*tolerance_pct)) : "");
      p.x = {"time since scenario start", "s", 0, std::max(0.1, s.sim_s), true};
      p.y = {"period", "ms"};
      p.height = 220;
      p.series.push_back({m.name + " period", "#1f77b4", m.period_series, false, "period"});
      if (m.cycle_ms > 0) {
        if (tolerance_pct) {
          const double d = m.cycle_ms * *tolerance_pct / 100.0;
          p.y_limits.push_back({m.cycle_ms + d, fmt::format("cycle + {} % = {} ms", html::format_number(*tolerance_pct),
                                                            html::format_number(m.cycle_ms + d))});
          p.y_limits.push_back({m.cycle_ms - d, fmt::format("cycle - {} % = {} ms", html::format_number(*tolerance_pct),
                                                            html::format_number(m.cycle_ms - d))});
        } else {
          p.y_limits.push_back({m.cycle_ms, fmt::format("cycle time {} ms", html::format_number(m.cycle_ms))});
        }
      }
      p.markers = markers;
      html::ZoomData z{p.id, {"time [s]", "period [ms]"}, {}, "time since scenario start [s]", "period [ms]"};
      for (const auto& [at, v] : m.period_series) z.rows.push_back({at, v});
      o += html::render(p) + html::render(z);
    }
    out(o);
  }
  out(any ? "</section>\n" : "<p>The build under test sent no message twice.</p>\n</section>\n");
}

// The rows of the verdict table for scenario `s`: those that did not pass, or the rest.
std::vector<html::Row> verdict_rows(const ScenarioResult& s, bool failing) {
  std::vector<html::Row> rows;
  if (s.criteria.empty() && failing) {
    html::Row row;
    row.failing = true;
    row.why = s.error;
    row.cells = {{fmt::format("<a href=\"#s{}\">{}</a>", s.index, escape(s.name)), std::nullopt},
                 html::Cell::text(""),
                 {fmt::format("<span class=\"fail\">{}</span>", verdict_text(s)), std::nullopt},
                 {}, {}, {}, {},
                 html::Cell::text(s.error)};
    rows.push_back(std::move(row));
  }
  for (std::size_t k = 0; k < s.criteria.size(); ++k) {
    const auto& c = s.criteria[k];
    if ((c.verdict != Verdict::pass) != failing) continue;
    html::Row row;
    row.failing = c.verdict != Verdict::pass;
    if (row.failing) row.why = c.evidence;
    std::string evidence = escape(c.evidence);
    if (row.failing) fmt::format_to(std::back_inserter(evidence), FMT_COMPILE(" <a class=\"evidence\" href=\"#{}\">evidence</a>"), anchor(s, fmt::format("ev-{}", k)));
    row.cells = {{fmt::format("<a href=\"#s{}\">{}</a>", s.index, escape(s.name)), std::nullopt},
                 html::Cell::text(c.name),
                 {fmt::format("<span class=\"{}\">{}</span>", verdict_name(c.verdict), verdict_label(c.verdict)), std::nullopt},
                 {html::format_number(c.measured), std::isfinite(c.measured) ? std::optional<double>(c.measured) : std::nullopt},
                 c.uncertainty > 0 ? html::Cell{html::format_number(c.uncertainty), c.uncertainty} : html::Cell::blank(),
                 {html::format_number(c.limit), std::isfinite(c.limit) ? std::optional<double>(c.limit) : std::nullopt},
                 html::Cell::text(c.unit),
                 {evidence, std::nullopt}};
    rows.push_back(std::move(row));
  }
  return rows;
}

// The verdict table, as html::render draws it with every row (failing rows first, each
// group in campaign order), written a scenario's rows at a time: the table's head and
// end are those of the table without rows, and each scenario's rows are what a table of
// them alone holds between the two.
void write_verdict_table(const CampaignResult& r, const TextSink& out) {
  html::Table t;
  t.id = "verdicts";
  t.caption = "Verdicts (failing first; each that did not pass links to its evidence)";
  t.columns = {{"scenario", false}, {"criterion", false}, {"verdict", false}, {"measured", true},
               {"U", true},        {"limit", true},     {"unit", false},    {"evidence", false}};
  const std::string empty = html::render(t);
  const std::size_t rows_at = empty.rfind("</tbody></table>\n");
  out(std::string_view(empty).substr(0, rows_at));
  for (const bool failing : {true, false}) {
    for (const auto& s : r.scenarios) {
      t.rows = verdict_rows(s, failing);
      if (t.rows.empty()) continue;
      const std::string table = html::render(t);
      out(std::string_view(table).substr(rows_at, table.size() - empty.size()));
    }
  }
  out(std::string_view(empty).substr(rows_at));
}

// A scenario's section: its verdicts' evidence, its plots, its timing table, its events.
std::string scenario_section(const ScenarioResult& s, double top) {
  std::string h = fmt::format("<section id=\"s{}\"><h2>{} <span class=\"{}\">{}</span></h2>\n<p>{}</p>\n", s.index,
                              escape(s.name), verdict_class(s), verdict_text(s), escape(s.description));
  if (!s.error.empty()) h += "<p class=\"fail\">" + escape(s.error) + "</p>\n";
  fmt::format_to(std::back_inserter(h), FMT_COMPILE("<p>{} s simulated, {} frames, {} error frames, bus load mean {} % peak {} % (100 ms windows).</p>\n"),
                   html::format_fixed(s.sim_s, 1), s.frames, s.error_frames, html::format_fixed(s.bus_load_mean_pct, 1),
                   html::format_fixed(s.bus_load_peak_pct, 1));
  if (s.realtime)
    fmt::format_to(std::back_inserter(h), FMT_COMPILE("<p id=\"{}\">Real time: event lateness mean {} ms, max {} ms; {} of {} events more than 1 ms late.</p>\n"),
                     anchor(s, "realtime"), html::format_number(s.lateness_mean_ms), html::format_number(s.lateness_max_ms),
                     s.late_events_1ms, s.paced_events);
  else
    fmt::format_to(std::back_inserter(h), FMT_COMPILE("<p id=\"{}\">Virtual time (not paced against the clock).</p>\n"), anchor(s, "realtime"));
  for (std::size_t k = 0; k < s.criteria.size(); ++k)
    if (s.criteria[k].verdict != Verdict::pass) h += evidence_block(s, k);
  h += "<h3>Path over the floor plan</h3>\n" + floor_plot(s);
  h += "<h3>Bus load</h3>\n" + load_plot(s, top);
  h += "<h3>Signals</h3>\n" + signal_plots(s);
  h += "<h3>Timing per message</h3>\n" + timing_section(s);
  if (!s.events.empty()) {
    h += "<h3>Events</h3>\n<ul class=\"events\">";
    for (const Event& e : s.events)
      fmt::format_to(std::back_inserter(h), FMT_COMPILE("<li class=\"event {}\">{}</li>"), to_string(e.kind), escape(e.line()));
    h += "</ul>\n";
  }
  return h + "</section>\n";
}

}  // namespace

ReportHtmlWriter::ReportHtmlWriter(const CampaignResult& r, TextSink sink) : out_(std::move(sink)) {
  const TextSink& out = out_;
  std::string h = html::page_open(r.campaign + " - hilbench report",
                                  "div.evidence{border-left:4px solid #c62828;padding-left:.6em;margin:.6em 0}");
  int passed = 0;
  for (const auto& s : r.scenarios) passed += !s.not_run && s.verdict == Verdict::pass ? 1 : 0;
  fmt::format_to(std::back_inserter(h), FMT_COMPILE("<h1>{} {}: <span class=\"{}\">{}</span></h1>\n"), r.certification ? "Certification of campaign" : "Campaign",
                   escape(r.campaign), verdict_name(r.verdict()), verdict_label(r.verdict()));
  fmt::format_to(std::back_inserter(h), FMT_COMPILE("<p>{} of {} scenarios passed. Source: {}{} (SHA-256 <code>{}</code>). Simulated {} s in {} s wall-clock.</p>\n"),
                   passed, r.scenarios.size(), escape(r.source), r.shard.empty() ? "" : ", shard " + escape(r.shard),
                   escape(r.campaign_sha256.empty() ? "unknown" : r.campaign_sha256), html::format_fixed(r.sim_s(), 1),
                   html::format_fixed(r.wall_s, 1));
  out(h);
  if (r.certification) write_certification_section(r, out);
  write_verdict_table(r, out);

  // One top for every scenario's load plot: the largest peak or limit, rounded up to 10 %.
  double top = 10;
  for (const auto& s : r.scenarios) {
    top = std::max(top, bus_load_series_max_pct(s));
    for (const auto& c : s.criteria)
      if (c.name == "bus_load_max" && std::isfinite(c.limit)) top = std::max(top, c.limit);
  }
  top_ = std::min(100.0, std::ceil(top / 10.0) * 10.0);
}

void ReportHtmlWriter::scenario(const ScenarioResult& full) { out_(scenario_section(full, top_)); }

void ReportHtmlWriter::finish() { out_(html::page_close()); }

void write_report_html(const CampaignResult& r, const TextSink& out) {
  ReportHtmlWriter w(r, out);
  // Each scenario's section with its details, read back (DetailStore) only while it is written.
  for (const auto& stored : r.scenarios) {
    ScenarioResult storage;
    w.scenario(with_details(stored, storage));
  }
  w.finish();
}

}  // namespace hil::bench
