#include "analyzer/buses.hpp"

#include <algorithm>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "analyzer/html_page.hpp"
#include "can/atomic_file.hpp"

namespace hil::analyzer {
namespace {

std::int64_t parse_rate(const std::string& text, const std::string& whole, const char* option = "--bitrate",
                        long long max = 1'000'000, const char* example = "can1=500000") {
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &used, 10);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || v < 1000 || v > max) {
    throw std::invalid_argument(fmt::format("{} expects B or NAME=B with B from 1000 to {} bit/s, e.g. {}, got '{}'",
                                            option, max, example, whole));
  }
  return v;
}

}  // namespace

BitrateOptions parse_bitrates(const std::vector<std::string>& values, std::int64_t default_bps) {
  BitrateOptions o;
  o.default_bps = default_bps;
  for (const std::string& v : values) {
    const std::size_t eq = v.find('=');
    if (eq == std::string::npos) {
      o.default_bps = parse_rate(v, v);
    } else {
      if (eq == 0) throw std::invalid_argument(fmt::format("--bitrate NAME=B: the bus name is missing in '{}'", v));
      o.by_bus[v.substr(0, eq)] = parse_rate(v.substr(eq + 1), v);
    }
  }
  return o;
}

void parse_data_bitrates(BitrateOptions& rates, const std::vector<std::string>& values) {
  for (const std::string& v : values) {
    const std::size_t eq = v.find('=');
    if (eq == std::string::npos) {
      rates.data_default_bps = parse_rate(v, v, "--data-bitrate", 20'000'000, "can1=2000000");
    } else {
      if (eq == 0) throw std::invalid_argument(fmt::format("--data-bitrate NAME=B: the bus name is missing in '{}'", v));
      rates.data_by_bus[v.substr(0, eq)] = parse_rate(v.substr(eq + 1), v, "--data-bitrate", 20'000'000, "can1=2000000");
    }
  }
}

std::string bus_display_name(const std::string& name) { return name.empty() ? "bus" : name; }

BusSet::BusSet(MetricsConfig base, BitrateOptions bitrates, std::vector<std::string> selected, Setup setup)
    : base_(std::move(base)), bitrates_(std::move(bitrates)), selected_(std::move(selected)), setup_(std::move(setup)) {}

BusSet::~BusSet() = default;

namespace {
// Inline (no library call per record): bus names are short.
bool same_name(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] != b[i]) return false;
  return true;
}
}  // namespace

void BusSet::record_signals(const can::Database& db, SignalChoice which) {
  signal_db_ = &db;
  signal_choice_ = std::move(which);
}

const SignalRecorder* BusSet::signals(const std::string& bus) const {
  for (const Bus& b : buses_)
    if (b.name == bus) return b.signals.get();
  return nullptr;
}

void BusSet::add(const std::string& bus, const Record& record) {
  if (last_ < buses_.size() && same_name(buses_[last_].name, bus)) {
    buses_[last_].engine->add(record);
    if (buses_[last_].signals) buses_[last_].signals->add(record);
    return;
  }
  for (std::size_t i = 0; i < buses_.size(); ++i) {
    if (buses_[i].name == bus) {
      last_ = i;
      buses_[i].engine->add(record);
      if (buses_[i].signals) buses_[i].signals->add(record);
      return;
    }
  }
  if (!selected_.empty() && std::find(selected_.begin(), selected_.end(), bus_display_name(bus)) == selected_.end()) {
    if (std::find(skipped_names_.begin(), skipped_names_.end(), bus) == skipped_names_.end()) skipped_names_.push_back(bus);
    ++skipped_;
    return;
  }
  create(bus);
  if (continuation_) {
    const auto it = origins_.find(bus);
    buses_.back().engine->begin_continuation(it == origins_.end() ? std::vector<TimeNs>{} : it->second);
  }
  last_ = buses_.size() - 1;
  buses_[last_].engine->add(record);
  if (buses_[last_].signals) buses_[last_].signals->add(record);
}

