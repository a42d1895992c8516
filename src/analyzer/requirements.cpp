#include "analyzer/requirements.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "can/file_io.hpp"
#include "yaml_input/boundary.hpp"
#include "yaml_input/duplicate_keys.hpp"
#include "yaml_input/reader.hpp"

namespace hil::analyzer {
namespace {

SourceMark mark_of(const YAML::Node& node) {
  const yaml_input::Place p = yaml_input::place_of(node);
  return {p.line, p.column};
}

class Parser {
 public:
  Parser(std::string name, const can::Database* db, RequirementsUse purpose)
      : name_(std::move(name)), db_(db), purpose_(purpose) {}

  // Stops at the first error, "NAME:LINE:COL: error: what" (the mechanics: yaml_input/reader.hpp).
  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    throw RequirementsError(fmt::format("{}: error: {}", yaml_input::located(name_, yaml_input::place_of(at)), what));
  }

  void expect_map(const YAML::Node& node, const std::string& where) const {
    if (!node.IsMap()) fail(node, fmt::format("'{}' must be a mapping of keys to values", where));
  }

  double number(const YAML::Node& value, const std::string& key) const {
    if (!value.IsScalar()) fail(value, fmt::format("'{}' expects a number", key));
    double v = 0;
    try {
      v = value.as<double>();
    } catch (const YAML::Exception&) {
      fail(value, fmt::format("'{}' expects a number, found '{}'", key, value.Scalar()));
    }
    if (!std::isfinite(v) || v < 0) fail(value, fmt::format("'{}' must be a non-negative number", key));
    return v;
  }

  Limit limit(const YAML::Node& value, const std::string& key) const {
    return {number(value, key), mark_of(value)};
  }

  bool boolean(const YAML::Node& value, const std::string& key) const {
    if (const std::optional<bool> b = yaml_input::as_boolean(value)) return *b;
    fail(value, fmt::format("'{}' expects true or false", key));
  }

  struct Identifier {
    std::uint32_t id = 0;
    std::optional<bool> extended;  // from the DBC when given by name
  };

