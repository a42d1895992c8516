#include "bench/campaign/campaign.hpp"

#include <cctype>
#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "analyzer/signals.hpp"
#include "bench/campaign/criteria/criterion.hpp"
#include "bench/campaign/criteria/table.hpp"
#include "can/file_io.hpp"
#include "yaml_input/boundary.hpp"
#include "yaml_input/duplicate_keys.hpp"
#include "yaml_input/reader.hpp"

namespace hil::bench {

const char* to_string(NodeMode mode) {
  switch (mode) {
    case NodeMode::emulated: return "emulated";
    case NodeMode::external: return "external";
    case NodeMode::absent: return "absent";
  }
  return "?";
}

const char* to_string(Sensor sensor) {
  switch (sensor) {
    case Sensor::laser: return "laser";
    case Sensor::ultrasonic: return "ultrasonic";
    case Sensor::imu: return "imu";
    case Sensor::rf_wire: return "rf_wire";
    case Sensor::battery: return "battery";
  }
  return "?";
}

const char* to_string(Fault::Kind kind) {
  switch (kind) {
    case Fault::Kind::node_crash: return "node_crash";
    case Fault::Kind::bus_off: return "bus_off";
    case Fault::Kind::sensor_failure: return "sensor_failure";
    case Fault::Kind::frame_corruption: return "frame_corruption";
    case Fault::Kind::low_friction: return "low_friction";
    case Fault::Kind::battery_drain: return "battery_drain";
  }
  return "?";
}

namespace {

std::string join_errors(const std::vector<std::string>& errors) {
  std::string s;
  for (const auto& e : errors) {
    if (!s.empty()) s += '\n';
    s += e;
  }
  return s;
}

TimeNs seconds_to_ns(double s) { return static_cast<TimeNs>(std::llround(s * 1e9)); }

// Every located error of the file at once (yaml_input/reader.hpp).
using Reader = yaml_input::Collector;

constexpr double kBig = 1e6;

Rect read_rect(Reader& r, const YAML::Node& n, const std::string& path,
               std::initializer_list<const char*> keys = {"x_m", "y_m", "w_m", "h_m"}) {
  Rect rect;
  if (!r.map(n, path, keys)) return rect;
  rect.x_m = r.number(n, "x_m", path, -kBig, kBig, true).value_or(0);
  rect.y_m = r.number(n, "y_m", path, -kBig, kBig, true).value_or(0);
  rect.w_m = r.number(n, "w_m", path, 0, kBig, true).value_or(0);
  rect.h_m = r.number(n, "h_m", path, 0, kBig, true).value_or(0);
  return rect;
}

}  // namespace

// Declared for the criteria in criteria/criterion.hpp.
Vec2 read_point(Reader& r, const YAML::Node& n, const std::string& path) {
  Vec2 p;
  if (n.IsSequence()) {
    if (n.size() != 2) {
      r.error(n, path, "expected [x_m, y_m]");
      return p;
    }
    double v = 0;
    for (std::size_t i = 0; i < 2; ++i) {
      if (!YAML::convert<double>::decode(n[i], v)) {
        r.error(n[i], path, fmt::format("expected a number, got '{}'", yaml_input::scalar_text(n[i])));
      } else {
        (i == 0 ? p.x_m : p.y_m) = v;
      }
    }
    return p;
  }
  if (!r.map(n, path, {"x_m", "y_m"})) return p;
  p.x_m = r.number(n, "x_m", path, -kBig, kBig, true).value_or(0);
  p.y_m = r.number(n, "y_m", path, -kBig, kBig, true).value_or(0);
  return p;
}

namespace {

World read_world(Reader& r, const YAML::Node& n, const std::string& path) {
  World w;
  if (!r.map(n, path, {"width_m", "length_m", "obstacles", "rf_wire", "rf_range_m", "charger",
                       "low_friction", "rough"})) {
    return w;
  }
  w.width_m = r.number(n, "width_m", path, 1, 1000, true).value_or(w.width_m);
  w.length_m = r.number(n, "length_m", path, 1, 1000, true).value_or(w.length_m);
  w.rf_range_m = r.number(n, "rf_range_m", path, 0.01, 10).value_or(w.rf_range_m);
  if (const YAML::Node o = n["obstacles"]) {
    if (!o.IsSequence()) r.error(o, path + ".obstacles", "expected a list of rectangles");
    else for (std::size_t i = 0; i < o.size(); ++i)
      w.obstacles.push_back(read_rect(r, o[i], fmt::format("{}.obstacles[{}]", path, i)));
  }
  if (const YAML::Node o = n["rf_wire"]) {
    if (!o.IsSequence() || o.size() < 2) {
      r.error(o, path + ".rf_wire", "expected a list of at least two points [x_m, y_m]");
    } else {
      for (std::size_t i = 0; i < o.size(); ++i)
        w.rf_wire.push_back(read_point(r, o[i], fmt::format("{}.rf_wire[{}]", path, i)));
    }
  }
  if (const YAML::Node c = n["charger"]) w.charger = read_point(r, c, path + ".charger");
  if (const YAML::Node o = n["low_friction"]) {
    if (!o.IsSequence()) r.error(o, path + ".low_friction", "expected a list of patches");
    else for (std::size_t i = 0; i < o.size(); ++i) {
      const std::string p = fmt::format("{}.low_friction[{}]", path, i);
      FrictionPatch patch;
      patch.area = read_rect(r, o[i], p, {"x_m", "y_m", "w_m", "h_m", "friction"});
      if (o[i].IsMap()) patch.friction = r.number(o[i], "friction", p, 0, 2, true).value_or(0.1);
      w.low_friction.push_back(patch);
    }
  }
  if (const YAML::Node o = n["rough"]) {
    if (!o.IsSequence()) r.error(o, path + ".rough", "expected a list of rectangles");
    else for (std::size_t i = 0; i < o.size(); ++i)
    {
      const std::string p = fmt::format("{}.rough[{}]", path, i);
      RoughPatch rp;
      rp.area = read_rect(r, o[i], p, {"x_m", "y_m", "w_m", "h_m", "bump_height_m", "bump_spacing_m",
                                       "friction", "roller_friction", "rolling_resistance"});
      if (o[i].IsMap()) {
        // The plant's ranges (plant/world_file.cpp).
        rp.bump_height_m = r.number(o[i], "bump_height_m", p, 0, 0.05).value_or(rp.bump_height_m);
        rp.bump_spacing_m = r.number(o[i], "bump_spacing_m", p, 0.02, 10).value_or(rp.bump_spacing_m);
        rp.friction = r.number(o[i], "friction", p, 0, 2).value_or(rp.friction);
        rp.roller_friction = r.number(o[i], "roller_friction", p, 0, 2).value_or(rp.roller_friction);
        rp.rolling_resistance = r.number(o[i], "rolling_resistance", p, 0, 1).value_or(rp.rolling_resistance);
        if (rp.bump_spacing_m > std::min(rp.area.w_m, rp.area.h_m) && rp.area.w_m > 0 && rp.area.h_m > 0)
          r.error(o[i], p + ".bump_spacing_m", fmt::format("{} exceeds the area's shorter side {}", rp.bump_spacing_m,
                                                           std::min(rp.area.w_m, rp.area.h_m)));
      }
      w.rough.push_back(rp);
    }
  }
  return w;
}

Pose2 read_pose(Reader& r, const YAML::Node& n, const std::string& path) {
  Pose2 p;
  if (!r.map(n, path, {"x_m", "y_m", "yaw_deg"})) return p;
  p.x_m = r.number(n, "x_m", path, -kBig, kBig, true).value_or(0);
  p.y_m = r.number(n, "y_m", path, -kBig, kBig, true).value_or(0);
  p.yaw_rad = r.number(n, "yaw_deg", path, -360, 360).value_or(0) * std::numbers::pi / 180.0;
  return p;
}

/// "socketcan:IFACE": a Linux network interface name (IFNAMSIZ - 1 characters, no '/',
/// no whitespace); nullopt when `text` is not one.
std::optional<std::string> socketcan_interface(const std::string& text) {
  constexpr std::string_view prefix = "socketcan:";
  if (!text.starts_with(prefix)) return std::nullopt;
  const std::string name = text.substr(prefix.size());
  if (name.empty() || name.size() > 15) return std::nullopt;
  for (const char c : name) {
    if (c == '/' || c == ':' || std::isspace(static_cast<unsigned char>(c)) || !std::isprint(static_cast<unsigned char>(c))) return std::nullopt;
  }
  return name;
}

/// nodes.external as a map, one entry per node:
///   N: {process: [CMD, ARGS...], restart: BOOL}                 a firmware process
///   N: socketcan:IFACE                                          a real node on IFACE
///   N: {socketcan: IFACE, io: socketcan:IFACE, io_period_ms: MS}  the same, I/O elsewhere
void read_externals(Reader& r, const YAML::Node& l, const std::string& path, std::set<long long>& seen,
                    std::array<NodeMode, kNodeCount>& modes,
                    std::array<std::optional<ExternalProcess>, kNodeCount>& processes,
                    std::array<std::optional<ExternalInterface>, kNodeCount>& interfaces) {
  constexpr const char* kInterfaceForm = "expected socketcan:IFACE (a CAN interface name, e.g. socketcan:can0)";
  for (const auto& kv : l) {
    const auto id = r.integer_value(kv.first, path, 1, kNodeCount);
    if (!id) continue;
    const std::string p = fmt::format("{}.{}", path, *id);
    if (!seen.insert(*id).second) {
      r.error(kv.first, p, fmt::format("node {} is listed twice", *id));
      continue;
    }
    const auto i = static_cast<std::size_t>(*id - 1);
    modes[i] = NodeMode::external;
    const bool wheel = *id <= 4;
    if (kv.second.IsScalar()) {
      const auto name = socketcan_interface(kv.second.Scalar());
      if (!name) {
        r.error(kv.second, p, std::string(kInterfaceForm) + ", or a map {process: [...]} or {socketcan: IFACE}");
        continue;
      }
      interfaces[i] = ExternalInterface{*name, wheel ? *name : std::string(), 0, r.where(kv.second), p};
      continue;
    }
    if (kv.second.IsMap() && kv.second["socketcan"]) {
      if (!r.map(kv.second, p, {"socketcan", "io", "io_period_ms"})) continue;
      ExternalInterface ei;
      const YAML::Node bus = kv.second["socketcan"];
      const auto name = bus.IsScalar() ? socketcan_interface("socketcan:" + bus.Scalar()) : std::nullopt;
      if (!name) {
        r.error(bus, p + ".socketcan", "expected a CAN interface name, e.g. can0");
        continue;
      }
      ei.bus = *name;
      ei.io = wheel ? ei.bus : std::string();
      ei.where = r.where(kv.second);
      ei.key = p;
      if (const YAML::Node io = kv.second["io"]) {
        const auto io_name = io.IsScalar() ? socketcan_interface(io.Scalar()) : std::nullopt;
        if (!io_name) {
          r.error(io, p + ".io", kInterfaceForm);
          continue;
        }
        if (!wheel) {
          r.error(io, p + ".io", "only wheel nodes (1-4) have plant I/O");
          continue;
        }
        ei.io = *io_name;
      }
      if (auto ms = r.number(kv.second, "io_period_ms", p, 0.1, 1000)) {
        ei.io_period_ns = static_cast<TimeNs>(std::llround(*ms * 1e6));
      }
      interfaces[i] = std::move(ei);
      continue;
    }
    if (!r.map(kv.second, p, {"process", "restart"})) continue;
    ExternalProcess ep;
    const YAML::Node argv = kv.second["process"];
    if (!argv || !argv.IsSequence() || argv.size() == 0) {
      r.error(argv ? argv : kv.second, p + ".process", "expected a non-empty list [COMMAND, ARGS...]");
      continue;
    }
    for (std::size_t k = 0; k < argv.size(); ++k) {
      if (!argv[k].IsScalar()) {
        r.error(argv[k], fmt::format("{}.process[{}]", p, k), "expected a string");
        continue;
      }
      ep.argv.push_back(argv[k].Scalar());
    }
    ep.restart = r.boolean(kv.second, "restart", p).value_or(false);
    processes[i] = std::move(ep);
  }
}

std::array<NodeMode, kNodeCount> read_nodes(Reader& r, const YAML::Node& n, const std::string& path,
                                            std::array<std::optional<ExternalProcess>, kNodeCount>& processes,
                                            std::array<std::optional<ExternalInterface>, kNodeCount>& interfaces) {
  std::array<NodeMode, kNodeCount> modes{};
  if (!r.map(n, path, {"emulated", "external", "absent"})) return modes;
  std::set<long long> seen;
  const std::pair<const char*, NodeMode> lists[] = {
      {"emulated", NodeMode::emulated}, {"external", NodeMode::external},
      {"absent", NodeMode::absent}};
  for (const auto& [k, mode] : lists) {
    const YAML::Node l = n[k];
    if (!l) continue;
    if (mode == NodeMode::external && l.IsMap()) {
      read_externals(r, l, Reader::join(path, k), seen, modes, processes, interfaces);
      continue;
    }
    if (!l.IsSequence()) {
      r.error(l, Reader::join(path, k), "expected a list of node numbers 1..8");
      continue;
    }
    for (std::size_t i = 0; i < l.size(); ++i) {
      const auto id = r.integer_value(l[i], fmt::format("{}.{}[{}]", path, k, i), 1, kNodeCount);
      if (!id) continue;
      if (!seen.insert(*id).second) {
        r.error(l[i], fmt::format("{}.{}[{}]", path, k, i),
                fmt::format("node {} is listed twice", *id));
      }
      modes[static_cast<std::size_t>(*id - 1)] = mode;
    }
  }
  return modes;
}

std::vector<Task> read_mission(Reader& r, const YAML::Node& n, const std::string& path) {
  std::vector<Task> tasks;
  if (!n.IsSequence() || n.size() == 0) {
    r.error(n, path, "expected a non-empty list of tasks (go_to, home, wait_s)");
    return tasks;
  }
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string p = fmt::format("{}[{}]", path, i);
    const YAML::Node t = n[i];
    if (!r.map(t, p, {"go_to", "home", "wait_s", "speed_m_s", "tolerance_m"})) continue;
    Task task;
    const int kinds = (t["go_to"] ? 1 : 0) + (t["home"] ? 1 : 0) + (t["wait_s"] ? 1 : 0);
    if (kinds != 1) {
      r.error(t, p, "expected exactly one of go_to, home, wait_s");
      continue;
    }
    if (t["go_to"]) {
      task.kind = Task::Kind::go_to;
      task.target = read_point(r, t["go_to"], p + ".go_to");
    } else if (t["home"]) {
      task.kind = Task::Kind::home;
      if (!r.boolean(t, "home", p).value_or(false)) r.error(t["home"], p + ".home", "expected true");
    } else {
      task.kind = Task::Kind::wait;
      task.wait_s = r.number(t, "wait_s", p, 0, kBig).value_or(0);
    }
    task.speed_m_s = r.number(t, "speed_m_s", p, 0.01, 2.0).value_or(task.speed_m_s);
    task.tolerance_m = r.number(t, "tolerance_m", p, 0.01, 5.0).value_or(task.tolerance_m);
    tasks.push_back(task);
  }
  return tasks;
}

std::optional<Fault::Kind> fault_kind(const std::string& s) {
  for (auto k : {Fault::Kind::node_crash, Fault::Kind::bus_off, Fault::Kind::sensor_failure,
                 Fault::Kind::frame_corruption, Fault::Kind::low_friction,
                 Fault::Kind::battery_drain}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}

std::optional<Sensor> sensor_kind(const std::string& s) {
  for (auto k : {Sensor::laser, Sensor::ultrasonic, Sensor::imu, Sensor::rf_wire, Sensor::battery}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}

std::vector<Fault> read_faults(Reader& r, const YAML::Node& n, const std::string& path,
                               double duration_s) {
  std::vector<Fault> faults;
  if (!n.IsSequence()) {
    r.error(n, path, "expected a list of faults");
    return faults;
  }
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string p = fmt::format("{}[{}]", path, i);
    const YAML::Node f = n[i];
    if (!f.IsMap()) {
      r.error(f, p, "expected a mapping with kind and at_s");
      continue;
    }
    Fault fault;
    fault.line = r.line(f);
    const auto kind_s = r.string(f, "kind", p, true);
    if (!kind_s) continue;
    const auto kind = fault_kind(*kind_s);
    if (!kind) {
      r.error(f["kind"], p + ".kind",
              fmt::format("unknown fault '{}' (expected node_crash, bus_off, sensor_failure, "
                          "frame_corruption, low_friction, battery_drain)", *kind_s));
      continue;
    }
    fault.kind = *kind;
    switch (fault.kind) {
      case Fault::Kind::node_crash:
      case Fault::Kind::bus_off:
        r.map(f, p, {"kind", "at_s", "until_s", "node"});
        fault.node = static_cast<int>(r.integer(f, "node", p, 1, kNodeCount, true).value_or(0));
        break;
      case Fault::Kind::sensor_failure: {
        r.map(f, p, {"kind", "at_s", "until_s", "sensor"});
        if (const auto s = r.string(f, "sensor", p, true)) {
          if (const auto k = sensor_kind(*s)) fault.sensor = *k;
          else r.error(f["sensor"], p + ".sensor",
                       fmt::format("unknown sensor '{}' (expected laser, ultrasonic, imu, "
                                   "rf_wire, battery)", *s));
        }
        break;
      }
      case Fault::Kind::frame_corruption:
        r.map(f, p, {"kind", "at_s", "until_s", "rate", "node"});
        fault.rate = r.number(f, "rate", p, 0, 1, true).value_or(0);
        fault.node = static_cast<int>(r.integer(f, "node", p, 1, kNodeCount).value_or(0));
        break;
      case Fault::Kind::low_friction:
        r.map(f, p, {"kind", "at_s", "until_s", "area", "friction"});
        if (f["area"]) fault.patch.area = read_rect(r, f["area"], p + ".area");
        else r.error(f, p + ".area", "required rectangle missing");
        fault.patch.friction = r.number(f, "friction", p, 0, 2, true).value_or(0.1);
        break;
      case Fault::Kind::battery_drain:
        r.map(f, p, {"kind", "at_s", "until_s", "drain_v_per_s"});
        fault.drain_v_per_s = r.number(f, "drain_v_per_s", p, 0, 100, true).value_or(0);
        break;
    }
    const double at = r.number(f, "at_s", p, 0, duration_s, true).value_or(0);
    fault.at_ns = seconds_to_ns(at);
    if (const auto until = r.number(f, "until_s", p, 0, kBig)) {
      if (*until <= at) r.error(f["until_s"], p + ".until_s", fmt::format("must be after at_s ({})", at));
      fault.until_ns = seconds_to_ns(*until);
    }
    faults.push_back(fault);
  }
  return faults;
}

void read_criteria(criteria::ReadContext& ctx, const YAML::Node& n, const std::string& path, Criteria& c) {
  // The keys are the table's (bench/campaign/criteria/table.cpp); each is read by its unit.
  if (!ctx.errors.map(n, path, criteria::campaign_keys())) return;
  for (const criteria::Criterion* criterion : criteria::table()) {
    if (criterion->key.empty()) continue;
    const std::string key(criterion->key);
    if (const YAML::Node value = n[key]) criterion->read(ctx, value, path + "." + key, c);
  }
}

// A key of the scenario, else of the defaults.
YAML::Node pick(const YAML::Node& scenario, const YAML::Node& defaults, const char* key) {
  if (scenario[key]) return scenario[key];
  if (defaults && defaults.IsMap() && defaults[key]) return defaults[key];
  return YAML::Node(YAML::NodeType::Undefined);
}

constexpr std::initializer_list<const char*> kScenarioKeys = {
    "name", "description", "world", "start", "mission", "nodes", "faults", "seed",
    "duration_s", "battery", "laser", "tx_policy", "criteria", "plot_signals"};

// plot_signals: a list of MESSAGE.Signal names (checked against the catalogue by
// check_plot_signals, which the runner calls: the reader has no DBC).
std::vector<Scenario::PlotSignal> read_plot_signals(Reader& r, const YAML::Node& n, const std::string& path) {
  std::vector<Scenario::PlotSignal> out;
  if (!n.IsSequence()) {
    r.error(n, path, "expected a list of MESSAGE.Signal names");
    return out;
  }
  for (std::size_t i = 0; i < n.size(); ++i) {
    const YAML::Node e = n[i];
    const std::optional<analyzer::SignalName> name = e.IsScalar() ? analyzer::parse_signal_name(e.Scalar()) : std::nullopt;
    if (!name) {
      r.error(e, fmt::format("{}[{}]", path, i), fmt::format("expected MESSAGE.Signal, got '{}'", yaml_input::scalar_text(e)));
      continue;
    }
    const YAML::Mark m = e.Mark();
    out.push_back({name->message, name->signal, m.is_null() ? 0 : m.line + 1, m.is_null() ? 0 : m.column + 1});
  }
  return out;
}

Scenario read_scenario(Reader& r, const Catalogue* catalogue, const YAML::Node& s, const YAML::Node& defaults,
                       const std::string& path) {
  Scenario sc;
  sc.line = r.line(s);
  r.map(s, path, kScenarioKeys);
  sc.name = r.string(s, "name", path, true).value_or("");
  if (s.IsMap() && s["name"] && s["name"].IsScalar()) {
    if (const std::string why = scenario_name_problem(sc.name); !why.empty()) {
      r.error(s["name"], path + ".name", why);
      sc.name.clear();  // no path or message is built from it
    }
  }
  sc.description = r.string(s, "description", path).value_or("");
  const std::string p = sc.name.empty() ? path : fmt::format("scenarios[{}]", sc.name);

  if (const YAML::Node w = pick(s, defaults, "world")) sc.world = read_world(r, w, p + ".world");
  else r.error(s, p + ".world", "required (in the scenario or in defaults)");
  if (const YAML::Node st = pick(s, defaults, "start")) sc.start = read_pose(r, st, p + ".start");
  else r.error(s, p + ".start", "required (in the scenario or in defaults)");
  if (const YAML::Node m = pick(s, defaults, "mission")) sc.mission = read_mission(r, m, p + ".mission");
  else r.error(s, p + ".mission", "required (in the scenario or in defaults)");
  if (const YAML::Node n = pick(s, defaults, "nodes")) sc.nodes = read_nodes(r, n, p + ".nodes", sc.processes, sc.interfaces);

  const YAML::Node holder = s["seed"] ? s : defaults;
  if (holder && holder["seed"]) {
    sc.seed = static_cast<std::uint64_t>(
        r.integer(holder, "seed", p, 0, std::numeric_limits<long long>::max()).value_or(1));
  }
  const YAML::Node dh = s["duration_s"] ? s : defaults;
  double duration_s = 60;
  if (dh && dh["duration_s"]) duration_s = r.number(dh, "duration_s", p, 0.001, 86400).value_or(60);
  sc.duration_ns = seconds_to_ns(duration_s);

  if (const YAML::Node b = pick(s, defaults, "battery")) {
    const std::string bp = p + ".battery";
    if (r.map(b, bp, {"start_v", "low_v"})) {
      sc.battery_v = r.number(b, "start_v", bp, 1, 100).value_or(sc.battery_v);
      sc.low_battery_v = r.number(b, "low_v", bp, 1, 100).value_or(sc.low_battery_v);
    }
  }
  if (const YAML::Node l = pick(s, defaults, "laser")) {
    const std::string lp = p + ".laser";
    if (r.map(l, lp, {"baud", "angle_deg", "resolution_deg"})) {
      if (auto baud = r.integer(l, "baud", lp, 0, 1'000'000)) {
        if (*baud != 9600 && *baud != 19200 && *baud != 38400 && *baud != 500000) {
          r.error(l["baud"], lp + ".baud", "expected 9600, 19200, 38400 or 500000");
        } else {
          sc.laser.baud = static_cast<std::uint32_t>(*baud);
        }
      }
      if (auto a = r.integer(l, "angle_deg", lp, 0, 360)) {
        if (*a != 100 && *a != 180) r.error(l["angle_deg"], lp + ".angle_deg", "expected 100 or 180");
        else sc.laser.angle_deg = static_cast<int>(*a);
      }
      if (auto res = r.number(l, "resolution_deg", lp, 0, 10)) {
        const int cdeg = static_cast<int>(std::lround(*res * 100));
        if (cdeg != 100 && cdeg != 50 && cdeg != 25) {
          r.error(l["resolution_deg"], lp + ".resolution_deg", "expected 1, 0.5 or 0.25");
        } else if (sc.laser.angle_deg == 180 && cdeg == 25) {
          r.error(l["resolution_deg"], lp + ".resolution_deg", "0.25 deg needs angle_deg 100");
        } else {
          sc.laser.resolution_cdeg = cdeg;
        }
      }
    }
  }
  if (const YAML::Node tp = pick(s, defaults, "tx_policy")) {
    const std::string v = tp.IsScalar() ? tp.Scalar() : "";
    if (v == "careful") sc.tx_policy = TxPolicy::careful;
    else if (v == "buffer-order") sc.tx_policy = TxPolicy::buffer_order;
    else r.error(tp, p + ".tx_policy", "expected careful or buffer-order");
  }
  criteria::ReadContext ctx{r, catalogue};
  if (defaults && defaults.IsMap() && defaults["criteria"]) {
    read_criteria(ctx, defaults["criteria"], "defaults.criteria", sc.criteria);
  }
  if (s["criteria"]) read_criteria(ctx, s["criteria"], p + ".criteria", sc.criteria);
  if (s["faults"]) sc.faults = read_faults(r, s["faults"], p + ".faults", duration_s);
  if (const YAML::Node ps = pick(s, defaults, "plot_signals"))
    sc.plot_signals = read_plot_signals(r, ps, s["plot_signals"] ? p + ".plot_signals" : "defaults.plot_signals");
  for (const Fault& f : sc.faults) {
    if ((f.kind == Fault::Kind::node_crash || f.kind == Fault::Kind::bus_off) && f.node >= 1 &&
        sc.nodes[static_cast<std::size_t>(f.node - 1)] != NodeMode::emulated) {
      r.error(s["faults"], p + ".faults",
              fmt::format("fault on line {} targets node {}, which is not emulated", f.line, f.node));
    }
  }
  // Each criterion's setting against the rest of the scenario (faults, nodes).
  for (const criteria::Criterion* criterion : criteria::table()) criterion->check(sc, p + ".criteria", r);
  return sc;
}

}  // namespace

std::string scenario_name_problem(std::string_view name) {
  if (name.empty()) return "a scenario name may not be empty";
  if (name.size() > kMaxScenarioNameChars) {
    return fmt::format("a scenario name has at most {} characters, this one {}", kMaxScenarioNameChars, name.size());
  }
  const auto alnum = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'); };
  for (std::size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (alnum(c) || (i > 0 && (c == '.' || c == '_' || c == '-'))) continue;
    const auto byte = static_cast<unsigned char>(c);
    const std::string shown = byte < 0x20 || byte >= 0x7f ? fmt::format("byte 0x{:02x}", byte) : fmt::format("'{}'", c);
    return fmt::format("{} at character {} is not allowed in a scenario name (it names a folder: letters, digits, "
                       "'.', '_' and '-', the first a letter or digit)",
                       shown, i + 1);
  }
  return {};
}

CampaignError::CampaignError(std::vector<std::string> errors)
    : std::runtime_error(join_errors(errors)), errors_(std::move(errors)) {}

Campaign parse_campaign(const std::string& text, const std::string& filename, const Catalogue* catalogue) {
  return yaml_input::read_yaml(
      text, filename, {"error: YAML syntax: ", "error: unexpected structure: "},
      [&](const YAML::Node& root) {
        if (const auto d = yaml_input::find_duplicate_key(root)) {
          throw CampaignError({fmt::format("{}: error: {}", yaml_input::where(filename, d->second),
                                           yaml_input::duplicate_key_message(*d))});
        }
        Reader r(filename);
        Campaign c;
        c.path = filename;
        if (!r.map(root, "", {"campaign", "description", "defaults", "scenarios"})) {
          throw CampaignError(r.errors());
        }
        c.name = r.string(root, "campaign", "", true).value_or("");
        const YAML::Node defaults = root["defaults"];
        if (defaults) r.map(defaults, "defaults", kScenarioKeys);
        const YAML::Node list = root["scenarios"];
        if (!list || !list.IsSequence() || list.size() == 0) {
          r.error(list ? list : root, "scenarios", "expected a non-empty list of scenarios");
        } else {
          std::set<std::string> names;
          for (std::size_t i = 0; i < list.size(); ++i) {
            Scenario sc = read_scenario(r, catalogue, list[i], defaults, fmt::format("scenarios[{}]", i));
            if (!sc.name.empty() && !names.insert(sc.name).second) {
              r.error(list[i]["name"], fmt::format("scenarios[{}].name", i),
                      fmt::format("duplicate scenario name '{}'", sc.name));
            }
            c.scenarios.push_back(std::move(sc));
          }
        }
        if (!r.errors().empty()) throw CampaignError(r.errors());
        return c;
      },
      [](const std::string& message) { throw CampaignError({message}); });
}

Campaign load_campaign(const std::string& path, const Catalogue* catalogue) {
  std::string text;
  try {
    text = can::read_text_file(path);  // bounded: /dev/zero is an error at line 1, not all memory
  } catch (const can::TextLimitError& e) {
    throw CampaignError({fmt::format("{}:{}:{}: error: {}", path, e.line(), e.column(), e.what())});
  } catch (const std::system_error& e) {
    throw std::runtime_error(fmt::format("{}: error: cannot read the campaign file: {}", path, e.what()));
  }
  return parse_campaign(text, path, catalogue);
}

std::int64_t corrupted_frames_bound(std::int64_t frames, double p, double exceedance) {
  if (!(p >= 0 && p <= 1)) throw std::invalid_argument(fmt::format("corruption rate {} is outside 0..1", p));
  if (!(exceedance > 0 && exceedance < 1)) throw std::invalid_argument(fmt::format("exceedance {} is outside (0, 1)", exceedance));
  if (frames < 0 || frames > 10'000'000) throw std::invalid_argument(fmt::format("{} frames is outside 0..10^7", frames));
  if (p == 0 || frames == 0) return 0;
  if (p == 1) return frames;
  // The probabilities of j hits, j = 0..frames, in log space (no underflow of p^j), then
  // the upper tail summed from the top, smallest terms first.
  const double lp = std::log(p), lq = std::log1p(-p);
  const double lf = std::lgamma(static_cast<double>(frames) + 1);
  std::vector<double> pmf(static_cast<std::size_t>(frames) + 1);
  for (std::int64_t j = 0; j <= frames; ++j) {
    const double jd = static_cast<double>(j);
    pmf[static_cast<std::size_t>(j)] =
        std::exp(lf - std::lgamma(jd + 1) - std::lgamma(static_cast<double>(frames - j) + 1) + jd * lp +
                 static_cast<double>(frames - j) * lq);
  }
  double tail = 0;  // P(X > k) for the k below
  for (std::int64_t k = frames; k > 0; --k) {
    tail += pmf[static_cast<std::size_t>(k)];
    if (tail > exceedance) return k;  // P(X > k - 1) exceeds it: k is the smallest
  }
  return 0;
}

analyzer::ErrorModel injected_error_model(const Scenario& scenario, const CorruptionBound& corruption) {
  analyzer::ErrorModel m;
  double rate = 0;
  for (const Fault& f : scenario.faults) {
    if (f.kind == Fault::Kind::frame_corruption) rate += f.rate;
    if (f.kind == Fault::Kind::bus_off) m.burst += 32;
  }
  if (rate > 0) {
    // The shortest frame: 47 bit times (SOF, 11-bit identifier, RTR, IDE, r0, DLC 0, CRC
    // and its delimiter, ACK, EOF, intermission; no stuff bits).
    const double shortest_ns = 47.0 * 1e9 / static_cast<double>(corruption.bitrate_bps);
    const auto frames = static_cast<std::int64_t>(std::floor(corruption.window_ns / shortest_ns)) + 1;
    const std::int64_t k = corrupted_frames_bound(frames, std::min(rate, 1.0), corruption.exceedance);
    m.burst += static_cast<int>(k);
    if (k > 0) m.interval_ns = corruption.window_ns / static_cast<double>(k);
  }
  return m;
}

std::vector<Scenario::PlotSignal> plot_signals_of(const Scenario& scenario) {
  if (!scenario.plot_signals.empty()) return scenario.plot_signals;
  std::vector<Scenario::PlotSignal> out;
  for (const analyzer::SignalName& n : analyzer::default_plot_signals()) out.push_back({n.message, n.signal, 0, 0});
  return out;
}

std::vector<std::string> check_plot_signals(const Campaign& campaign, const can::Database& catalogue) {
  std::vector<std::string> errors;
  for (const Scenario& sc : campaign.scenarios) {
    for (const Scenario::PlotSignal& ps : plot_signals_of(sc)) {
      // The one resolver of both files' plot_signals (cananalyze's requirements too).
      const std::string what = analyzer::signal_name_problem(catalogue, {ps.message, ps.signal});
      if (what.empty()) continue;
      const std::string where = ps.line ? fmt::format("{}:{}:{}", campaign.path, ps.line, ps.column) : campaign.path;
      errors.push_back(fmt::format("{}: error: scenarios[{}].plot_signals: {}", where, sc.name, what));
    }
  }
  return errors;
}

}  // namespace hil::bench