void BusSet::add_and_learn(Route& route, std::size_t index, const std::string& bus, const Record& record) {
  add(bus, record);
  // An unselected bus is not learnt: its records keep taking add(), which counts them.
  if (last_ < buses_.size() && buses_[last_].name == bus) {
    if (route.bus_.size() <= index) route.bus_.resize(index + 1, 0);
    route.bus_[index] = static_cast<std::uint32_t>(last_ + 1);
  }
}

BusSet::Bus& BusSet::create(const std::string& bus) {
  MetricsConfig config = base_;
  config.bitrate_bps = bitrates_.for_bus(bus);
  config.data_bitrate_bps = bitrates_.data_for_bus(bus);
  Bus b{bus, std::make_unique<MetricsEngine>(config), nullptr};
  if (setup_) setup_(bus, *b.engine);
  if (signal_db_ && signal_choice_) {
    const std::vector<SignalName> names = signal_choice_(bus);
    if (!names.empty()) b.signals = std::make_unique<SignalRecorder>(*signal_db_, names);
  }
  buses_.push_back(std::move(b));
  return buses_.back();
}

void BusSet::begin_continuation(std::map<std::string, std::vector<TimeNs>> origins) {
  continuation_ = true;
  origins_ = std::move(origins);
}

std::map<std::string, std::vector<TimeNs>> BusSet::window_origins() const {
  std::map<std::string, std::vector<TimeNs>> out;
  for (const Bus& b : buses_) {
    std::vector<TimeNs> o = b.engine->window_origins();
    if (!o.empty()) out.emplace(b.name, std::move(o));
  }
  return out;
}

bool BusSet::merge(BusSet& next) {
  for (Bus& theirs : next.buses_) {
    Bus* mine = nullptr;
    for (Bus& b : buses_)
      if (b.name == theirs.name) mine = &b;
    if (!mine) mine = &create(theirs.name);
    if (!mine->engine->merge(*theirs.engine)) return false;
    if (mine->signals && theirs.signals) mine->signals->merge(*theirs.signals);
  }
  for (const std::string& name : next.skipped_names_)
    if (std::find(skipped_names_.begin(), skipped_names_.end(), name) == skipped_names_.end())
      skipped_names_.push_back(name);
  skipped_ += next.skipped_;
  last_ = 0;
  return true;
}

std::vector<std::string> BusSet::names() const {
  std::vector<std::string> out;
  for (const Bus& b : buses_) out.push_back(b.name);
  return out;
}

std::vector<std::string> BusSet::all_names() const {
  std::vector<std::string> out = names();
  out.insert(out.end(), skipped_names_.begin(), skipped_names_.end());
  return out;
}

std::vector<Metrics> BusSet::finish() const {
  std::vector<Metrics> out;
  for (const Bus& b : buses_) out.push_back(b.engine->finish());
  return out;
}

bool buses_passed(const std::vector<BusReport>& buses) {
  return std::all_of(buses.begin(), buses.end(), [](const BusReport& b) { return b.context.passed(); });
}

nlohmann::json buses_report_json(const std::vector<BusReport>& buses) {
  if (buses.empty()) throw std::invalid_argument("no bus to report");
  nlohmann::json top = report_json(buses.front().context);
  nlohmann::json list = nlohmann::json::array();
  nlohmann::json all_checks = nlohmann::json::array();
  for (const BusReport& b : buses) {
    nlohmann::json j = report_json(b.context);
    nlohmann::json entry = {{"name", bus_display_name(b.name)}};
    for (const char* key : {"config", "bus", "latency_method", "latency_method_note", "ids", "rta", "errors", "checks",
                            "verdict"}) {
      if (j.contains(key)) entry[key] = j[key];
    }
    for (nlohmann::json c : j["checks"]) {
      if (buses.size() > 1 && c.contains("name")) c["name"] = bus_display_name(b.name) + ": " + c["name"].get<std::string>();
      all_checks.push_back(c);
    }
    list.push_back(std::move(entry));
  }
  if (buses.size() > 1) {
    top["checks"] = all_checks;
    top["verdict"] = buses_passed(buses) ? "pass" : "fail";
  }
  top["buses"] = std::move(list);
  return top;
}

