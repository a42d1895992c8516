// cananalyze's report.html: one self-contained page drawn through the shared plotting
// module (html_plot.hpp, html_page.hpp). Failures come first, each with a link to its
// evidence (the identifier's row and histograms, the load plot, the error timeline);
// identifiers are named from the DBC; every time axis is relative to the trace's start.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "analyzer/html_page.hpp"
#include "analyzer/html_plot.hpp"
#include "analyzer/report.hpp"

namespace hil::analyzer {
namespace {

using html::escape;

std::string hex_id(std::uint32_t id, bool extended) {
  return extended ? fmt::format("0x{:08X}", id) : fmt::format("0x{:03X}", id);
}

std::optional<TimeNs> bound_of(const ReportContext& c, const IdMetrics& m) {
  if (!c.rta) return std::nullopt;
  const RtaResult* r = c.rta->find(m.id, m.extended);
  if (!r) return std::nullopt;
  return r->response_ns;
}

bool over_bound(const ReportContext& c, const IdMetrics& m) {
  const auto bound = bound_of(c, m);
  return bound && m.response.samples > 0 && m.response.max_ns > *bound;
}

std::string ms_text(double ns) { return html::format_fixed(ns / 1e6, 3); }
std::string us_text(double ns) { return html::format_fixed(ns / 1e3, 1); }

// The anchor of an identifier's row and of its histograms.
std::string row_anchor(const IdMetrics& m) { return "id-" + hex_id(m.id, m.extended); }
std::string hist_anchor(const IdMetrics& m) { return "hist-" + hex_id(m.id, m.extended); }

// "id.0x020.within_rta_bound" -> the identifier's metrics, if the check is of one.
const IdMetrics* id_of_check(const Metrics& m, const Check& ch) {
  for (const IdMetrics& id : m.ids)
    if (ch.group == "id." + hex_id(id.id, id.extended)) return &id;
  return nullptr;
}

// A check's name for people: the identifier's DBC name in front of what was checked.
std::string check_title(const ReportContext& c, const Check& ch) {
  const IdMetrics* id = id_of_check(*c.metrics, ch);
  if (!id) return ch.name;
  const MessageInfo* info = c.info(id->id, id->extended);
  const std::string what = ch.name.substr(std::min(ch.name.size(), ch.group.size() + 1));
  return fmt::format("{} {}: {}", hex_id(id->id, id->extended), info ? info->name : "(not in the DBC)", what);
}

// Where a check's evidence is on the page.
std::string evidence_of(const ReportContext& c, const Check& ch) {
  if (const IdMetrics* id = id_of_check(*c.metrics, ch)) return row_anchor(*id);
  if (ch.group == "bus") return "plot-load";
  if (ch.group == "errors") return c.metrics->errors.events.empty() && c.metrics->errors.bus_off.empty()
                                        ? "errors" : "plot-errors";
  if (ch.group == "rta") return "rta";
  return "checks";
}

const char* verdict_word(const Check& ch) { return !ch.passed ? "FAIL" : ch.warning ? "warning" : "pass"; }

// The markers of every time axis (s since the first frame): controller state changes,
// the start of each bus-off episode and the error frames (one marker for those within
// each 1/200 of the trace, so a storm of them stays readable), all faults.
std::vector<html::Marker> time_markers(const Metrics& m) {
  std::vector<html::Marker> out;
  const ErrorMetrics& e = m.errors;
  const double t0 = static_cast<double>(m.bus.frames ? m.bus.start_ns : e.events.empty() ? 0 : e.events.front().time_ns);
  const auto at = [&](TimeNs t) { return (static_cast<double>(t) - t0) / 1e9; };
  const auto who = [](int node) { return node < 0 ? std::string("bus") : fmt::format("node {}", node); };
  for (const StateTransition& t : e.transitions)
    out.push_back({at(t.time_ns), fmt::format("{} {} -> {}", who(t.node), can::to_string(t.from), can::to_string(t.to)),
                   html::Marker::Kind::fault});
  for (const BusOffEpisode& o : e.bus_off)
    out.push_back({at(o.start_ns),
                   fmt::format("{} bus-off for {} ms{}", who(o.node), ms_text(static_cast<double>(o.duration_ns())),
                               o.open ? " (still at the end)" : ""),
                   html::Marker::Kind::fault});
  const double span = std::max(1e-9, static_cast<double>(m.bus.duration_ns) / 1e9) / 200;
  for (std::size_t i = 0; i < e.events.size();) {
    const double x = at(e.events[i].time_ns);
    std::size_t j = i + 1;
    while (j < e.events.size() && at(e.events[j].time_ns) - x < span) ++j;
    out.push_back({x, j - i == 1 ? fmt::format("error frame ({})", who(e.events[i].node))
                                 : fmt::format("{} error frames from here", j - i),
                   html::Marker::Kind::fault});
    i = j;
  }
  return out;
}

std::string load_section(const ReportContext& c) {
  const Metrics& m = *c.metrics;
  const BusMetrics& b = m.bus;
  if (b.windows.empty() || b.frames == 0) return "<p id=\"plot-load\">No frames.</p>";
  // The finest series that is not too long to draw (else the shortest).
  const WindowSeries* w = &b.windows.front();
  for (const WindowSeries& s : b.windows) {
    const bool fits = s.load.size() <= 4000, best_fits = w->load.size() <= 4000;
    if ((fits && (!best_fits || s.point_ns() < w->point_ns())) || (!fits && !best_fits && s.load.size() < w->load.size()))
      w = &s;
  }
  html::LinePlot p;
  p.id = "plot-load";
  p.title = fmt::format("Bus load over {} ms windows{} ({}), time since the first frame", html::format_fixed(static_cast<double>(w->window_ns) / 1e6, 0),
                        w->group > 1 ? fmt::format(", max of each {}", w->group) : "", can::to_string(b.mode));
  p.x = {"time since start", "s"};
  p.y = {"bus load", "%", 0, 0, false};
  html::Series load{"load", "#1f77b4", {}, false, "load"};
  for (std::size_t i = 0; i < w->load.size(); ++i) {
    const double mid = (static_cast<double>(w->origin_ns - b.start_ns) +
                        (static_cast<double>(i) + 0.5) * static_cast<double>(w->point_ns())) / 1e9;
    load.points.emplace_back(std::max(0.0, mid), 100.0 * w->load[i]);
  }
  p.y.lo = 0;
  p.y.hi = 10;
  p.series.push_back(load);
  p.series.push_back({fmt::format("mean {} %", html::format_fixed(b.load_mean * 100, 1)), "#2ca02c",
                      {{0.0, b.load_mean * 100}, {static_cast<double>(b.duration_ns) / 1e9, b.load_mean * 100}}, false, "mean"});
  for (const Check& ch : c.checks) {
    if (ch.group != "bus") continue;
    p.y_limits.push_back({ch.limit * 100, fmt::format("{} limit {} %", ch.name.substr(4), html::format_fixed(ch.limit * 100, 1))});
  }
  p.markers = time_markers(m);
  html::ZoomData z{p.id, {"time [s]", "load [%]"}, {}, "time since start [s]", "bus load [%]"};
  for (const auto& [x, y] : load.points) z.rows.push_back({x, y});
  return html::render(p) + html::render(z);
}

std::string id_histograms(const ReportContext& c, const IdMetrics& id) {
  const MessageInfo* info = c.info(id.id, id.extended);
  const std::string name = hex_id(id.id, id.extended) + (info ? " " + info->name : "");
  std::string s = fmt::format("<div class=\"hists\" id=\"{}\"><h4>{}</h4>", hist_anchor(id), escape(name));
  if (!id.period_bins.counts.empty()) {
    html::HistogramPlot h;
    h.id = hist_anchor(id) + "-period";
    h.title = name + ": periods";
    h.x = {"period", "ms"};
    h.y = {"frames", ""};
    const LinearBins& pb = id.period_bins;
    for (std::size_t i = 0; i < pb.counts.size(); ++i)
      h.bins.push_back({static_cast<double>(pb.low_ns + static_cast<std::int64_t>(i) * pb.width_ns) / 1e6,
                        static_cast<double>(pb.low_ns + static_cast<std::int64_t>(i + 1) * pb.width_ns) / 1e6,
                        static_cast<double>(pb.counts[i])});
    if (id.cycle_ns) h.x_limits.push_back({static_cast<double>(*id.cycle_ns) / 1e6, fmt::format("cycle time {} ms", ms_text(static_cast<double>(*id.cycle_ns)))});
    s += html::render(h);
  } else {
    s += "<p>Fewer than two frames: no periods.</p>";
  }
  if (!id.latency_bins.counts.empty()) {
    html::HistogramPlot h;
    h.id = hist_anchor(id) + "-latency";
    h.title = name + fmt::format(": latency, queue to SOF ({})", to_string(id.latency.method));
    h.x = {"latency", "us"};
    h.y = {"frames", ""};
    h.colour = "#1f77b4";
    const LinearBins& lb = id.latency_bins;
    for (std::size_t i = 0; i < lb.counts.size(); ++i)
      h.bins.push_back({static_cast<double>(lb.low_ns + static_cast<std::int64_t>(i) * lb.width_ns) / 1e3,
                        static_cast<double>(lb.low_ns + static_cast<std::int64_t>(i + 1) * lb.width_ns) / 1e3,
                        static_cast<double>(lb.counts[i])});
    if (const auto bound = bound_of(c, id))
      h.x_limits.push_back({static_cast<double>(*bound) / 1e3, fmt::format("RTA response bound {} us", us_text(static_cast<double>(*bound)))});
    s += html::render(h);
  }
  return s + "</div>\n";
}

// Appends to `out` in place: with thousands of identifiers the section is tens of MB.
void append_ids_section(TextChunks& out, const ReportContext& c,
                        const std::map<std::string, std::vector<const Check*>>& failed_by_group) {
  const Metrics& m = *c.metrics;
  html::Table t;
  t.id = "ids";
  t.caption = "Per identifier (failing rows first; a click on a row shows its histograms)";
  t.columns = {{"id", true},           {"name", false},          {"sender", false},        {"format", false},
               {"count", true},        {"rate [Hz]", true},      {"cycle [ms]", true},     {"period mean [ms]", true},
               {"period min [ms]", true}, {"period max [ms]", true}, {"jitter std [us]", true}, {"jitter p-p [us]", true},
               {"release jitter [us]", true}, {"missed", true},   {"late", true},           {"latency p99 [us]", true},
               {"latency max [us]", true}, {"response max [us]", true}, {"RTA bound [us]", true}};
  for (const IdMetrics& s : m.ids) {
    const MessageInfo* info = c.info(s.id, s.extended);
    const auto bound = bound_of(c, s);
    const bool p = s.periods > 0;
    html::Row r;
    r.id = row_anchor(s);
    r.detail = hist_anchor(s);
    std::vector<std::string> why;
    if (const auto it = failed_by_group.find("id." + hex_id(s.id, s.extended)); it != failed_by_group.end())
      for (const Check* ch : it->second) why.push_back(ch->detail);
    if (over_bound(c, s) && why.empty()) why.push_back("response above the RTA bound");
    r.failing = !why.empty();
    for (const std::string& w : why) r.why += (r.why.empty() ? "" : "; ") + w;
    const auto num_ms = [](double ns) { return html::Cell::number(ns / 1e6, 3); };
    const auto num_us = [](double ns) { return html::Cell::number(ns / 1e3, 1); };
    r.cells = {
        {hex_id(s.id, s.extended), static_cast<double>(s.extended ? (s.id | 0x80000000U) : s.id)},
        html::Cell::text(info ? info->name : ""),
        html::Cell::text(info ? info->sender : ""),
        html::Cell::text(s.brs ? "FD BRS" : s.fd ? "FD" : "CAN"),
        html::Cell::number(static_cast<double>(s.count), 0),
        html::Cell::number(s.rate_hz, 2),
        s.cycle_ns ? num_ms(static_cast<double>(*s.cycle_ns)) : html::Cell::blank(),
        p ? num_ms(s.period_mean_ns) : html::Cell::blank(),
        p ? num_ms(static_cast<double>(s.period_min_ns)) : html::Cell::blank(),
        p ? num_ms(static_cast<double>(s.period_max_ns)) : html::Cell::blank(),
        p ? num_us(s.jitter_std_ns) : html::Cell::blank(),
        p ? num_us(static_cast<double>(s.jitter_pp_ns)) : html::Cell::blank(),
        s.release_jitter_ns ? num_us(static_cast<double>(*s.release_jitter_ns)) : html::Cell::blank(),
        s.cycle_ns ? html::Cell::number(static_cast<double>(s.missed), 0) : html::Cell::blank(),
        s.cycle_ns ? html::Cell::number(static_cast<double>(s.late), 0) : html::Cell::blank(),
        s.latency.samples ? num_us(static_cast<double>(s.latency.p99_ns)) : html::Cell::blank(),
        s.latency.samples ? num_us(static_cast<double>(s.latency.max_ns)) : html::Cell::blank(),
        s.response.samples ? num_us(static_cast<double>(s.response.max_ns)) : html::Cell::blank(),
        bound ? num_us(static_cast<double>(*bound)) : html::Cell::blank(),
    };
    t.rows.push_back(std::move(r));
  }
  out += "<section id=\"identifiers\"><h2>Identifiers</h2>\n<p>Latency: " +
         escape(latency_method_note(m.latency_method)) + ".</p>\n";
  out += html::render(t);

  html::BarsPlot bars;
  bars.id = "plot-latency-per-id";
  bars.title = fmt::format("Latency and response time per identifier ({} latency)", to_string(m.latency_method));
  bars.x = {"time from queue", "us"};
  bars.series = {"response max", "latency max"};
  if (c.rta) bars.tick_name = "RTA response bound";
  html::BarsPlot jitter;
  jitter.id = "plot-jitter-per-id";
  jitter.title = "Period jitter per identifier";
  jitter.x = {"period jitter", "us"};
  jitter.series = {"standard deviation", "peak to peak"};
  for (const IdMetrics& s : m.ids) {
    const MessageInfo* info = c.info(s.id, s.extended);
    const std::string label = hex_id(s.id, s.extended) + (info ? " " + info->name.substr(0, 22) : "");
    const bool failing = failed_by_group.count("id." + hex_id(s.id, s.extended)) > 0 || over_bound(c, s);
    const auto bound = bound_of(c, s);
    bars.rows.push_back({label,
                         {static_cast<double>(s.response.max_ns) / 1e3, static_cast<double>(s.latency.max_ns) / 1e3},
                         bound ? static_cast<double>(*bound) / 1e3 : -1.0,
                         failing});
    jitter.rows.push_back({label, {s.jitter_std_ns / 1e3, static_cast<double>(s.jitter_pp_ns) / 1e3}, -1.0, failing});
  }
  if (!m.ids.empty()) out += html::render(bars) + html::render(jitter);

  const DurationHistogram& all = m.latency_all;
  if (all.count() > 0) {
    const LinearBins lb = linear_bins(all, 40);
    html::HistogramPlot h;
    h.id = "plot-latency-histogram";
    h.title = fmt::format("Latency of every frame, queue to SOF ({})", to_string(m.latency_method));
    h.x = {"latency", "us"};
    h.y = {"frames", ""};
    h.width = 900;
    h.height = 240;
    for (std::size_t i = 0; i < lb.counts.size(); ++i)
      h.bins.push_back({static_cast<double>(lb.low_ns + static_cast<std::int64_t>(i) * lb.width_ns) / 1e3,
                        static_cast<double>(lb.low_ns + static_cast<std::int64_t>(i + 1) * lb.width_ns) / 1e3,
                        static_cast<double>(lb.counts[i])});
    out += html::render(h);
  }
  out += "<h3>Histograms per identifier</h3>\n";
  for (const IdMetrics& s : m.ids) out += id_histograms(c, s);
  out += "</section>\n";
}

// The DBC signals chosen (requirements' plot_signals or the defaults the DBC holds),
// decoded from the trace over time, with the markers of every time axis.
std::string signals_section(const ReportContext& c) {
  if (c.plot_signals.empty()) return "";
  std::string h = "<section id=\"signals\"><h2>Signals</h2>\n";
  std::vector<html::SignalSeries> seen;
  std::string missing;
  for (const html::SignalSeries& s : c.signals) {
    if (s.points.empty()) missing += (missing.empty() ? "" : ", ") + s.name;
    else seen.push_back(s);
  }
  if (!missing.empty()) h += "<p>Not on the bus: " + escape(missing) + ".</p>\n";
  const double end = std::max(1e-3, static_cast<double>(c.metrics->bus.duration_ns) / 1e9);
  if (!seen.empty())
    h += html::render_signal_plots("plot-signals", "Decoded from the trace: ", seen, time_markers(*c.metrics),
                                   {"time since start", "s", 0, end, true});
  return h + "</section>\n";
}

std::string errors_section(const ReportContext& c) {
  const Metrics& m = *c.metrics;
  const ErrorMetrics& e = m.errors;
  std::string h = "<section id=\"errors\"><h2>Errors</h2>\n<table><tr>";
  for (int i = 0; i < kErrorClassBits; ++i) h += fmt::format("<th>{}</th>", error_class_name(i));
  h += "</tr><tr>";
  for (int i = 0; i < kErrorClassBits; ++i) h += fmt::format("<td class=\"n\">{}</td>", e.by_class[static_cast<std::size_t>(i)]);
  h += "</tr></table>\n";
  if (!e.nodes.empty()) {
    h += "<table><tr><th>node</th><th class=\"n\">error frames</th><th class=\"n\">max TEC</th><th class=\"n\">max REC</th>"
         "<th>state</th><th class=\"n\">bus-off</th><th class=\"n\">bus-off total [ms]</th><th class=\"n\">longest [ms]</th></tr>\n";
    for (const NodeErrors& n : e.nodes)
      h += fmt::format("<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td>"
                       "<td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>\n",
                       n.node < 0 ? "bus" : fmt::format("node {}", n.node), n.error_frames,
                       n.max_tec < 0 ? "" : std::to_string(n.max_tec), n.max_rec < 0 ? "" : std::to_string(n.max_rec),
                       can::to_string(n.state), n.bus_off_count, ms_text(static_cast<double>(n.bus_off_total_ns)),
                       ms_text(static_cast<double>(n.bus_off_max_ns)));
    h += "</table>\n";
  }
  if (e.events.empty() && e.bus_off.empty()) return h + "<p>No error frames.</p></section>\n";
  // Error frames counted over time, one step series per class seen; bus-off and state
  // changes as markers.
  const double t0 = static_cast<double>(m.bus.frames ? m.bus.start_ns : e.events.front().time_ns);
  html::LinePlot p;
  p.id = "plot-errors";
  p.title = "Error frames over time, by class (cumulative), with controller state changes";
  p.x = {"time since start", "s"};
  p.y = {"error frames", ""};
  std::array<html::Series, kErrorClassBits> by_class;
  std::array<double, kErrorClassBits> count{};
  for (int b = 0; b < kErrorClassBits; ++b) {
    by_class[static_cast<std::size_t>(b)].name = error_class_name(b);
    by_class[static_cast<std::size_t>(b)].step = true;
    by_class[static_cast<std::size_t>(b)].points.emplace_back(0.0, 0.0);
  }
  for (const ErrorEvent& ev : e.events) {
    const double x = (static_cast<double>(ev.time_ns) - t0) / 1e9;
    for (int b = 0; b < kErrorClassBits; ++b)
      if (ev.error_class & (1U << b)) by_class[static_cast<std::size_t>(b)].points.emplace_back(x, ++count[static_cast<std::size_t>(b)]);
  }
  const double end = std::max(static_cast<double>(m.bus.end_ns) - t0, 0.0) / 1e9;
  for (int b = 0; b < kErrorClassBits; ++b) {
    auto& s = by_class[static_cast<std::size_t>(b)];
    if (count[static_cast<std::size_t>(b)] == 0) continue;
    s.points.emplace_back(end, count[static_cast<std::size_t>(b)]);
    s.colour = html::palette(static_cast<std::size_t>(b));
    p.series.push_back(std::move(s));
  }
  if (p.series.empty()) p.series.push_back({"error frames", "", {{0.0, 0.0}, {end, 0.0}}, true, ""});
  p.markers = time_markers(m);
  return h + html::render(p) + "</section>\n";
}

}  // namespace

namespace {
void append_report_html_body(TextChunks& h, const ReportContext& c);
}  // namespace

TextChunks report_html_chunks(const ReportContext& c) {
  TextChunks h;
  h += html::page_open("cananalyze report");
  append_report_html_body(h, c);
  h += html::page_close();
  return h;
}

std::string report_html(const ReportContext& c) { return report_html_chunks(c).joined(); }

std::string report_html_body(const ReportContext& c) {
  TextChunks h;
  append_report_html_body(h, c);
  return h.joined();
}

namespace {
void append_report_html_body(TextChunks& h, const ReportContext& c) {
  const Metrics& m = *c.metrics;
  const BusMetrics& b = m.bus;
  std::map<std::string, std::vector<const Check*>> failed_by_group;
  for (const Check& ch : c.checks)
    if (!ch.passed) failed_by_group[ch.group].push_back(&ch);

  h += fmt::format("<h1>CAN bus report: <span class=\"{}\">{}</span></h1>\n", c.passed() ? "pass" : "fail",
                   c.passed() ? "PASS" : "FAIL");
  h += "<p>Inputs: ";
  for (const std::string& in : c.inputs) h += "<code>" + escape(in) + "</code> ";
  if (!c.dbc_path.empty()) h += "&middot; DBC <code>" + escape(c.dbc_path) + "</code> ";
  if (!c.requirements_path.empty()) h += "&middot; requirements <code>" + escape(c.requirements_path) + "</code>";
  h += "</p>\n";

  // Failures first, each with a link to what shows it.
  std::size_t failures = 0;
  for (const Check& ch : c.checks) failures += ch.passed ? 0 : 1;
  if (failures > 0) {
    h += fmt::format("<section id=\"failures\"><h2>Failures ({})</h2><ul>\n", failures);
    for (const Check& ch : c.checks) {
      if (ch.passed) continue;
      h += fmt::format("<li><span class=\"fail\">FAIL</span> {}: {} <a class=\"evidence\" href=\"#{}\">evidence</a></li>\n",
                       escape(check_title(c, ch)), escape(ch.detail), evidence_of(c, ch));
    }
    h += "</ul></section>\n";
  }

  h += "<section id=\"bus\"><h2>Bus</h2>\n<table>";
  const auto row = [&](const std::string& k, const std::string& v) {
    h += "<tr><th>" + k + "</th><td class=\"n\">" + v + "</td></tr>";
  };
  row("bitrate", fmt::format("{} bit/s", b.bitrate_bps));
  if (b.fd_frames > 0 || b.data_bitrate_bps != b.bitrate_bps)
    row("CAN FD data bitrate", fmt::format("{} bit/s ({} frames)", b.data_bitrate_bps, can::to_string(b.fd_format)));
  row("frames", fmt::format("{} ({} remote, {} extended, {} CAN FD, {} with BRS)", b.frames, b.remote_frames,
                            b.extended_frames, b.fd_frames, b.brs_frames));
  row("duration", fmt::format("{} s", html::format_fixed(static_cast<double>(b.duration_ns) / 1e9, 3)));
  row("mean load exact / worst case / no stuffing",
      fmt::format("{:.2f} % / {:.2f} % / {:.2f} %", b.load_mean_exact * 100, b.load_mean_worst_case * 100,
                  b.load_mean_no_stuffing * 100));
  row("bits exact (nominal + data phase)", fmt::format("{} ({} + {})", b.bits_exact, b.bits_nominal, b.bits_data));
  row("error frames (bus errors)", fmt::format("{} ({}), {} bits = {:.3f} % of the bus", b.error_frames,
                                               m.errors.bus_errors, b.error_bits, b.error_load * 100));
  h += "</table>\n";
  html::Table windows;
  windows.id = "windows";
  windows.filter = false;
  windows.columns = {{"window [ms]", true}, {"windows", true}, {"mean [%]", true}, {"p50 [%]", true}, {"p90 [%]", true},
                     {"p99 [%]", true},     {"peak [%]", true}, {"peak window from [s]", true}};
  for (const WindowSeries& w : b.windows) {
    // The peak window starts at a multiple of its size from time 0; the first one may
    // begin before the first frame: it is shown from the start (0 s).
    const double from = std::max(0.0, static_cast<double>(w.peak_start_ns - b.start_ns) / 1e9);
    html::Row r;
    r.cells = {html::Cell::number(static_cast<double>(w.window_ns) / 1e6, 0),
                             html::Cell::number(static_cast<double>(w.windows_counted), 0), html::Cell::number(w.mean * 100, 2),
                             html::Cell::number(w.p50 * 100, 2), html::Cell::number(w.p90 * 100, 2),
                             html::Cell::number(w.p99 * 100, 2), html::Cell::number(w.peak * 100, 2),
                             html::Cell::number(from, 3)};
    windows.rows.push_back(std::move(r));
  }
  h += html::render(windows) + load_section(c) + "</section>\n";
  h += signals_section(c);

  append_ids_section(h, c, failed_by_group);

  if (c.rta) {
    h += fmt::format("<section id=\"rta\"><h2>Response-time analysis</h2>\n<p>{}; bit time {} ns; utilisation {:.2f} %; {}.</p>\n",
                     escape(rta_method_text(*c.rta)), c.rta->bit_time_ns, c.rta->utilisation * 100,
                     c.rta->schedulable ? "every message schedulable" : "<span class=\"fail\">NOT schedulable</span>");
    html::Table t;
    t.id = "rta-table";
    t.columns = {{"id", true},     {"name", false},  {"C [us]", true},    {"T [ms]", true}, {"J [us]", true}, {"D [ms]", true},
                 {"B [us]", true}, {"busy [us]", true}, {"Q", true}, {"R [us]", true}, {"schedulable", false}};
    for (const RtaResult& r : c.rta->results) {
      html::Row row_;
      row_.failing = !r.schedulable;
      if (!r.schedulable) row_.why = r.response_ns ? "response bound beyond the deadline" : r.unbounded_reason;
      row_.cells = {{hex_id(r.message.id, r.message.extended), static_cast<double>(r.message.id)},
                    html::Cell::text(r.message.name),
                    html::Cell::number(static_cast<double>(r.transmission_ns) / 1e3, 1),
                    r.message.arrival == Arrival::unbounded ? html::Cell::text("event") : html::Cell::number(r.message.period_ns / 1e6, 3),
                    html::Cell::number(r.message.jitter_ns / 1e3, 1),
                    html::Cell::number(static_cast<double>(r.deadline_ns) / 1e6, 3),
                    html::Cell::number(static_cast<double>(r.blocking_ns) / 1e3, 1),
                    r.converged ? html::Cell::number(static_cast<double>(r.busy_period_ns) / 1e3, 1) : html::Cell{"&infin;", {}},
                    r.converged ? html::Cell::number(static_cast<double>(r.instances), 0) : html::Cell::blank(),
                    r.response_ns ? html::Cell::number(static_cast<double>(*r.response_ns) / 1e3, 1)
                                  : html::Cell{"&infin; (" + escape(r.unbounded_reason) + ")", {}},
                    html::Cell::text(r.schedulable ? "yes" : "no")};
      t.rows.push_back(std::move(row_));
    }
    h += html::render(t) + "</section>\n";
  }

  h += errors_section(c);

  h += "<section id=\"checks\"><h2>Checks</h2>\n";
  if (c.checks.empty()) {
    h += "<p>No requirements given.</p>\n";
  } else {
    html::Table t;
    t.id = "checks-table";
    t.caption = "Checks (failing first)";
    t.columns = {{"check", false}, {"verdict", false}, {"measured", true}, {"limit", true}, {"unit", false},
                 {"detail", false}, {"evidence", false}};
    for (const Check& ch : c.checks) {
      html::Row r;
      r.failing = !ch.passed;
      if (r.failing) r.why = ch.detail;
      r.cells = {html::Cell::text(check_title(c, ch)),
                 {fmt::format("<span class=\"{}\">{}</span>", ch.passed ? "pass" : "fail", verdict_word(ch)),
                  std::nullopt},
                 ch.measured ? html::Cell{html::format_number(*ch.measured, 6), *ch.measured} : html::Cell::text("n/a"),
                 {html::format_number(ch.limit, 6), ch.limit},
                 html::Cell::text(ch.unit),
                 html::Cell::text(ch.detail),
                 {ch.passed ? fmt::format("<a href=\"#{}\">shown in</a>", evidence_of(c, ch))
                            : fmt::format("<a class=\"evidence\" href=\"#{}\">evidence</a>", evidence_of(c, ch)),
                  std::nullopt}};
      t.rows.push_back(std::move(r));
    }
    h += html::render(t);
  }
  h += "</section>\n";
}

}  // namespace

}  // namespace hil::analyzer