  /// An identifier (decimal or 0x hex) or, with a DBC, a message name.
  Identifier identifier(const YAML::Node& value) const {
    if (!value.IsScalar()) fail(value, "'id' expects an identifier such as 0x101");
    const std::string& s = value.Scalar();
    errno = 0;
    char* end = nullptr;
    const unsigned long v = std::strtoul(s.c_str(), &end, 0);
    if (!s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) != 0 || s[0] == '_')) {
      if (db_ == nullptr)
        fail(value, fmt::format("'id' names a message ('{}'): give the DBC (--dbc) to resolve it, or its identifier", s));
      if (const can::Message* m = db_->find(std::string_view(s))) return {m->id, m->extended};
      std::vector<std::string> names;
      for (const can::Message& m : db_->messages) names.push_back(m.name);
      fail(value, fmt::format("unknown message '{}'{}", s, yaml_input::did_you_mean(s, names)));
    }
    if (s.empty() || s[0] == '-' || end == s.c_str() || *end != '\0' || errno != 0 || v > can::kMaxExtendedId)
      fail(value, fmt::format("'id' expects an identifier (decimal or 0x hex, at most 29 bits), found '{}'", s));
    return {static_cast<std::uint32_t>(v), std::nullopt};
  }

  /// A transmitter of the DBC (when there is one).
  void known_node(const YAML::Node& value, const std::string& node) const {
    if (db_ == nullptr || db_->find_node(node) != nullptr) return;
    std::vector<std::string> names;
    for (const can::Node& n : db_->nodes) names.push_back(n.name);
    fail(value, fmt::format("unknown node '{}'{}", node, yaml_input::did_you_mean(node, names)));
  }

  IdLimits id_limits(const YAML::Node& node, const std::string& where, IdRequirement* req) const {
    expect_map(node, where);
    IdLimits l;
    bool has_id = false;
    for (std::pair<YAML::Node, YAML::Node> it : node) {
      const std::string key = it.first.as<std::string>();
      const YAML::Node v = it.second;
      if (req && key == "id") {
        const Identifier id = identifier(v);
        req->id = id.id;
        if (id.extended) req->extended = *id.extended;
        req->mark = mark_of(v);
        has_id = true;
      } else if (req && key == "extended") {
        req->extended = boolean(v, key);
      } else if (key == "cycle_ms") {
        l.cycle_ms = limit(v, key);
        if (l.cycle_ms->value <= 0) fail(v, "'cycle_ms' must be positive");
      } else if (key == "jitter_std_max_us") {
        l.jitter_std_max_us = limit(v, key);
      } else if (key == "jitter_pp_max_us") {
        l.jitter_pp_max_us = limit(v, key);
      } else if (key == "release_jitter_max_us") {
        l.release_jitter_max_us = limit(v, key);
      } else if (key == "latency_max_us") {
        l.latency_max_us = limit(v, key);
      } else if (key == "response_max_us") {
        l.response_max_us = limit(v, key);
      } else if (key == "missed_max") {
        l.missed_max = limit(v, key);
      } else if (key == "late_max") {
        l.late_max = limit(v, key);
      } else if (key == "gap_max_ms") {
        l.gap_max_ms = limit(v, key);
      } else if (key == "within_rta_bound") {
        if (boolean(v, key)) l.within_rta_bound = mark_of(v);
      } else {
        fail(it.first, fmt::format(
                            "unknown key '{}' in {}; expected {}cycle_ms, jitter_std_max_us, "
                            "jitter_pp_max_us, release_jitter_max_us, latency_max_us, response_max_us, "
                            "within_rta_bound, missed_max, late_max or gap_max_ms",
                            key, where, req ? "id, extended, " : ""));
      }
    }
    if (req && !has_id) fail(node, "an 'ids' entry needs an 'id'");
    if (req && !can::id_in_range(req->id, req->extended))
      fail(node, fmt::format("identifier 0x{:X} does not fit 11 bits; add 'extended: true'", req->id));
    return l;
  }

  int integer(const YAML::Node& value, const std::string& key, int lo, int hi) const {
    const double v = number(value, key);
    if (v != std::floor(v) || v < lo || v > hi) fail(value, fmt::format("'{}' expects an integer {}..{}", key, lo, hi));
    return static_cast<int>(v);
  }

  RtaInputs rta_inputs(const YAML::Node& node) const {
    expect_map(node, "rta");
    RtaInputs in;
    for (std::pair<YAML::Node, YAML::Node> it : node) {
      const std::string key = it.first.as<std::string>();
      const YAML::Node v = it.second;
      if (key == "errors") {
        expect_map(v, "rta.errors");
        in.errors_mark = mark_of(v);
        for (std::pair<YAML::Node, YAML::Node> e : v) {
          const std::string k = e.first.as<std::string>();
          if (k == "burst") {
            in.errors.burst = integer(e.second, k, 0, 1000);
          } else if (k == "interval_ms") {
            in.errors.interval_ns = number(e.second, k) * 1e6;
            if (in.errors.interval_ns <= 0) fail(e.second, "'interval_ms' must be positive (leave it out for no sporadic errors)");
          } else if (k == "error_frame_bits") {
            in.errors.error_frame_bits = integer(e.second, k, 0, 1000);
          } else {
            fail(e.first, fmt::format("unknown key '{}' in rta.errors; expected burst, interval_ms or error_frame_bits", k));
          }
        }
      } else if (key == "messages") {
        if (!v.IsSequence()) fail(v, "'rta.messages' expects a list of entries with an 'id'");
        for (const YAML::Node& e : v) {
          expect_map(e, "an rta.messages entry");
          RtaInputs::Message m;
          bool has_id = false;
          for (std::pair<YAML::Node, YAML::Node> f : e) {
            const std::string k = f.first.as<std::string>();
            if (k == "id") {
              const Identifier id = identifier(f.second);
              m.id = id.id;
              if (id.extended) m.extended = *id.extended;
              has_id = true;
            } else if (k == "extended") {
              m.extended = boolean(f.second, k);
            } else if (k == "min_interval_ms") {
              m.min_interval_ns = number(f.second, k) * 1e6;
              if (*m.min_interval_ns <= 0) fail(f.second, "'min_interval_ms' must be positive");
            } else if (k == "jitter_us") {
              m.jitter_ns = number(f.second, k) * 1e3;
            } else if (k == "deadline_ms") {
              m.deadline_ns = number(f.second, k) * 1e6;
              if (*m.deadline_ns <= 0) fail(f.second, "'deadline_ms' must be positive");
            } else {
              fail(f.first, fmt::format("unknown key '{}' in rta.messages; expected id, extended, "
                                         "min_interval_ms, jitter_us or deadline_ms", k));
            }
          }
          if (!has_id) fail(e, "an rta.messages entry needs an 'id'");
          if (!can::id_in_range(m.id, m.extended))
            fail(e, fmt::format("identifier 0x{:X} does not fit 11 bits; add 'extended: true'", m.id));
          in.messages.push_back(m);
        }
      } else if (key == "nodes") {
        if (!v.IsSequence()) fail(v, "'rta.nodes' expects a list of entries with a 'node'");
        for (const YAML::Node& e : v) {
          expect_map(e, "an rta.nodes entry");
          TransmitPath p;
          bool has_node = false;
          for (std::pair<YAML::Node, YAML::Node> f : e) {
            const std::string k = f.first.as<std::string>();
            if (k == "node") {
              if (!f.second.IsScalar() || f.second.Scalar().empty()) fail(f.second, "'node' expects a DBC transmitter name");
              p.node = f.second.Scalar();
              known_node(f.second, p.node);
              has_node = true;
            } else if (k == "tx_buffers") {
              p.tx_buffers = integer(f.second, k, 1, 32);
            } else if (k == "policy") {
              const std::string s = f.second.IsScalar() ? f.second.Scalar() : "";
              if (s == "priority") p.policy = QueuePolicy::priority;
              else if (s == "fifo") p.policy = QueuePolicy::fifo;
              else if (s == "buffer-order") p.policy = QueuePolicy::buffer_order;
              else fail(f.second, fmt::format("'policy' expects priority, fifo or buffer-order, found '{}'", s));
            } else if (k == "abort") {
              p.abort = boolean(f.second, k);
            } else if (k == "txp_by_id") {
              p.txp_by_id = boolean(f.second, k);
            } else {
              fail(f.first, fmt::format("unknown key '{}' in rta.nodes; expected node, tx_buffers, policy, "
                                         "abort or txp_by_id", k));
            }
          }
          if (!has_node) fail(e, "an rta.nodes entry needs a 'node'");
          for (const TransmitPath& other : in.nodes)
            if (other.node == p.node) fail(e, fmt::format("node '{}' is listed twice", p.node));
          in.nodes.push_back(p);
        }
      } else if (key == "estimate_over_bound") {
        const std::string s = v.IsScalar() ? v.Scalar() : "";
        if (s == "warn") in.estimate_over_bound_fails = false;
        else if (s == "fail") in.estimate_over_bound_fails = true;
        else fail(v, fmt::format("'estimate_over_bound' expects warn or fail, found '{}'", s));
      } else {
        fail(it.first, fmt::format("unknown key '{}' in rta; expected errors, messages, nodes or estimate_over_bound", key));
      }
    }
    return in;
  }

  // MESSAGE.Signal names, each resolved against the DBC as the campaign file's are.
  std::vector<SignalName> plot_signals(const YAML::Node& v) const {
    if (!v.IsSequence()) fail(v, "'plot_signals' expects a list of MESSAGE.Signal names");
    if (db_ == nullptr) fail(v, "'plot_signals' names DBC signals: give the DBC (--dbc) to resolve them");
    std::vector<SignalName> out;
    for (const YAML::Node& e : v) {
      const std::optional<SignalName> n = e.IsScalar() ? parse_signal_name(e.Scalar()) : std::nullopt;
      if (!n) fail(e, fmt::format("'plot_signals' expects MESSAGE.Signal, got '{}'", yaml_input::scalar_text(e)));
      if (const std::string why = signal_name_problem(*db_, *n); !why.empty()) fail(e, "plot_signals: " + why);
      if (std::find(out.begin(), out.end(), *n) != out.end()) fail(e, fmt::format("plot_signals: {} is listed twice", n->text()));
      out.push_back(*n);
    }
    return out;
  }

  Requirements parse(const YAML::Node& root) const {
    if (const auto d = yaml_input::find_duplicate_key(root)) {
      throw RequirementsError(fmt::format("{}: error: {}", yaml_input::where(name_, d->second),
                                          yaml_input::duplicate_key_message(*d)));
    }
    Requirements r;
    r.file = name_;
    // A file that asks for nothing would pass every trace: an error, not PASS with 0 checks.
    if (root.IsNull())
      throw RequirementsError(fmt::format("{}:1:1: error: the file holds no requirement, so it would check nothing", name_));
    expect_map(root, "the document");
    for (std::pair<YAML::Node, YAML::Node> it : root) {
      const std::string key = it.first.as<std::string>();
      const YAML::Node v = it.second;
      if (key == "bus") {
        expect_map(v, "bus");
        for (std::pair<YAML::Node, YAML::Node> b : v) {
          const std::string k = b.first.as<std::string>();
          if (k == "load_mean_max") {
            r.load_mean_max = limit(b.second, k);
          } else if (k == "load_peak_max") {
            if (!b.second.IsSequence()) fail(b.second, "'load_peak_max' expects a list of {window_ms, max}");
            for (const YAML::Node& e : b.second) {
              expect_map(e, "a load_peak_max entry");
              PeakLimit p;
              bool has_window = false, has_max = false;
              for (std::pair<YAML::Node, YAML::Node> pe : e) {
                const std::string pk = pe.first.as<std::string>();
                if (pk == "window_ms") {
                  const double ms = number(pe.second, pk);
                  // Windows are whole nanoseconds: the smallest is 1e-6 ms (1 ns).
                  if (!(ms >= 1e-6 && ms <= 4000))
                    fail(pe.second, fmt::format("'window_ms' must be from 0.000001 (1 ns) to 4000, found {}", ms));
                  p.window_ns = static_cast<TimeNs>(std::llround(ms * 1e6));
                  has_window = true;
                } else if (pk == "max") {
                  p.max = limit(pe.second, pk);
                  has_max = true;
                } else {
                  fail(pe.first, fmt::format("unknown key '{}' in load_peak_max; expected window_ms or max", pk));
                }
              }
              if (!has_window || !has_max) fail(e, "a load_peak_max entry needs window_ms and max");
              r.load_peak_max.push_back(p);
            }
          } else {
            fail(b.first, fmt::format("unknown key '{}' in bus; expected load_mean_max or load_peak_max", k));
          }
        }
      } else if (key == "errors") {
        expect_map(v, "errors");
        for (std::pair<YAML::Node, YAML::Node> b : v) {
          const std::string k = b.first.as<std::string>();
          if (k == "error_frames_max") {
            r.error_frames_max = limit(b.second, k);
          } else if (k == "bus_errors_max") {
            r.bus_errors_max = limit(b.second, k);
          } else if (k == "bus_off_max") {
            r.bus_off_max = limit(b.second, k);
          } else if (k == "bus_off_duration_max_ms") {
            r.bus_off_duration_max_ms = limit(b.second, k);
          } else {
            fail(b.first, fmt::format("unknown key '{}' in errors; expected error_frames_max, "
                                       "bus_errors_max, bus_off_max or bus_off_duration_max_ms", k));
          }
        }
      } else if (key == "ids") {
        if (!v.IsSequence()) fail(v, "'ids' expects a list of entries with an 'id'");
        for (const YAML::Node& e : v) {
          IdRequirement req;
          req.limits = id_limits(e, "an 'ids' entry", &req);
          for (const IdRequirement& other : r.ids)
            if (other.id == req.id && other.extended == req.extended)
              fail(e, fmt::format("identifier 0x{:X} is listed twice", req.id));
          r.ids.push_back(req);
        }
      } else if (key == "all_ids") {
        r.all_ids = id_limits(v, "all_ids", nullptr);
      } else if (key == "interface") {
        if (!v.IsScalar() || v.Scalar().empty()) fail(v, "'interface' expects the name of a bus, e.g. can0");
        r.interface = v.Scalar();
      } else if (key == "rta") {
        r.rta = rta_inputs(v);
      } else if (key == "plot_signals") {
        r.plot_signals = plot_signals(v);
      } else {
        fail(it.first, fmt::format("unknown key '{}'; expected interface, bus, errors, ids, all_ids, rta or plot_signals",
                                   key));
      }
    }
    if (purpose_ == RequirementsUse::checks && !has_limit(r))
      fail(root, "no limit: the file sets no bus, errors, ids or all_ids limit (cycle_ms, rta and plot_signals are "
                 "inputs, not checks), so it would check nothing");
    return r;
  }

  static bool has_limit(const IdLimits& l) {
    return l.jitter_std_max_us || l.jitter_pp_max_us || l.release_jitter_max_us || l.latency_max_us ||
           l.response_max_us || l.missed_max || l.late_max || l.gap_max_ms || l.within_rta_bound;
  }
  static bool has_limit(const Requirements& r) {
    if (r.load_mean_max || !r.load_peak_max.empty() || r.error_frames_max || r.bus_errors_max || r.bus_off_max ||
        r.bus_off_duration_max_ms)
      return true;
    if (r.all_ids && has_limit(*r.all_ids)) return true;
    // An ids entry is a check of its own (the identifier must be on the bus).
    return !r.ids.empty();
  }

 private:
  std::string name_;
  const can::Database* db_;  // names resolved against it; nullptr: numbers only
  RequirementsUse purpose_;
};

