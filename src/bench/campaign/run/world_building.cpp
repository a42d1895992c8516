#include "bench/campaign/run/scenario_run.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench::run {

namespace {

std::string node_name_of(int node) { return fmt::format("n{}", node); }

plant::WorldDescription plant_world(const Scenario& sc, const std::vector<FrictionPatch>& patches) {
  plant::WorldDescription w;
  w.source = sc.name;
  w.floor_size_m = {sc.world.width_m, sc.world.length_m};
  for (std::size_t i = 0; i < patches.size(); ++i) {
    plant::FloorPatch fp;
    fp.name = fmt::format("patch{}", i);
    fp.min_m = {patches[i].area.x_m, patches[i].area.y_m};
    fp.max_m = {patches[i].area.x_m + patches[i].area.w_m, patches[i].area.y_m + patches[i].area.h_m};
    fp.friction = patches[i].friction;
    w.patches.push_back(fp);
  }
  for (std::size_t i = 0; i < sc.world.obstacles.size(); ++i) {
    const Rect& r = sc.world.obstacles[i];
    plant::Obstacle o;
    o.name = fmt::format("obstacle{}", i);
    o.kind = plant::ObstacleKind::kBox;
    o.center_m = {r.x_m + r.w_m / 2, r.y_m + r.h_m / 2};
    o.size_m = {r.w_m, r.h_m, 1.0};
    w.obstacles.push_back(o);
  }
  for (std::size_t i = 0; i < sc.world.rough.size(); ++i) {
    const RoughPatch& r = sc.world.rough[i];
    plant::RoughArea a;
    a.name = fmt::format("rough{}", i);
    a.min_m = {r.area.x_m, r.area.y_m};
    a.max_m = {r.area.x_m + r.area.w_m, r.area.y_m + r.area.h_m};
    a.bump_height_m = r.bump_height_m;
    a.bump_spacing_m = std::min({r.bump_spacing_m, r.area.w_m, r.area.h_m});
    a.friction = r.friction;
    a.roller_friction = r.roller_friction;
    a.rolling_resistance = r.rolling_resistance;
    w.rough.push_back(a);
  }
  for (const Vec2& p : sc.world.rf_wire) w.guide_wire.points_m.emplace_back(p.x_m, p.y_m);
  w.charger = {sc.world.charger.x_m, sc.world.charger.y_m, 0.0};
  w.start = {sc.start.x_m, sc.start.y_m, sc.start.yaw_rad};
  return w;
}

}  // namespace

bool Run::sensor_failed(Sensor s) const {
  const TimeNs t = sched_.now();
  for (const Fault& f : sc_.faults) {
    if (f.kind == Fault::Kind::sensor_failure && f.sensor == s && t >= f.at_ns &&
        (!f.until_ns || t < *f.until_ns)) {
      return true;
    }
  }
  return false;
}

double Run::battery_drain_v() const {
  const TimeNs t = sched_.now();
  double v = 0;
  for (const Fault& f : sc_.faults) {
    if (f.kind != Fault::Kind::battery_drain || t < f.at_ns) continue;
    const TimeNs end = f.until_ns ? std::min(t, *f.until_ns) : t;
    v += f.drain_v_per_s * static_cast<double>(end - f.at_ns) * 1e-9;  // the plant's input, as seeded runs had it
  }
  return v;
}

RfReadingHw Run::rf_reading() {
  RfReadingHw r;
  if (sensor_failed(Sensor::rf_wire)) return r;
  const plant::RfWireReading w = plant_->rf_wire();
  r.ok = true;
  r.on_wire = w.detected;
  r.offset_left_m = w.lateral_offset_m;
  r.strength_pct = std::min(100.0, 100.0 * w.signal_v / 0.5);
  // Heading of the nearest wire segment (its direction towards the charger, the wire's
  // last point) relative to the body: the two-axis coil pair's reading.
  const plant::Pose2 p = plant_->pose();
  const WirePoint np = nearest_on_wire(sc_.world.rf_wire, {p.x_m, p.y_m});
  if (sc_.world.rf_wire.size() >= 2) {
    std::size_t seg = np.segment;
    const Vec2 end = sc_.world.rf_wire[seg + 1];
    // Near a corner the coil pair already sees the next leg.
    if (seg + 2 < sc_.world.rf_wire.size() && std::hypot(end.x_m - np.point.x_m, end.y_m - np.point.y_m) < 0.4) ++seg;
    const Vec2 a = sc_.world.rf_wire[seg], b = sc_.world.rf_wire[seg + 1];
    double h = std::atan2(b.y_m - a.y_m, b.x_m - a.x_m) - p.yaw_rad;
    while (h > std::numbers::pi) h -= 2 * std::numbers::pi;
    while (h < -std::numbers::pi) h += 2 * std::numbers::pi;
    r.heading_rad = h;
  }
  r.at_charger = std::hypot(p.x_m - sc_.world.charger.x_m, p.y_m - sc_.world.charger.y_m) < 0.3;
  return r;
}

