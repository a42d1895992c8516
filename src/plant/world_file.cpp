#include "plant/world_file.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "yaml_input/boundary.hpp"
#include "yaml_input/duplicate_keys.hpp"
#include "yaml_input/reader.hpp"

namespace hil::plant {

double WorldDescription::friction_at(double x, double y) const {
  if (const RoughArea* a = rough_at(x, y); a != nullptr && a->friction >= 0) return a->friction;
  for (auto it = patches.rbegin(); it != patches.rend(); ++it) {
    if (x >= it->min_m.x() && x <= it->max_m.x() && y >= it->min_m.y() && y <= it->max_m.y())
      return it->friction;
  }
  return floor_friction;
}

const RoughArea* WorldDescription::rough_at(double x, double y) const {
  for (auto it = rough.rbegin(); it != rough.rend(); ++it) {
    if (it->contains(x, y)) return &*it;
  }
  return nullptr;
}

namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// Stops at the first error, "NAME:LINE:COL: what" (the mechanics: yaml_input/reader.hpp).
class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}

  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    throw WorldFileError(fmt::format("{}: {}", yaml_input::located(name_, yaml_input::place_of(at)), what));
  }

  // Rejects keys other than `allowed`, so that a misspelt key is an error, not ignored.
  void keys(const YAML::Node& map, const std::string& where,
            std::initializer_list<const char*> allowed) const {
    if (!map.IsMap()) fail(map, fmt::format("expected a mapping for {}", where));
    const std::vector<std::string> ok(allowed.begin(), allowed.end());
    const std::vector<YAML::Node> unknown = yaml_input::unknown_keys(map, ok);
    if (!unknown.empty()) {
      fail(unknown.front(), fmt::format("unknown key '{}' in {} (expected one of: {})", unknown.front().Scalar(), where,
                                        yaml_input::key_list(ok)));
    }
  }

  YAML::Node need(const YAML::Node& map, const char* key, const std::string& where) const {
    const YAML::Node n = map[key];
    if (!n) fail(map, fmt::format("{} needs '{}'", where, key));
    return n;
  }

  double number(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, fmt::format("expected a number for {}", what));
    double v = 0;
    if (!YAML::convert<double>::decode(n, v)) fail(n, fmt::format("expected a number for {}, got '{}'", what, n.Scalar()));
    if (!std::isfinite(v)) fail(n, fmt::format("expected a finite number for {}", what));
    return v;
  }

  double in_range(const YAML::Node& n, const std::string& what, double lo, double hi) const {
    const double v = number(n, what);
    if (v < lo || v > hi) fail(n, fmt::format("{} must be in [{}, {}], got {}", what, lo, hi, v));
    return v;
  }

  double positive(const YAML::Node& n, const std::string& what) const {
    const double v = number(n, what);
    if (v <= 0) fail(n, fmt::format("expected a positive number for {}, got {}", what, v));
    return v;
  }

  std::vector<double> numbers(const YAML::Node& n, std::size_t count,
                              const std::string& what) const {
    if (!n.IsSequence() || n.size() != count)
      fail(n, fmt::format("expected a list of {} numbers for {}", count, what));
    std::vector<double> out;
    for (const auto& e : n) out.push_back(number(e, what));
    return out;
  }

  Eigen::Vector2d vec2(const YAML::Node& n, const std::string& what) const {
    const auto v = numbers(n, 2, what);
    return {v[0], v[1]};
  }

  double friction(const YAML::Node& n, const std::string& what) const {
    const double mu = number(n, what);
    if (mu < 0 || mu > 2) fail(n, fmt::format("friction for {} must be in [0, 2], got {}", what, mu));
    return mu;
  }

  Pose2 pose(const YAML::Node& n, const std::string& what) const {
    const auto v = numbers(n, 3, what + " (x_m, y_m, yaw_deg)");
    return Pose2{v[0], v[1], v[2] * kDegToRad};
  }

  std::string text(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, fmt::format("expected text for {}", what));
    return n.Scalar();
  }

 private:
  std::string name_;
};

}  // namespace