std::string id_name(std::uint32_t id, bool extended) {
  return extended ? fmt::format("0x{:08X}", id) : fmt::format("0x{:03X}", id);
}

std::string number_text(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e15) return fmt::format("{:.0f}", v);
  return fmt::format("{:.4g}", v);
}

Check limit_check(std::string name, std::string group, const Limit& limit, std::optional<double> measured,
                  std::string unit, const std::string& what, const std::string& missing = {}) {
  Check c;
  c.name = std::move(name);
  c.group = std::move(group);
  c.limit = limit.value;
  c.unit = std::move(unit);
  c.mark = limit.mark;
  c.measured = measured;
  const std::string u = c.unit.empty() ? "" : " " + c.unit;
  if (!measured) {
    c.passed = false;
    c.detail = fmt::format("{}: not measurable ({}); limit {}{}", what, missing, number_text(limit.value), u);
  } else {
    c.passed = *measured <= limit.value;
    c.detail = fmt::format("{} {}{} {} limit {}{}", what, number_text(*measured), u,
                           c.passed ? "<=" : ">", number_text(limit.value), u);
  }
  return c;
}

IdLimits merged(const IdLimits& specific, const std::optional<IdLimits>& all) {
  if (!all) return specific;
  IdLimits l = *all;
  const auto take = [](std::optional<Limit>& dst, const std::optional<Limit>& src) {
    if (src) dst = src;
  };
  take(l.cycle_ms, specific.cycle_ms);
  take(l.jitter_std_max_us, specific.jitter_std_max_us);
  take(l.jitter_pp_max_us, specific.jitter_pp_max_us);
  take(l.release_jitter_max_us, specific.release_jitter_max_us);
  take(l.latency_max_us, specific.latency_max_us);
  take(l.response_max_us, specific.response_max_us);
  take(l.missed_max, specific.missed_max);
  take(l.late_max, specific.late_max);
  take(l.gap_max_ms, specific.gap_max_ms);
  if (specific.within_rta_bound) l.within_rta_bound = specific.within_rta_bound;
  return l;
}