void Run::build() {
  patches_ = sc_.world.low_friction;
  for (const Fault& f : sc_.faults) {
    if (f.kind == Fault::Kind::low_friction) patches_.push_back(f.patch);  // present from the start
  }
  plant::PlantConfig pc;
  pc.laser.field_deg = sc_.laser.angle_deg;
  pc.laser.resolution_qdeg = sc_.laser.resolution_cdeg / 25;
  plant_ = std::make_unique<plant::Plant>(plant_world(sc_, patches_), pc, rng_);

  lms::ScanConfig lc;
  lc.angle_deg = 180;  // power-up configuration; the laser node sets the campaign's
  lc.resolution_cdeg = 100;
  lc.unit = lms::Unit::mm;
  lc.baud = 9600;
  lms_ = std::make_unique<lms::Lms291>(
      [this](TimeNs, const lms::ScanConfig& cfg) {
        const plant::LaserScan& scan = plant_->laser_scan();
        std::vector<double> out(static_cast<std::size_t>(cfg.value_count()), kInf);
        if (sensor_failed(Sensor::laser)) return out;
        const double unit = plant_->laser().unit_m();
        for (std::size_t i = 0; i < out.size() && i < scan.values.size(); ++i) {
          const std::uint16_t v = scan.values[i];
          out[i] = v >= plant::kLmsOverflow ? kInf : v * unit;
        }
        return out;
      },
      lc);

  // Controllers for every present node, in node order.
  ctrl_.fill(-1);
  for (int n = 1; n <= kNodeCount; ++n) {
    if (sc_.nodes[static_cast<std::size_t>(n - 1)] == NodeMode::absent) continue;
    ControllerConfig cc;
    cc.name = node_name_of(n);
    Mcp2515& m = bus_.add_controller(cc);
    ctrl_[static_cast<std::size_t>(n - 1)] = m.index();
    if (recorder_.node_of_ctrl_.size() <= static_cast<std::size_t>(m.index())) {
      recorder_.node_of_ctrl_.resize(static_cast<std::size_t>(m.index()) + 1, 0);
    }
    recorder_.node_of_ctrl_[static_cast<std::size_t>(m.index())] = n;
  }
  recorder_.start_bench_trace(bus_.bit_ns());
  bus_.add_sink(&recorder_);
  for (int n = 1; n <= kNodeCount; ++n) {
    const auto i = static_cast<std::size_t>(n - 1);
    if (sc_.nodes[i] != NodeMode::external) continue;
    if (sc_.interfaces[i]) {
      if (real_nodes_on(sc_, sc_.interfaces[i]->bus).front() == n) build_real_nodes(sc_.interfaces[i]->bus);
      continue;
    }
    if (!sc_.processes[i]) continue;
    if (n > 4) throw std::runtime_error(fmt::format("{}: node {}: only wheel nodes (1-4) can be firmware processes", sc_.name, n));
    build_external(n, bus_.controller(ctrl_[i]));
  }

  for (int n = 1; n <= kNodeCount; ++n) {
    const auto i = static_cast<std::size_t>(n - 1);
    if (sc_.nodes[i] != NodeMode::emulated) continue;
    links_.push_back(std::make_unique<CanPortLink>(bus_.controller(ctrl_[i]), sc_.tx_policy));
    NodeConfig nc;
    nc.node = n;
    nc.mission = sc_.mission;
    nc.world = sc_.world;
    nc.home = sc_.start;
    nc.low_battery_v = sc_.low_battery_v;
    nc.laser_baud = sc_.laser.baud;
    nc.laser_angle_deg = sc_.laser.angle_deg;
    nc.laser_resolution_cdeg = sc_.laser.resolution_cdeg;
    nc.inertial = sc_.inertial;
    NodeHardware hw;
    if (n <= 4) {
      const int w = n - 1;
      hw.wheel.set_voltage = [this, w](double v) { plant_->set_motor_voltage(w, v); };
      hw.wheel.set_powered = [this, w](bool p) { plant_->set_motor_powered(w, p); };
      hw.wheel.encoder_counts = [this, w] { return plant_->encoder_counts(w); };
      hw.wheel.current_a = [this, w] { return plant_->motor_current_a(w); };
      hw.wheel.set_normal_wheel = [this, w](bool normal) {
        plant_->set_wheel_mode(w, normal ? plant::WheelMode::kNormal : plant::WheelMode::kMecanum);
      };
      hw.wheel.wheel_mode = [this, w] {
        if (plant_->wheel_switching(w)) return 2;
        return plant_->wheel_mode(w) == plant::WheelMode::kNormal ? 1 : 0;
      };
    }
    hw.imu.read = [this] {
      ImuReading r;
      if (sensor_failed(Sensor::imu)) return r;
      const plant::ImuSample s = plant_->imu_sample();
      r.ok = true;
      r.accel_x_m_s2 = s.specific_force_m_s2.x();
      r.accel_y_m_s2 = s.specific_force_m_s2.y();
      r.accel_z_m_s2 = s.specific_force_m_s2.z();
      r.gyro_x_rad_s = s.rate_rad_s.x();
      r.gyro_y_rad_s = s.rate_rad_s.y();
      r.gyro_z_rad_s = s.rate_rad_s.z();
      return r;
    };
    hw.laser.write = [this](TimeNs t, const std::vector<std::uint8_t>& b) { lms_->host_write(t, b); };
    hw.laser.read = [this](TimeNs t, std::vector<std::uint8_t>& out) { lms_->read_until(t, out); };
    hw.rf.read_rf = [this] { return rf_reading(); };
    hw.rf.battery_no_load_v = [this]() -> std::optional<double> {
      if (sensor_failed(Sensor::battery)) return std::nullopt;
      return plant_->battery_no_load_voltage_v() - battery_drain_v();
    };
    hw.rf.battery_soc = [this] { return plant_->battery_soc(); };
    hw.ultrasonic.read = [this] {
      UltrasonicReadingHw r;
      r.range_m.fill(kInf);
      if (sensor_failed(Sensor::ultrasonic)) return r;
      const plant::UltrasonicReading u = plant_->ultrasonic_range();
      r.ok = true;
      r.range_m[0] = u.echo ? u.range_m : kInf;  // the plant models the front transducer
      return r;
    };
    fw_[i] = make_firmware(std::move(nc), sched_, *links_.back(), cat_, std::move(hw));
    fw_[i]->start(0);
  }
}

}  // namespace hil::bench::run