namespace {

WorldDescription parse_world_document(const YAML::Node& root, const std::string& name) {
  Reader r(name);
  if (!root || root.IsNull()) throw WorldFileError(fmt::format("{}: empty world file", name));
  r.keys(root, "the world", {"floor", "patches", "rough", "obstacles", "guide_wire", "charger", "start"});

  WorldDescription w;
  w.source = name;
  const YAML::Node floor = r.need(root, "floor", "the world");
  r.keys(floor, "floor", {"size_m", "friction"});
  {
    const YAML::Node size = r.need(floor, "size_m", "floor");
    w.floor_size_m = r.vec2(size, "floor.size_m");
    if (w.floor_size_m.minCoeff() <= 0) r.fail(size, "floor.size_m must be positive");
  }
  w.floor_friction = r.friction(r.need(floor, "friction", "floor"), "floor");

  auto inside_floor = [&](const YAML::Node& at, const Eigen::Vector2d& p, const std::string& what) {
    if (p.x() < 0 || p.y() < 0 || p.x() > w.floor_size_m.x() || p.y() > w.floor_size_m.y())
      r.fail(at, fmt::format("{} ({}, {}) is outside the floor [0, {}] x [0, {}]", what, p.x(),
                             p.y(), w.floor_size_m.x(), w.floor_size_m.y()));
  };

  if (const YAML::Node patches = root["patches"]) {
    if (!patches.IsSequence()) r.fail(patches, "expected a list for patches");
    for (const auto& pn : patches) {
      r.keys(pn, "a patch", {"name", "min_m", "max_m", "friction"});
      FloorPatch p;
      p.name = r.text(r.need(pn, "name", "a patch"), "patch name");
      p.min_m = r.vec2(r.need(pn, "min_m", "patch " + p.name), "min_m");
      const YAML::Node max_node = r.need(pn, "max_m", "patch " + p.name);
      p.max_m = r.vec2(max_node, "max_m");
      if ((p.max_m - p.min_m).minCoeff() <= 0)
        r.fail(max_node, fmt::format("patch {}: max_m must exceed min_m in x and y", p.name));
      p.friction = r.friction(r.need(pn, "friction", "patch " + p.name), "patch " + p.name);
      w.patches.push_back(p);
    }
  }

  if (const YAML::Node rough = root["rough"]) {
    if (!rough.IsSequence()) r.fail(rough, "expected a list for rough");
    for (const auto& an : rough) {
      r.keys(an, "a rough area", {"name", "min_m", "max_m", "bump_height_m", "bump_spacing_m",
                                  "friction", "roller_friction", "rolling_resistance"});
      RoughArea a;
      a.name = r.text(r.need(an, "name", "a rough area"), "rough area name");
      const std::string what = "rough area " + a.name;
      const YAML::Node min_node = r.need(an, "min_m", what);
      a.min_m = r.vec2(min_node, "min_m");
      inside_floor(min_node, a.min_m, what + " min_m");
      const YAML::Node max_node = r.need(an, "max_m", what);
      a.max_m = r.vec2(max_node, "max_m");
      inside_floor(max_node, a.max_m, what + " max_m");
      if ((a.max_m - a.min_m).minCoeff() <= 0)
        r.fail(max_node, fmt::format("{}: max_m must exceed min_m in x and y", what));
      // Bumps below the suspension's 5 cm travel; node spacing at least 2 cm (finer
      // than the wheel's contact cannot be felt) and at most the area's shorter side.
      if (const YAML::Node n = an["bump_height_m"]) a.bump_height_m = r.in_range(n, what + " bump_height_m", 0, 0.05);
      if (const YAML::Node n = an["bump_spacing_m"]) {
        a.bump_spacing_m = r.in_range(n, what + " bump_spacing_m", 0.02, 10);
        if (a.bump_spacing_m > (a.max_m - a.min_m).minCoeff())
          r.fail(n, fmt::format("{} bump_spacing_m {} exceeds the area's shorter side {}", what,
                                a.bump_spacing_m, (a.max_m - a.min_m).minCoeff()));
      }
      if (const YAML::Node n = an["friction"]) a.friction = r.friction(n, what);
      if (const YAML::Node n = an["roller_friction"]) a.roller_friction = r.in_range(n, what + " roller_friction", 0, 2);
      if (const YAML::Node n = an["rolling_resistance"]) a.rolling_resistance = r.in_range(n, what + " rolling_resistance", 0, 1);
      w.rough.push_back(a);
    }
  }

  if (const YAML::Node obstacles = root["obstacles"]) {
    if (!obstacles.IsSequence()) r.fail(obstacles, "expected a list for obstacles");
    for (const auto& on : obstacles) {
      r.keys(on, "an obstacle", {"name", "kind", "center_m", "size_m", "yaw_deg"});
      Obstacle o;
      o.name = r.text(r.need(on, "name", "an obstacle"), "obstacle name");
      const YAML::Node kind = r.need(on, "kind", "obstacle " + o.name);
      const std::string k = r.text(kind, "kind");
      if (k == "wall") o.kind = ObstacleKind::kWall;
      else if (k == "rack") o.kind = ObstacleKind::kRack;
      else if (k == "box") o.kind = ObstacleKind::kBox;
      else r.fail(kind, fmt::format("obstacle {}: kind must be wall, rack or box, got '{}'", o.name, k));
      o.center_m = r.vec2(r.need(on, "center_m", "obstacle " + o.name), "center_m");
      const YAML::Node size = r.need(on, "size_m", "obstacle " + o.name);
      const auto s = r.numbers(size, 3, "size_m (x, y, height)");
      o.size_m = {s[0], s[1], s[2]};
      if (o.size_m.minCoeff() <= 0) r.fail(size, fmt::format("obstacle {}: size_m must be positive", o.name));
      if (const YAML::Node yaw = on["yaw_deg"]) o.yaw_rad = r.number(yaw, "yaw_deg") * kDegToRad;
      w.obstacles.push_back(o);
    }
  }

  if (const YAML::Node wire = root["guide_wire"]) {
    r.keys(wire, "guide_wire", {"points_m", "current_a", "frequency_hz"});
    const YAML::Node pts = r.need(wire, "points_m", "guide_wire");
    if (!pts.IsSequence() || pts.size() < 2) r.fail(pts, "guide_wire.points_m needs at least 2 points");
    for (const auto& pn : pts) {
      const Eigen::Vector2d p = r.vec2(pn, "a guide wire point");
      inside_floor(pn, p, "guide wire point");
      w.guide_wire.points_m.push_back(p);
    }
    if (const YAML::Node c = wire["current_a"]) w.guide_wire.current_a = r.positive(c, "current_a");
    if (const YAML::Node f = wire["frequency_hz"]) w.guide_wire.frequency_hz = r.positive(f, "frequency_hz");
  }

  if (const YAML::Node charger = root["charger"]) {
    r.keys(charger, "charger", {"pose"});
    const YAML::Node p = r.need(charger, "pose", "charger");
    w.charger = r.pose(p, "charger.pose");
    inside_floor(p, {w.charger.x_m, w.charger.y_m}, "charger");
  }
  const YAML::Node start = r.need(root, "start", "the world");
  r.keys(start, "start", {"pose"});
  const YAML::Node sp = r.need(start, "pose", "start");
  w.start = r.pose(sp, "start.pose");
  inside_floor(sp, {w.start.x_m, w.start.y_m}, "start");
  return w;
}

}  // namespace

WorldDescription parse_world(const std::string& yaml_text, const std::string& name) {
  return yaml_input::read_yaml(
      yaml_text, name, {"YAML syntax: ", "unexpected structure: "},
      [&](const YAML::Node& root) {
        if (const auto d = yaml_input::find_duplicate_key(root)) {
          throw WorldFileError(
              fmt::format("{}: {}", yaml_input::where(name, d->second), yaml_input::duplicate_key_message(*d)));
        }
        return parse_world_document(root, name);
      },
      [](const std::string& message) { throw WorldFileError(message); });
}

WorldDescription load_world(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw WorldFileError(fmt::format("{}: cannot open world file", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw WorldFileError(fmt::format("{}: read error", path));
  return parse_world(text.str(), path);
}

}  // namespace hil::plant