// `generic`: limits from all_ids, which apply where they can be measured; a check that
// cannot be (a single frame, an identifier the DBC does not know) is left out rather than
// failed. Limits written for a listed identifier always give a verdict.
std::string id_list(const std::vector<std::uint32_t>& keys) {
  std::string s;
  for (std::uint32_t k : keys) {
    if (!s.empty()) s += ", ";
    s += id_name(k & 0x1FFFFFFFU, (k & 0x80000000U) != 0);
  }
  return s;
}

}  // namespace

std::string explain_over_bound(const IdMetrics& m) {
  if (!m.worst_response) return {};
  const IdMetrics::WorstInstance& w = *m.worst_response;
  const std::string who = id_name(m.id, m.extended);
  if (w.ahead_same_node.empty())
    return fmt::format("{} of node {} sent nothing of its own between its queue time and its SOF: "
                       "it waited for other nodes' frames or errors", who, w.node);
  return fmt::format("{} waited behind {}{} of node {}", who, id_list(w.ahead_same_node),
                     w.ahead_truncated ? " and earlier frames" : "", w.node);
}

namespace {

void id_checks(std::vector<Check>& all, const IdLimits& l, const IdMetrics& m, const RtaReport* rta,
               bool generic, bool estimate_over_bound_fails) {
  std::vector<Check> out;
  const std::string group = "id." + id_name(m.id, m.extended);
  const auto name = [&](const char* what) { return group + "." + what; };
  const bool periods = m.periods > 0;
  const std::string few = "fewer than two frames";
  const std::string no_cycle = "no cycle time: give a DBC or cycle_ms";
  if (l.jitter_std_max_us)
    out.push_back(limit_check(name("jitter_std_max"), group, *l.jitter_std_max_us,
                              periods ? std::optional<double>(m.jitter_std_ns / 1e3) : std::nullopt, "us",
                              "period std", few));
  if (l.jitter_pp_max_us)
    out.push_back(limit_check(name("jitter_pp_max"), group, *l.jitter_pp_max_us,
                              periods ? std::optional<double>(static_cast<double>(m.jitter_pp_ns) / 1e3) : std::nullopt,
                              "us", "period peak-to-peak", few));
  if (l.release_jitter_max_us)
    out.push_back(limit_check(name("release_jitter_max"), group, *l.release_jitter_max_us,
                              m.release_jitter_ns ? std::optional<double>(static_cast<double>(*m.release_jitter_ns) / 1e3)
                                                  : std::nullopt,
                              "us", "release jitter", no_cycle));
  const auto lat = [](const LatencyStats& s) {
    return s.samples ? std::optional<double>(static_cast<double>(s.max_ns) / 1e3) : std::nullopt;
  };
  if (l.latency_max_us)
    out.push_back(limit_check(name("latency_max"), group, *l.latency_max_us, lat(m.latency), "us",
                              fmt::format("latency max ({})", to_string(m.latency.method)), "no samples"));
  if (l.response_max_us)
    out.push_back(limit_check(name("response_max"), group, *l.response_max_us, lat(m.response), "us",
                              fmt::format("response max ({})", to_string(m.response.method)), "no samples"));
  if (l.missed_max)
    out.push_back(limit_check(name("missed_max"), group, *l.missed_max,
                              m.cycle_ns ? std::optional<double>(static_cast<double>(m.missed)) : std::nullopt, "",
                              "missed instances", no_cycle));
  if (l.late_max)
    out.push_back(limit_check(name("late_max"), group, *l.late_max,
                              m.cycle_ns ? std::optional<double>(static_cast<double>(m.late)) : std::nullopt, "",
                              "late instances", no_cycle));
  if (l.gap_max_ms)
    out.push_back(limit_check(name("gap_max"), group, *l.gap_max_ms,
                              periods ? std::optional<double>(static_cast<double>(m.longest_gap_ns) / 1e6) : std::nullopt,
                              "ms", "longest gap", few));
  if (l.within_rta_bound) {
    const RtaResult* r = rta ? rta->find(m.id, m.extended) : nullptr;
    Limit bound;
    bound.mark = *l.within_rta_bound;
    std::string missing;
    if (!rta) {
      missing = "no DBC given";
    } else if (!r) {
      missing = "identifier not in the DBC";
    } else if (!r->response_ns) {
      missing = "no RTA bound: " + r->unbounded_reason;
    }
    if (r && r->response_ns) bound.value = static_cast<double>(*r->response_ns) / 1e3;
    Check c = limit_check(name("within_rta_bound"), group, bound, missing.empty() ? lat(m.response) : std::nullopt,
                          "us", fmt::format("response max ({}) against the RTA bound", to_string(m.response.method)),
                          missing.empty() ? "no samples" : missing);
    if (c.measured && !c.passed) {
      if (m.response.method == LatencyStats::Method::estimated && !estimate_over_bound_fails) {
        c.passed = true;
        c.warning = true;
        c.detail += " (a warning: the response is estimated from a trace without queue times; "
                    "rta.estimate_over_bound: fail makes it a failure)";
      } else if (m.response.method == LatencyStats::Method::exact) {
        if (const std::string why = explain_over_bound(m); !why.empty()) c.detail += "; " + why;
      }
    }
    out.push_back(std::move(c));
  }
  for (Check& c : out) {
    if (c.name.ends_with(".latency_max") || c.name.ends_with(".response_max") || c.name.ends_with(".within_rta_bound"))
      c.estimated = m.latency.method == LatencyStats::Method::estimated;
    if (c.estimated && c.detail.find("estimated from a trace") == std::string::npos)
      c.detail += " (estimated, not measured: the trace has no queue times)";
  }
  for (Check& c : out)
    if (!generic || c.measured) all.push_back(std::move(c));
}

}  // namespace

