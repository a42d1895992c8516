#pragma once
// The plant as the bench sees it: the Bullet world of the AGV with its motors, encoders,
// battery and sensors, advanced in fixed steps of simulated time. Deterministic: the same
// world, configuration, inputs and generator seed give the same outputs.
//
// Inputs: motor voltages, wheel-set modes, failures. Outputs: encoder counts, motor
// currents, IMU samples, LMS291 scans (telegram distance values), ultrasonic range,
// RF guide-wire reading, battery (no-load voltage, SoC), pose and collision flag.
//
// Usage:
//   std::mt19937_64 rng(seed);                       // the run's one generator
//   Plant plant(load_world("fixtures/worlds/warehouse.yaml"), PlantConfig{}, rng);
//   plant.set_motor_voltage(kFrontLeft, 6.0);  ...  plant.step(1e-3);
//   plant.encoder_counts(kFrontLeft); plant.laser_scan().values; plant.pose();

#include <array>
#include <cstdint>
#include <memory>
#include <random>

#include "plant/battery.hpp"
#include "plant/kinematics.hpp"
#include "plant/motor.hpp"
#include "plant/sensors.hpp"
#include "plant/world.hpp"
#include "plant/world_file.hpp"

namespace hil::plant {

struct PlantConfig {
  VehicleParams vehicle;
  DcMotorParams motor;    // same for the four wheels; gear_ratio should equal vehicle.kinematics.gear_ratio
  EncoderParams encoder;  // counts_per_rad should equal vehicle.kinematics.encoder_pulses_per_rad
  BatteryParams battery;
  BatteryState battery_initial;
  double electronics_current_a = 1.5;  // eight nodes, laser scanner, sensors
  ImuParams imu;
  LaserConfig laser;
  UltrasonicParams ultrasonic;
  RfWireParams rf_wire;
};

class Plant {
 public:
  /// `rng` is the run's seeded generator; it must outlive the plant.
  Plant(const WorldDescription& world, const PlantConfig& config, std::mt19937_64& rng);
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  // ---- inputs ----
  /// Voltage across motor `wheel`'s armature; limited to the battery's terminal voltage.
  void set_motor_voltage(int wheel, double volts);
  /// Starts the pneumatic switch to the Mecanum or the normal wheel of set `wheel`.
  void set_wheel_mode(int wheel, WheelMode mode);
  /// Failure: an unpowered motor carries no current and its wheel turns freely.
  void set_motor_powered(int wheel, bool powered);

  /// Advances by dt_s (e.g. 1e-3): motors, wheels and chassis, encoders, battery, and
  /// the pose of every laser beam whose mirror angle comes up inside the step (measured
  /// when its scan is read, laser_scan); in equal sub-steps of
  /// at most config.vehicle.steps.force_step_ns, Bullet's chassis step every
  /// chassis_step_ns (docs/plant.md, "Two rates").
  void step(double dt_s);
  /// The same in the bench's int64 nanoseconds (dt_ns > 0).
  void step_ns(std::int64_t dt_ns);
  std::int64_t time_ns() const { return time_ns_; }

  // ---- outputs ----
  std::int64_t encoder_counts(int wheel) const;
  double motor_current_a(int wheel) const;
  double motor_voltage_v(int wheel) const;          // as applied after the battery limit
  double wheel_rate_rad_s(int wheel) const;         // truth, for tests and plots
  WheelMode wheel_mode(int wheel) const;            // set carrying the vehicle now
  bool wheel_switching(int wheel) const;            // pneumatic cylinder still moving
  ImuSample imu_sample();                           // draws noise from the generator
  ImuSample imu_truth_sample() const;
  /// The latest complete scan, its beams measured now (once per scan) from the poses
  /// they fired at, with noise keyed by (run, scan, beam): reading it, or not, changes
  /// nothing else, and a scan reads the same whenever it is read (docs/plant.md, "Sensors").
  const LaserScan& laser_scan() const;
  const LmsScanner& laser() const { return *laser_; }
  UltrasonicReading ultrasonic_range();
  RfWireReading rf_wire();
  double battery_no_load_voltage_v() const;         // what node 7 measures
  double battery_terminal_voltage_v() const;
  double battery_current_a() const { return battery_current_a_; }
  double battery_soc() const { return battery_.soc; }
  const BatteryState& battery() const { return battery_; }
  Pose2 pose() const;
  Twist body_twist() const;                         // truth: (vx, vy, omega) in the body frame
  const BodyMotion& motion() const { return motion_; }
  /// The chassis touched an obstacle in the last step.
  bool collision() const;

  const World& world() const { return *world_; }
  const PlantConfig& config() const { return config_; }

 private:
  void substep(std::int64_t dt_ns);

  PlantConfig config_;
  std::mt19937_64* rng_;
  std::unique_ptr<World> world_;
  std::unique_ptr<LmsScanner> laser_;
  std::uint64_t laser_noise_key_ = 0;  // drawn once from the run's generator
  mutable LaserScan laser_measured_;   // laser_->latest() with its beams measured
  std::array<double, kWheelCount> voltage_cmd_{};
  std::array<double, kWheelCount> voltage_applied_{};
  std::array<bool, kWheelCount> powered_{true, true, true, true};
  std::array<DcMotorState, kWheelCount> motors_{};
  double motor_decay_dt_s_ = -1;  // motor_decay_ is motor_current_decay over this dt
  double motor_decay_ = 0;
  std::array<EncoderState, kWheelCount> encoders_{};
  BatteryState battery_;
  double battery_current_a_ = 0.0;
  BodyMotion motion_;
  std::int64_t time_ns_ = 0;
};

}  // namespace hil::plant
