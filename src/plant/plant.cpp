#include "plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::plant {

namespace {
void check_wheel(int wheel) {
  if (wheel < 0 || wheel >= kWheelCount)
    throw std::out_of_range(fmt::format("wheel index {} outside 0..3", wheel));
}
// The kinematics, the motors and the encoders describe the same gearbox and encoder;
// refuse a configuration where they disagree rather than simulate a different vehicle
// from the one the firmware's K_w assumes.
const PlantConfig& checked(const PlantConfig& c) {
  const auto& k = c.vehicle.kinematics;
  auto close = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); };
  if (!close(c.motor.gear_ratio, k.gear_ratio))
    throw std::invalid_argument(fmt::format("PlantConfig: motor.gear_ratio {} differs from vehicle.kinematics.gear_ratio {}",
                                            c.motor.gear_ratio, k.gear_ratio));
  if (!close(c.encoder.counts_per_rad, k.encoder_pulses_per_rad))
    throw std::invalid_argument(fmt::format(
        "PlantConfig: encoder.counts_per_rad {} differs from vehicle.kinematics.encoder_pulses_per_rad {}",
        c.encoder.counts_per_rad, k.encoder_pulses_per_rad));
  if (!(k.wheel_radius_m > 0) || !(c.vehicle.chassis.mass_kg > 0) || !(c.battery.capacity_ah > 0))
    throw std::invalid_argument("PlantConfig: wheel radius, chassis mass and battery capacity must be positive");
  const StepParams& st = c.vehicle.steps;
  if (st.force_step_ns <= 0 || st.chassis_step_ns < st.force_step_ns || st.chassis_step_ns % st.force_step_ns != 0)
    throw std::invalid_argument(fmt::format(
        "PlantConfig: vehicle.steps.chassis_step_ns {} must be a positive multiple of force_step_ns {}",
        st.chassis_step_ns, st.force_step_ns));
  return c;
}

}  // namespace

Plant::Plant(const WorldDescription& world, const PlantConfig& config, std::mt19937_64& rng)
    : config_(checked(config)),
      rng_(&rng),
      world_(std::make_unique<World>(world, config.vehicle, rng)),
      laser_(std::make_unique<LmsScanner>(config.laser)),
      battery_(config.battery_initial) {
  laser_noise_key_ = (*rng_)();  // once, after the world's bumps
  laser_measured_ = laser_->latest();
  for (auto& w : world_->wheels()) w.extra_inertia_kg_m2 = reflected_rotor_inertia_kg_m2(config_.motor);
  motion_.position_m = world_->position_m();
  motion_.rotation = world_->rotation();
  battery_current_a_ = config_.electronics_current_a;
}

Plant::~Plant() = default;

void Plant::set_motor_voltage(int wheel, double volts) {
  check_wheel(wheel);
  voltage_cmd_[wheel] = volts;
}
void Plant::set_wheel_mode(int wheel, WheelMode mode) {
  check_wheel(wheel);
  world_->wheels()[wheel].target_mode = mode;
}
void Plant::set_motor_powered(int wheel, bool powered) {
  check_wheel(wheel);
  powered_[wheel] = powered;
}

void Plant::step(double dt_s) {
  if (!(dt_s > 0)) throw std::invalid_argument("Plant::step needs dt_s > 0");
  step_ns(std::llround(dt_s * 1e9));
}

void Plant::step_ns(std::int64_t dt_ns) {
  if (dt_ns <= 0) throw std::invalid_argument("Plant::step_ns needs dt_ns > 0");
  // Sub-steps of equal length, none longer than the force step.
  const std::int64_t max_ns = config_.vehicle.steps.force_step_ns;
  const std::int64_t count = (dt_ns + max_ns - 1) / max_ns;
  std::int64_t done = 0;
  for (std::int64_t k = 1; k <= count; ++k) {
    const std::int64_t until = dt_ns * k / count;
    substep(until - done);
    done = until;
  }
}

void Plant::substep(std::int64_t dt_ns) {
  const double dt_s = static_cast<double>(dt_ns) * 1e-9;
  auto& wheels = world_->wheels();
  const double n_gear = config_.motor.gear_ratio;

  // Motors: the H-bridge can apply at most the battery's terminal voltage.
  const double v_bus = std::max(0.0, battery_terminal_voltage_v());
  if (dt_s != motor_decay_dt_s_) {  // anew only when dt changes: a run's sub-steps are all 1 ms
    motor_decay_ = motor_current_decay(config_.motor, dt_s);
    motor_decay_dt_s_ = dt_s;
  }
  const double decay = motor_decay_;
  double power_w = 0.0;
  for (int n = 0; n < kWheelCount; ++n) {
    voltage_applied_[n] = powered_[n] ? std::clamp(voltage_cmd_[n], -v_bus, v_bus) : 0.0;
    const double shaft = n_gear * wheels[n].rate_rad_s;
    motors_[n] = step_motor_with_decay(config_.motor, motors_[n], voltage_applied_[n], shaft, powered_[n], decay);
    wheels[n].drive_torque_nm = motor_wheel_torque_nm(config_.motor, motors_[n], wheels[n].rate_rad_s);
    power_w += voltage_applied_[n] * motors_[n].current_a;
  }

  const Eigen::Vector3d v0 = world_->linear_velocity_m_s();
  const Eigen::Vector3d w0 = world_->angular_velocity_rad_s();
  world_->step(dt_ns);

  for (int n = 0; n < kWheelCount; ++n)
    encoders_[n] = step_encoder(encoders_[n], n_gear * wheels[n].rate_rad_s, dt_s);

  // Battery: motor drivers draw P / V_bus (ideal switching), plus the electronics.
  battery_current_a_ = config_.electronics_current_a + (v_bus > 1.0 ? power_w / v_bus : 0.0);
  battery_ = step_battery(config_.battery, battery_, battery_current_a_, dt_s);

  motion_.position_m = world_->position_m();
  motion_.rotation = world_->rotation();
  motion_.velocity_m_s = world_->linear_velocity_m_s();
  motion_.omega_rad_s = world_->angular_velocity_rad_s();
  motion_.accel_m_s2 = (motion_.velocity_m_s - v0) / dt_s;
  motion_.alpha_rad_s2 = (motion_.omega_rad_s - w0) / dt_s;

  // Laser beams due in this step: their pose is the step's end; they are measured when
  // the scan is read (laser_scan).
  const std::int64_t t0 = time_ns_;
  time_ns_ += dt_ns;
  laser_->record(t0, time_ns_, motion_.position_m + motion_.rotation * config_.laser.position_body_m,
                 motion_.rotation);
}