Requirements parse_requirements(const std::string& text, const std::string& name, const can::Database* db,
                                RequirementsUse purpose) {
  return yaml_input::read_yaml(
      text, name, {"error: ", "error: unexpected structure: "},
      [&](const YAML::Node& root) { return Parser(name, db, purpose).parse(root); },
      [](const std::string& message) { throw RequirementsError(message); });
}

Requirements load_requirements(const std::string& path, const can::Database* db, RequirementsUse purpose) {
  std::string text;
  try {
    text = can::read_text_file(path);  // bounded: /dev/zero is an error at line 1
  } catch (const can::TextLimitError& e) {
    throw RequirementsError(fmt::format("{}:{}:{}: error: {}", path, e.line(), e.column(), e.what()));
  } catch (const std::system_error& e) {
    const bool open = std::string_view(e.what()).starts_with("cannot open");
    throw RequirementsError(fmt::format("{}: error: {}: {}", path, open ? "cannot open" : "read failed",
                                        std::strerror(e.code().value())));
  }
  return parse_requirements(text, path, db, purpose);
}

void apply_cycle_times(const Requirements& requirements, MetricsEngine& engine) {
  for (const IdRequirement& r : requirements.ids) {
    const IdLimits l = merged(r.limits, requirements.all_ids);
    if (l.cycle_ms) engine.set_cycle_time(r.id, r.extended, static_cast<TimeNs>(std::llround(l.cycle_ms->value * 1e6)));
  }
}