std::string buses_junit_xml(const std::vector<BusReport>& buses) {
  if (buses.empty()) throw std::invalid_argument("no bus to report");
  if (buses.size() == 1) return junit_xml(buses.front().context);
  std::size_t tests = 0, failures = 0;
  std::string suites;
  int id = 0;
  for (const BusReport& b : buses) {
    for (const Check& c : b.context.checks) {
      ++tests;
      if (!c.passed) ++failures;
    }
    std::string x = junit_xml(b.context);
    const std::size_t open = x.find("  <testsuite ");
    const std::size_t close = x.rfind("</testsuites>");
    if (open == std::string::npos || close == std::string::npos) throw std::logic_error("unexpected JUnit text");
    std::string suite = x.substr(open, close - open);
    const std::string name = bus_display_name(b.name);
    const std::string from = "<testsuite name=\"cananalyze\"";
    const std::size_t at = suite.find(from);
    if (at != std::string::npos) suite.replace(at, from.size(), "<testsuite name=\"cananalyze " + name + "\"");
    const std::string id_from = "id=\"0\"";
    const std::size_t id_at = suite.find(id_from);
    if (id_at != std::string::npos) suite.replace(id_at, id_from.size(), fmt::format("id=\"{}\"", id));
    // Test case classes carry the bus, so CI tools keep the buses' checks apart.
    std::size_t pos = 0;
    while ((pos = suite.find("classname=\"cananalyze.", pos)) != std::string::npos) {
      suite.insert(pos + 21, name + ".");
      pos += 21 + name.size();
    }
    suites += suite;
    ++id;
  }
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" +
         fmt::format("<testsuites name=\"cananalyze\" tests=\"{}\" failures=\"{}\" errors=\"0\" time=\"0\">\n", tests,
                     failures) +
         suites + "</testsuites>\n";
}

TextChunks buses_report_html(const std::vector<BusReport>& buses) {
  if (buses.empty()) throw std::invalid_argument("no bus to report");
  if (buses.size() == 1) return report_html_chunks(buses.front().context);
  TextChunks h;
  h += html::page_open("cananalyze report");
  const bool passed = buses_passed(buses);
  h += fmt::format("<h1>CAN buses: <span class=\"{}\">{}</span></h1>\n<p>", passed ? "pass" : "fail",
                   passed ? "PASS" : "FAIL");
  for (const BusReport& b : buses) {
    const std::string name = bus_display_name(b.name);
    h += fmt::format("<a href=\"#bus-{0}\">{0}</a> ({1}) ", name, b.context.passed() ? "pass" : "fail");
  }
  h += "</p>\n";
  for (const BusReport& b : buses) {
    h += fmt::format("<section id=\"bus-{0}\"><h1>Bus {0}</h1>\n", bus_display_name(b.name));
    h += html::prefix_ids(report_html_body(b.context), "bus-" + bus_display_name(b.name) + "-");
    h += "</section>\n";
  }
  h += html::page_close();
  return h;
}

std::string buses_summary_text(const std::vector<BusReport>& buses) {
  if (buses.size() == 1) return summary_text(buses.front().context);
  std::string s;
  for (const BusReport& b : buses) s += fmt::format("== {} ==\n", bus_display_name(b.name)) + summary_text(b.context);
  s += fmt::format("buses: {} ({})\n", buses.size(), buses_passed(buses) ? "PASS" : "FAIL");
  return s;
}

void write_bus_reports(const std::vector<BusReport>& buses, const std::filesystem::path& dir) {
  write_report_set(dir, ReportTexts{[&] { return buses_report_json(buses).dump(2) + "\n"; },
                                     [&] { return buses_junit_xml(buses); }, [&] { return buses_report_html(buses); }});
}

}  // namespace hil::analyzer
