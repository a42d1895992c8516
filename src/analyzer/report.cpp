// Every report of one ReportContext but the HTML page (report_html.cpp): JSON, JUnit XML,
// the terminal text, kept together so they agree.
#include "analyzer/report.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <system_error>

#include <fmt/format.h>

#include "analyzer/html_plot.hpp"
#include "can/atomic_file.hpp"
#include "can/folder_lock.hpp"

namespace hil::analyzer {
namespace {

using nlohmann::json;
// The one escape of every markup file (JUnit XML as the HTML pages): html_plot.hpp.
using html::escape;

std::string hex_id(std::uint32_t id, bool extended) {
  return extended ? fmt::format("0x{:08X}", id) : fmt::format("0x{:03X}", id);
}

template <typename T>
json nullable(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

std::optional<TimeNs> rta_bound(const ReportContext& c, const IdMetrics& m) {
  if (!c.rta) return std::nullopt;
  const RtaResult* r = c.rta->find(m.id, m.extended);
  if (!r) return std::nullopt;
  return r->response_ns;
}

const char* verdict_of(const Check& ch) { return !ch.passed ? "fail" : ch.warning ? "warning" : "pass"; }

}  // namespace

std::string rta_method_text(const RtaReport& rta) {
  bool work_conserving = false;
  for (const RtaResult& r : rta.results) work_conserving = work_conserving || r.method == "work-conserving";
  std::string s = "Davis, Burns, Bril, Lukkien 2007 (revised)";
  if (work_conserving) s += "; nodes without a highest-priority-first transmit path: work-conserving queue bound "
                            "(Davis and Navet 2012) at the node's lowest priority";
  s += "; worst-case stuffing";
  if (rta.errors.any()) {
    s += fmt::format("; errors (Tindell and Burns 1994): burst of {}", rta.errors.burst);
    if (rta.errors.interval_ns > 0) s += fmt::format(", then one every {:.6g} ms", rta.errors.interval_ns / 1e6);
    s += fmt::format(", {} bits per error signal plus the longest frame hit", rta.errors.error_frame_bits);
  } else {
    s += "; error-free bus";
  }
  return s;
}

namespace {

std::optional<bool> exceeds(const ReportContext& c, const IdMetrics& m) {
  const auto bound = rta_bound(c, m);
  if (!bound || m.response.samples == 0) return std::nullopt;
  return m.response.max_ns > *bound;
}

std::string ms(double ns) { return fmt::format("{:.3f}", ns / 1e6); }
std::string us(double ns) { return fmt::format("{:.1f}", ns / 1e3); }

std::string state_name(can::ControllerState s) { return can::to_string(s); }


}  // namespace

bool ReportContext::passed() const {
  return std::all_of(checks.begin(), checks.end(), [](const Check& c) { return c.passed; });
}

const MessageInfo* ReportContext::info(std::uint32_t id, bool extended) const {
  const auto it = catalogue.find(message_key(id, extended));
  return it == catalogue.end() ? nullptr : &it->second;
}

std::string latency_method_note(LatencyStats::Method method) {
  switch (method) {
    case LatencyStats::Method::exact:
      return "exact: the source records when each frame was queued; latency = SOF - queue "
             "time, response = end of frame - queue time";
    case LatencyStats::Method::estimated:
      return "estimated: the trace has no queue times. A frame that starts back-to-back with "
             "the previous one may have been pending since that busy period began, but not "
             "before its own previous instance ended; latency = SOF - max(busy-period start, "
             "end of the previous instance), 0 after an idle bus. SOF = end-of-frame timestamp "
             "- (exact length - 3 intermission bits) x bit time. An upper estimate, not a "
             "measurement";
    case LatencyStats::Method::none: return "none: no frames";
  }
  return "";
}

json report_json(const ReportContext& c) {
  const Metrics& m = *c.metrics;
  const BusMetrics& b = m.bus;
  json j;
  j["schema"] = kReportSchema;
  j["tool"] = {{"name", "cananalyze"}, {"version", "0.1.0"}};
  j["inputs"] = c.inputs;
  if (c.dropped_by_kernel) j["dropped_by_kernel"] = *c.dropped_by_kernel;
  json windows_ms = json::array();
  for (const WindowSeries& w : b.windows) windows_ms.push_back(static_cast<double>(w.window_ns) / 1e6);
  j["config"] = {{"bitrate", b.bitrate_bps},
                 {"data_bitrate", b.data_bitrate_bps},
                 {"fd_format", can::to_string(b.fd_format)},
                 {"mode", can::to_string(b.mode)},
                 {"windows_ms", windows_ms},
                 {"dbc", c.dbc_path.empty() ? json(nullptr) : json(c.dbc_path)},
                 {"requirements", c.requirements_path.empty() ? json(nullptr) : json(c.requirements_path)}};

  json windows = json::array();
  for (const WindowSeries& w : b.windows) {
    windows.push_back({{"window_ns", w.window_ns},
                       {"count", w.windows_counted},
                       {"mean", w.mean},
                       {"peak", w.peak},
                       {"peak_start_ns", w.peak_start_ns},
                       {"p50", w.p50},
                       {"p90", w.p90},
                       {"p95", w.p95},
                       {"p99", w.p99}});
  }
  j["bus"] = {{"frames", b.frames},
              {"remote_frames", b.remote_frames},
              {"extended_frames", b.extended_frames},
              {"fd_frames", b.fd_frames},
              {"brs_frames", b.brs_frames},
              {"error_frames", b.error_frames},
              {"bits_exact", b.bits_exact},
              {"bits_nominal", b.bits_nominal},
              {"bits_data", b.bits_data},
              {"bits_exact_canbusload", b.bits_exact_canbusload},
              {"bits_worst_case", b.bits_worst_case},
              {"bits_no_stuffing", b.bits_no_stuffing},
              {"error_bits", b.error_bits},
              {"start_ns", b.start_ns},
              {"end_ns", b.end_ns},
              {"duration_ns", b.duration_ns},
              {"load_mean", b.load_mean},
              {"load_mean_exact", b.load_mean_exact},
              {"load_mean_worst_case", b.load_mean_worst_case},
              {"load_mean_no_stuffing", b.load_mean_no_stuffing},
              {"error_load", b.error_load},
              {"out_of_order", b.out_of_order},
              {"windows", windows}};
  j["latency_method"] = to_string(m.latency_method);
  j["latency_method_note"] = latency_method_note(m.latency_method);

  json ids = json::array();
  for (const IdMetrics& s : m.ids) {
    const MessageInfo* info = c.info(s.id, s.extended);
    const bool periods = s.periods > 0;
    const bool lat = s.latency.samples > 0;
    const bool resp = s.response.samples > 0;
    const auto bound = rta_bound(c, s);
    ids.push_back({
        {"id", s.id},
        {"id_hex", hex_id(s.id, s.extended)},
        {"extended", s.extended},
        {"name", info ? json(info->name) : json(nullptr)},
        {"sender", info && !info->sender.empty() ? json(info->sender) : json(nullptr)},
        {"count", s.count},
        {"remote_count", s.remote_count},
        {"dlc", s.dlc},
        {"fd", s.fd},
        {"brs", s.brs},
        {"rate_hz", s.rate_hz},
        {"first_ns", s.first_ns},
        {"last_ns", s.last_ns},
        {"period_mean_ns", periods ? json(s.period_mean_ns) : json(nullptr)},
        {"period_min_ns", periods ? json(s.period_min_ns) : json(nullptr)},
        {"period_max_ns", periods ? json(s.period_max_ns) : json(nullptr)},
        {"jitter_std_ns", periods ? json(s.jitter_std_ns) : json(nullptr)},
        {"jitter_pp_ns", periods ? json(s.jitter_pp_ns) : json(nullptr)},
        {"longest_gap_ns", periods ? json(s.longest_gap_ns) : json(nullptr)},
        {"longest_gap_at_ns", periods ? json(s.longest_gap_at_ns) : json(nullptr)},
        {"cycle_ns", nullable(s.cycle_ns)},
        {"release_jitter_ns", nullable(s.release_jitter_ns)},
        {"missed", s.cycle_ns ? json(s.missed) : json(nullptr)},
        {"late", s.cycle_ns ? json(s.late) : json(nullptr)},
        {"out_of_order", s.out_of_order},
        {"bits_exact", s.bits_exact},
        {"load_share", b.bits_exact ? static_cast<double>(s.bits_exact) / static_cast<double>(b.bits_exact) : 0.0},
        {"latency_method", to_string(s.latency.method)},
        {"latency_min_ns", lat ? json(s.latency.min_ns) : json(nullptr)},
        {"latency_mean_ns", lat ? json(s.latency.mean_ns) : json(nullptr)},
        {"latency_p50_ns", lat ? json(s.latency.p50_ns) : json(nullptr)},
        {"latency_p90_ns", lat ? json(s.latency.p90_ns) : json(nullptr)},
        {"latency_p99_ns", lat ? json(s.latency.p99_ns) : json(nullptr)},
        {"latency_max_ns", lat ? json(s.latency.max_ns) : json(nullptr)},
        {"response_p99_ns", resp ? json(s.response.p99_ns) : json(nullptr)},
        {"response_max_ns", resp ? json(s.response.max_ns) : json(nullptr)},
        {"rta_bound_ns", nullable(bound)},
        {"exceeds_rta_bound", nullable(exceeds(c, s))},
    });
  }
  j["ids"] = ids;

  if (c.rta) {
    json msgs = json::array();
    for (const RtaResult& r : c.rta->results) {
      msgs.push_back({{"id", r.message.id},
                      {"id_hex", hex_id(r.message.id, r.message.extended)},
                      {"extended", r.message.extended},
                      {"name", r.message.name},
                      {"sender", r.message.sender},
                      {"data_bytes", r.message.data_bytes},
                      {"arrival", to_string(r.message.arrival)},
                      {"from_trace", r.message.from_trace},
                      {"period_ns", r.message.arrival == Arrival::unbounded ? json(nullptr) : json(r.message.period_ns)},
                      {"jitter_ns", r.message.jitter_ns},
                      {"method", r.method},
                      {"level_id", nullable(r.level_id)},
                      {"error_ns", r.error_ns},
                      {"unbounded_reason", r.response_ns ? json(nullptr) : json(r.unbounded_reason)},
                      {"deadline_ns", r.deadline_ns},
                      {"transmission_ns", r.transmission_ns},
                      {"blocking_ns", r.blocking_ns},
                      {"busy_period_ns", r.converged ? json(r.busy_period_ns) : json(nullptr)},
                      {"instances", r.converged ? json(r.instances) : json(nullptr)},
                      {"response_ns", nullable(r.response_ns)},
                      {"schedulable", r.schedulable}});
    }
    j["rta"] = {{"method", rta_method_text(*c.rta)},
                {"bitrate", c.rta->bitrate_bps},
                {"bit_time_ns", c.rta->bit_time_ns},
                {"utilisation", c.rta->utilisation},
                {"schedulable", c.rta->schedulable},
                {"messages", msgs}};
  } else {
    j["rta"] = nullptr;
  }

  const ErrorMetrics& e = m.errors;
  json by_class = json::object();
  for (int i = 0; i < kErrorClassBits; ++i) by_class[error_class_name(i)] = e.by_class[static_cast<std::size_t>(i)];
  static constexpr const char* kProt[8] = {"bit", "form", "stuff", "bit0", "bit1", "overload", "active", "tx"};
  json prot = json::object();
  for (int i = 0; i < 8; ++i) prot[kProt[i]] = e.protocol_types[static_cast<std::size_t>(i)];
  json nodes = json::array();
  for (const NodeErrors& n : e.nodes) {
    nodes.push_back({{"node", n.node},
                     {"error_frames", n.error_frames},
                     {"max_tec", n.max_tec < 0 ? json(nullptr) : json(n.max_tec)},
                     {"max_rec", n.max_rec < 0 ? json(nullptr) : json(n.max_rec)},
                     {"state", state_name(n.state)},
                     {"bus_off_count", n.bus_off_count},
                     {"bus_off_total_ns", n.bus_off_total_ns},
                     {"bus_off_max_ns", n.bus_off_max_ns}});
  }
  json transitions = json::array();
  for (const StateTransition& t : e.transitions) {
    transitions.push_back({{"time_ns", t.time_ns},
                           {"node", t.node},
                           {"from", state_name(t.from)},
                           {"to", state_name(t.to)},
                           {"tec", t.tec < 0 ? json(nullptr) : json(t.tec)},
                           {"rec", t.rec < 0 ? json(nullptr) : json(t.rec)}});
  }
  json bus_off = json::array();
  for (const BusOffEpisode& o : e.bus_off) {
    bus_off.push_back({{"node", o.node},
                       {"start_ns", o.start_ns},
                       {"end_ns", o.end_ns},
                       {"duration_ns", o.duration_ns()},
                       {"open", o.open}});
  }
  j["errors"] = {{"error_frames", e.error_frames},
                 {"bus_errors", e.bus_errors},
                 {"by_class", by_class},
                 {"protocol_types", prot},
                 {"nodes", nodes},
                 {"transitions", transitions},
                 {"bus_off", bus_off},
                 {"events_dropped", e.events_dropped}};

  json checks = json::array();
  for (const Check& ch : c.checks) {
    checks.push_back({{"name", ch.name},
                      {"group", ch.group},
                      {"passed", ch.passed},
                      {"verdict", verdict_of(ch)},
                      {"estimated", ch.estimated},
                      {"measured", nullable(ch.measured)},
                      {"limit", ch.limit},
                      {"unit", ch.unit},
                      {"detail", ch.detail},
                      {"line", ch.mark.line ? json(ch.mark.line) : json(nullptr)}});
  }
  j["checks"] = checks;
  j["verdict"] = c.passed() ? "pass" : "fail";
  return j;
}

std::string junit_xml(const ReportContext& c) {
  std::size_t failures = 0;
  for (const Check& ch : c.checks)
    if (!ch.passed) ++failures;
  char stamp[32] = "1970-01-01T00:00:00";
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  if (now != static_cast<std::time_t>(-1) && gmtime_r(&now, &tm) != nullptr)
    std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);
  std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += fmt::format("<testsuites name=\"cananalyze\" tests=\"{}\" failures=\"{}\" errors=\"0\" time=\"0\">\n",
                     c.checks.size(), failures);
  out += fmt::format(
      "  <testsuite name=\"cananalyze\" tests=\"{}\" failures=\"{}\" errors=\"0\" skipped=\"0\" time=\"0\" "
      "timestamp=\"{}\" hostname=\"localhost\" id=\"0\" package=\"cananalyze\">\n",
      c.checks.size(), failures, stamp);
  out += "    <properties>\n";
  for (const std::string& in : c.inputs)
    out += fmt::format("      <property name=\"input\" value=\"{}\"/>\n", escape(in));
  if (!c.dbc_path.empty()) out += fmt::format("      <property name=\"dbc\" value=\"{}\"/>\n", escape(c.dbc_path));
  if (!c.requirements_path.empty())
    out += fmt::format("      <property name=\"requirements\" value=\"{}\"/>\n", escape(c.requirements_path));
  out += "    </properties>\n";
  for (const Check& ch : c.checks) {
    out += fmt::format("    <testcase name=\"{}\" classname=\"cananalyze.{}\" time=\"0\"", escape(ch.name),
                       escape(ch.group));
    if (ch.passed && ch.warning) {
      out += fmt::format(">\n      <system-out>WARNING: {}</system-out>\n    </testcase>\n", escape(ch.detail));
    } else if (ch.passed) {
      out += "/>\n";
    } else {
      const std::string where = ch.mark.line ? fmt::format(" ({}:{})", c.requirements_path, ch.mark.line) : "";
      out += fmt::format(">\n      <failure message=\"{}\" type=\"limit\">{}{}</failure>\n    </testcase>\n",
                         escape(ch.detail), escape(ch.detail), escape(where));
    }
  }
  out += "    <system-out/>\n    <system-err/>\n  </testsuite>\n</testsuites>\n";
  return out;
}

std::string summary_text(const ReportContext& c) {
  const Metrics& m = *c.metrics;
  const BusMetrics& b = m.bus;
  std::string s;
  s += fmt::format("bus: {} frames, {} error frames, {:.3f} s at {} bit/s\n", b.frames, b.error_frames,
                   static_cast<double>(b.duration_ns) / 1e9, b.bitrate_bps);
  if (b.fd_frames > 0) {
    s += fmt::format("CAN FD: {} frames ({} with BRS, data phase at {} bit/s); bits {} nominal + {} data\n",
                     b.fd_frames, b.brs_frames, b.data_bitrate_bps, b.bits_nominal, b.bits_data);
  }
  s += fmt::format("load mean: {:.2f} % exact, {:.2f} % worst case, {:.2f} % no stuffing; errors {:.3f} %\n",
                   b.load_mean_exact * 100, b.load_mean_worst_case * 100, b.load_mean_no_stuffing * 100,
                   b.error_load * 100);
  for (const WindowSeries& w : b.windows)
    s += fmt::format("  {:>6} ms windows: mean {:6.2f} %  p99 {:6.2f} %  peak {:6.2f} %\n",
                     static_cast<double>(w.window_ns) / 1e6, w.mean * 100, w.p99 * 100, w.peak * 100);
  s += fmt::format("latency: {}\n", to_string(m.latency_method));
  s += fmt::format("{:<10} {:<18} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8}\n", "id", "name", "count",
                   "period", "min", "max", "jit std", "lat max", "RTA", "flag");
  s += fmt::format("{:<10} {:<18} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8}\n", "", "", "", "[ms]", "[ms]",
                   "[ms]", "[us]", "[us]", "[us]", "");
  for (const IdMetrics& id : m.ids) {
    const MessageInfo* info = c.info(id.id, id.extended);
    const auto bound = rta_bound(c, id);
    const bool p = id.periods > 0;
    s += fmt::format("{:<10} {:<18} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8}\n", hex_id(id.id, id.extended),
                     info ? info->name.substr(0, 18) : "", id.count, p ? ms(id.period_mean_ns) : "-",
                     p ? ms(static_cast<double>(id.period_min_ns)) : "-",
                     p ? ms(static_cast<double>(id.period_max_ns)) : "-", p ? us(id.jitter_std_ns) : "-",
                     id.latency.samples ? us(static_cast<double>(id.latency.max_ns)) : "-",
                     bound ? us(static_cast<double>(*bound)) : "-", exceeds(c, id).value_or(false) ? "OVER RTA" : "");
  }
  if (m.errors.error_frames > 0) {
    s += "errors:";
    for (int i = 0; i < kErrorClassBits; ++i)
      if (m.errors.by_class[static_cast<std::size_t>(i)])
        s += fmt::format(" {} {}", error_class_name(i), m.errors.by_class[static_cast<std::size_t>(i)]);
    s += fmt::format("; bus-off episodes {}\n", m.errors.bus_off.size());
  }
  std::size_t failed = 0;
  for (const Check& ch : c.checks) {
    if (!ch.passed) ++failed;
    s += fmt::format("{} {:<40} {}\n", !ch.passed ? "FAIL" : ch.warning ? "WARN" : "PASS", ch.name, ch.detail);
  }
  s += fmt::format("verdict: {} ({} checks, {} failed)\n", c.passed() ? "PASS" : "FAIL", c.checks.size(), failed);
  return s;
}

std::string rta_text(const RtaReport& rta, const std::map<std::uint32_t, MessageInfo>& catalogue) {
  std::string s = fmt::format("response-time analysis at {} bit/s, bit time {} ns, utilisation {:.2f} %\nmethod: {}\n",
                              rta.bitrate_bps, rta.bit_time_ns, rta.utilisation * 100, rta_method_text(rta));
  s += fmt::format("{:<10} {:<22} {:<10} {:>8} {:>9} {:>9} {:>9} {:>9} {:>4} {:>10} {:>5}\n", "id", "name", "sender",
                   "C [us]", "T [ms]", "J [us]", "D [ms]", "B [us]", "Q", "R [us]", "ok");
  std::string notes;
  for (const RtaResult& r : rta.results) {
    std::string name = r.message.name;
    std::string sender = r.message.sender;
    if (auto it = catalogue.find(message_key(r.message.id, r.message.extended)); it != catalogue.end()) {
      if (name.empty()) name = it->second.name;
      if (sender.empty()) sender = it->second.sender;
    }
    if (r.message.from_trace && name.empty()) name = "(trace only)";
    const std::string period = r.message.arrival == Arrival::unbounded ? std::string("event")
                               : r.message.arrival == Arrival::sporadic ? ">=" + ms(r.message.period_ns)
                                                                        : ms(r.message.period_ns);
    s += fmt::format("{:<10} {:<22} {:<10} {:>8} {:>9} {:>9} {:>9} {:>9} {:>4} {:>10} {:>5}\n",
                     hex_id(r.message.id, r.message.extended), name.substr(0, 22), sender.substr(0, 10),
                     us(static_cast<double>(r.transmission_ns)), period, us(r.message.jitter_ns),
                     r.message.arrival == Arrival::unbounded ? std::string("-") : ms(static_cast<double>(r.deadline_ns)),
                     us(static_cast<double>(r.blocking_ns)), r.converged ? std::to_string(r.instances) : "-",
                     r.response_ns ? us(static_cast<double>(*r.response_ns)) : "inf", r.schedulable ? "yes" : "NO");
    if (!r.response_ns)
      notes += fmt::format("  {} no bound: {}\n", hex_id(r.message.id, r.message.extended), r.unbounded_reason);
    else if (r.level_id)
      notes += fmt::format("  {} analysed at the priority of {}, its node's lowest (transmit path not "
                           "highest-priority-first)\n", hex_id(r.message.id, r.message.extended), hex_id(*r.level_id, r.message.extended));
  }
  if (!notes.empty()) s += "notes:\n" + notes;
  s += fmt::format("schedulable: {}\n", rta.schedulable ? "yes" : "no");
  return s;
}

TextChunks& TextChunks::operator+=(std::string_view text) {
  if (chunks_.empty() || chunks_.back().size() + text.size() > kChunkBytes) {
    chunks_.emplace_back();
    chunks_.back().reserve(std::max(kChunkBytes, text.size()));
  }
  chunks_.back() += text;
  return *this;
}

std::string TextChunks::joined() const {
  std::size_t size = 0;
  for (const std::string& c : chunks_) size += c.size();
  std::string all;
  all.reserve(size);
  for (const std::string& c : chunks_) all += c;
  return all;
}

void write_file_atomic(const std::filesystem::path& path, const std::string& text) {
  can::write_file_atomically(path.string(), text);
}

void write_report_set(const std::filesystem::path& dir, const ReportTexts& render) {
  std::error_code ec;
  if (std::filesystem::is_symlink(std::filesystem::symlink_status(dir, ec)) && !std::filesystem::exists(dir, ec)) {
    throw std::system_error(std::make_error_code(std::errc::no_such_file_or_directory),
                            "the output folder " + dir.string() + " is a symbolic link to " +
                                std::filesystem::read_symlink(dir, ec).string() + ", which does not exist");
  }
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::system_error(ec, "cannot create the output folder " + dir.string());
  const can::FolderLock lock(dir.string());  // one run at a time: sets never interleave
  // The set is replaced whole or not at all (can::AtomicFileSet: a failure, or a rendering
  // that throws, leaves the previous set and no temporary). Each text is freed once it is
  // in its temporary: the peak is the largest text, not the three together.
  can::AtomicFileSet set;
  try {
    set.add((dir / "report.json").string()).write(render.json());
    set.add((dir / "junit.xml").string()).write(render.junit());
    {
      const TextChunks page = render.html();
      auto& html = set.add((dir / "report.html").string());
      for (const std::string& chunk : page.chunks()) html.write(chunk);
    }
  } catch (const std::system_error& e) {
    set.abandon(e);  // a full disk, say: the previous set stays, no temporary is left
  }
  set.commit();
}

void write_reports(const ReportContext& context, const std::filesystem::path& dir) {
  write_report_set(dir, ReportTexts{[&] { return report_json(context).dump(2) + "\n"; },
                                     [&] { return junit_xml(context); }, [&] { return report_html_chunks(context); }});
}

}  // namespace hil::analyzer