std::vector<Check> evaluate(const Requirements& req, const Metrics& metrics, const RtaReport* rta) {
  std::vector<Check> out;
  const BusMetrics& bus = metrics.bus;
  if (req.load_mean_max)
    out.push_back(limit_check("bus.load_mean", "bus", *req.load_mean_max,
                              bus.frames ? std::optional<double>(bus.load_mean) : std::nullopt, "",
                              fmt::format("mean load ({})", can::to_string(bus.mode)), "no frames"));
  for (const PeakLimit& p : req.load_peak_max) {
    const WindowSeries* series = nullptr;
    for (const WindowSeries& w : bus.windows)
      if (w.window_ns == p.window_ns) series = &w;
    const std::string label = fmt::format("{}ms", number_text(static_cast<double>(p.window_ns) / 1e6));
    out.push_back(limit_check("bus.load_peak_" + label, "bus", p.max,
                              series && series->windows_counted ? std::optional<double>(series->peak) : std::nullopt,
                              "", fmt::format("peak load over {} windows", label),
                              series ? "no frames" : "window not analysed"));
  }
  const ErrorMetrics& e = metrics.errors;
  if (req.error_frames_max)
    out.push_back(limit_check("errors.error_frames", "errors", *req.error_frames_max,
                              static_cast<double>(e.error_frames), "", "error frames"));
  if (req.bus_errors_max)
    out.push_back(limit_check("errors.bus_errors", "errors", *req.bus_errors_max,
                              static_cast<double>(e.bus_errors), "", "bus errors on the wire"));
  if (req.bus_off_max)
    out.push_back(limit_check("errors.bus_off", "errors", *req.bus_off_max,
                              static_cast<double>(e.bus_off.size()), "", "bus-off episodes"));
  if (req.bus_off_duration_max_ms) {
    TimeNs longest = 0;
    for (const BusOffEpisode& b : e.bus_off) longest = std::max(longest, b.duration_ns());
    out.push_back(limit_check("errors.bus_off_duration", "errors", *req.bus_off_duration_max_ms,
                              static_cast<double>(longest) / 1e6, "ms", "longest bus-off"));
  }

  for (const IdRequirement& r : req.ids) {
    const IdMetrics* m = metrics.find(r.id, r.extended);
    if (!m) {
      Check c;
      c.group = "id." + id_name(r.id, r.extended);
      c.name = c.group + ".present";
      c.passed = false;
      c.measured = 0;
      c.unit = "frames";
      c.limit = 1;
      c.mark = r.mark;
      c.detail = fmt::format("no frames of {} in the trace", id_name(r.id, r.extended));
      out.push_back(c);
      continue;
    }
    id_checks(out, merged(r.limits, req.all_ids), *m, rta, false, req.rta.estimate_over_bound_fails);
  }
  if (req.all_ids) {
    for (const IdMetrics& m : metrics.ids) {
      const bool listed = std::any_of(req.ids.begin(), req.ids.end(), [&](const IdRequirement& r) {
        return r.id == m.id && r.extended == m.extended;
      });
      if (!listed) id_checks(out, *req.all_ids, m, rta, true, req.rta.estimate_over_bound_fails);
    }
  }
  return out;
}

}  // namespace hil::analyzer