std::int64_t Plant::encoder_counts(int wheel) const {
  check_wheel(wheel);
  return hil::plant::encoder_counts(config_.encoder, encoders_[wheel]);
}
double Plant::motor_current_a(int wheel) const {
  check_wheel(wheel);
  return motors_[wheel].current_a;
}
double Plant::motor_voltage_v(int wheel) const {
  check_wheel(wheel);
  return voltage_applied_[wheel];
}
double Plant::wheel_rate_rad_s(int wheel) const {
  check_wheel(wheel);
  return world_->wheels()[wheel].rate_rad_s;
}
WheelMode Plant::wheel_mode(int wheel) const {
  check_wheel(wheel);
  return world_->wheels()[wheel].mode_position < 0.5 ? WheelMode::kMecanum : WheelMode::kNormal;
}
bool Plant::wheel_switching(int wheel) const {
  check_wheel(wheel);
  const double p = world_->wheels()[wheel].mode_position;
  return p > 0.0 && p < 1.0;
}

ImuSample Plant::imu_sample() { return imu_measure(config_.imu, motion_, *rng_); }
ImuSample Plant::imu_truth_sample() const { return imu_truth(config_.imu, motion_); }
const LaserScan& Plant::laser_scan() const {
  const LaserScan& mirror = laser_->latest();
  if (laser_measured_.scan_count == mirror.scan_count) return laser_measured_;
  laser_measured_.scan_count = mirror.scan_count;
  laser_measured_.completed_ns = mirror.completed_ns;
  // Rays reach a little past the range so that noise around it still sees the target.
  const double reach = laser_->max_range_m() + std::max(0.01, 4 * config_.laser.noise_m);
  const double noise_m = config_.laser.noise_m;
  const int stride = laser_->interleave();
  int pair = -1;  // the beam pair whose two normals are in `noise`
  std::array<double, 2> noise{};
  for (const LaserBeamPose& p : laser_->latest_poses()) {
    // The obstacles within reach of this pose, each with the wedge it fills.
    world_->begin_fan(p.origin_m, reach);
    for (int beam = p.first_beam; beam <= p.last_beam; beam += stride) {
      double d = world_->fan_distance_m(p.rotation * laser_->beam_direction(beam));
      if (d >= 0 && noise_m > 0) {
        if (beam >> 1 != pair) {
          pair = beam >> 1;
          noise = laser_beam_noise_pair(laser_noise_key_, mirror.scan_count, pair);
        }
        d = std::max(0.0, d + noise_m * noise[static_cast<std::size_t>(beam & 1)]);
      }
      laser_measured_.values[static_cast<std::size_t>(beam)] = laser_->encode(d);
    }
  }
  return laser_measured_;
}

UltrasonicReading Plant::ultrasonic_range() {
  return ultrasonic_measure(
      config_.ultrasonic, motion_,
      // The smooth floor reflects sound at grazing incidence away from the sensor: no
      // floor echo, only obstacles.
      [this](const Eigen::Vector3d& f, const Eigen::Vector3d& t) {
        return world_->ray_distance_m(f, t, false);
      },
      *rng_);
}

RfWireReading Plant::rf_wire() {
  return rf_wire_measure(config_.rf_wire, world_->description().guide_wire, motion_, *rng_);
}

double Plant::battery_no_load_voltage_v() const {
  return no_load_voltage_v(config_.battery, battery_.soc);
}
double Plant::battery_terminal_voltage_v() const {
  return terminal_voltage_v(config_.battery, battery_, battery_current_a_);
}

Pose2 Plant::pose() const {
  return Pose2{motion_.position_m.x(), motion_.position_m.y(), world_->yaw_rad()};
}

Twist Plant::body_twist() const {
  const Eigen::Vector3d v = motion_.rotation.transpose() * motion_.velocity_m_s;
  const Eigen::Vector3d w = motion_.rotation.transpose() * motion_.omega_rad_s;
  return Twist(v.x(), v.y(), w.z());
}

bool Plant::collision() const { return world_->chassis_collision(); }

}  // namespace hil::plant
