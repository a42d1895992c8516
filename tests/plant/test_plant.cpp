// The plant against the paper's kinematics (issue 4, item 6): where the paper's
// assumptions hold (constant wheel speeds, no slip, high friction) the Bullet vehicle
// moves as the inverse kinematics says; where they do not (slip), it departs.
#include "plant/plant.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "plant_helpers.hpp"

// Every allocation of this test program is counted (Plant.StepsAndLaserReadsAllocateNothing).
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
// Not inlined: the compiler would then see malloc's pointer reach operator delete.
[[gnu::noinline]] void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace hil::plant {
namespace {

using testing::open_floor;
using testing::SpeedLoop;

constexpr double kDt = 1e-3;
constexpr WheelMask bit(int n) { return static_cast<WheelMask>(1U << n); }

// Twist norm with rotation scaled by L = l + w (0.55 m), so that all parts are m/s.
double twist_norm(const Twist& t) { return std::hypot(t.x(), t.y(), 0.55 * t.z()); }

struct Measured {
  Twist mean = Twist::Zero();
};

// Holds the wheels at `target` rates with the speed loop (failed wheels unpowered),
// settles for settle_s, then averages the true body twist over measure_s.
Measured drive(Plant& plant, const WheelVector& target, WheelMask failed, double settle_s,
               double measure_s) {
  for (int n = 0; n < kWheelCount; ++n) plant.set_motor_powered(n, ((failed >> n) & 1U) == 0);
  SpeedLoop loop;
  const int settle = static_cast<int>(settle_s / kDt);
  const int measure = static_cast<int>(measure_s / kDt);
  Measured m;
  for (int k = 0; k < settle + measure; ++k) {
    loop.apply(plant, target, kDt, failed);
    plant.step(kDt);
    if (k >= settle) m.mean += plant.body_twist();
  }
  m.mean /= measure;
  return m;
}

double relative_error(const Twist& measured, const Twist& desired) {
  return twist_norm(measured - desired) / twist_norm(desired);
}

TEST(Plant, SameVoltageOnAllWheelsDrivesStraightAtROmega) {
  std::mt19937_64 rng(11);
  Plant plant(open_floor(0.9), PlantConfig{}, rng);
  for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, 6.0);
  for (int k = 0; k < 2000; ++k) plant.step(kDt);  // settle 2 s
  const Pose2 p0 = plant.pose();
  std::array<std::int64_t, kWheelCount> c0{};
  for (int n = 0; n < kWheelCount; ++n) c0[n] = plant.encoder_counts(n);
  for (int k = 0; k < 1000; ++k) plant.step(kDt);  // measure 1 s
  const Pose2 p1 = plant.pose();
  // Wheel rate from encoder counts: counts / (h N) per second.
  const double h = plant.config().encoder.counts_per_rad;
  const double gear = plant.config().motor.gear_ratio;
  double omega = 0;
  for (int n = 0; n < kWheelCount; ++n) omega += static_cast<double>(plant.encoder_counts(n) - c0[n]) / (h * gear) / 4;
  const double r_omega = plant.config().vehicle.kinematics.wheel_radius_m * omega;
  const double v = std::hypot(p1.x_m - p0.x_m, p1.y_m - p0.y_m);
  const double err = std::abs(v - r_omega) / r_omega;
  std::printf("straight: v %.5f m/s, r*omega %.5f m/s, error %.3f %%, lateral drift %.2e m, yaw %.2e rad\n",
              v, r_omega, 100 * err, p1.y_m - p0.y_m, p1.yaw_rad - p0.yaw_rad);
  RecordProperty("error_percent", std::to_string(100 * err));
  EXPECT_GT(r_omega, 0.3);  // 6 V on 1.2 V s/rad at the wheel: about 5 rad/s, 0.5 m/s
  EXPECT_LT(err, 0.02);
  EXPECT_LT(std::abs(p1.y_m - p0.y_m), 0.01 * v);  // straight: drift < 1 % of the distance
  EXPECT_LT(std::abs(p1.yaw_rad - p0.yaw_rad), 0.01);
}

struct KinematicCase {
  const char* name;
  Twist desired;
};

class PlantMatchesInverseKinematics : public ::testing::TestWithParam<KinematicCase> {};

TEST_P(PlantMatchesInverseKinematics, OnHighFrictionFloor) {
  const KinematicCase c = GetParam();
  std::mt19937_64 rng(12);
  Plant plant(open_floor(0.9), PlantConfig{}, rng);
  const MecanumKinematics k(plant.config().vehicle.kinematics);
  const Measured m = drive(plant, k.inverse(c.desired), 0, 1.5, 1.0);
  const double err = relative_error(m.mean, c.desired);
  std::printf("%s: desired (%.3f, %.3f, %.3f) measured (%.4f, %.4f, %.4f) error %.3f %%\n", c.name,
              c.desired.x(), c.desired.y(), c.desired.z(), m.mean.x(), m.mean.y(), m.mean.z(), 100 * err);
  RecordProperty("error_percent", std::to_string(100 * err));
  EXPECT_LT(err, 0.05);
}

INSTANTIATE_TEST_SUITE_P(Motions, PlantMatchesInverseKinematics,
                         ::testing::Values(KinematicCase{"strafe", {0.0, 0.4, 0.0}},
                                           KinematicCase{"diagonal", {0.3, 0.3, 0.0}},
                                           KinematicCase{"rotation", {0.0, 0.0, 0.8}}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

// The paper's two-wheel cases in the Bullet vehicle: the failed motors are unpowered,
// the remaining ones are held at the degraded inverse's rates. A kept motion must come
// out within 10 %; a lost one must come out more than 30 % wrong (in practice the
// vehicle turns instead, see docs/plant.md).
struct FailureCase {
  const char* name;
  WheelMask failed;
  std::vector<Motion> kept;
  std::vector<Motion> lost;
};

class PlantTwoWheelFailure : public ::testing::TestWithParam<FailureCase> {};

TEST_P(PlantTwoWheelFailure, KeepsAndLosesTheMotionsThePaperSays) {
  const FailureCase c = GetParam();
  const double speed = 0.3;  // m/s, or m/s at L for rotation
  auto run = [&](Motion motion) {
    std::mt19937_64 rng(13);
    Plant plant(open_floor(0.9), PlantConfig{}, rng);
    const MecanumKinematics k(plant.config().vehicle.kinematics);
    Twist desired = motion_direction(motion) * speed;
    if (motion == Motion::kRotation) desired.z() = speed / 0.55;
    const DegradedCommand cmd = k.degraded_inverse(desired, c.failed);
    const Measured m = drive(plant, cmd.wheel_rate_rad_s, c.failed, 1.0, 1.0);
    const double err = relative_error(m.mean, desired);
    std::printf("%s, %s: measured (%.4f, %.4f, %.4f) error %.1f %%\n", c.name,
                motion_name(motion).c_str(), m.mean.x(), m.mean.y(), m.mean.z(), 100 * err);
    return err;
  };
  const MecanumKinematics k{KinematicsParams{}};
  for (Motion m : c.kept) {
    EXPECT_TRUE(k.capability(c.failed).can(m));
    EXPECT_LT(run(m), 0.10) << motion_name(m);
  }
  for (Motion m : c.lost) {
    EXPECT_FALSE(k.capability(c.failed).can(m));
    EXPECT_GT(run(m), 0.30) << motion_name(m);
  }
}

INSTANTIATE_TEST_SUITE_P(
    PaperCases, PlantTwoWheelFailure,
    ::testing::Values(
        // (i) wheels 2, 4 failed: loses the diagonals; lateral remains.
        FailureCase{"same_side", static_cast<WheelMask>(bit(kFrontRight) | bit(kRearRight)),
                    {Motion::kLateral},
                    {Motion::kDiagonalFrontLeft, Motion::kDiagonalFrontRight}},
        // wheels 2, 3 failed: loses lateral; one diagonal and rotation remain.
        FailureCase{"diagonal", static_cast<WheelMask>(bit(kFrontRight) | bit(kRearLeft)),
                    {Motion::kDiagonalFrontRight, Motion::kRotation},
                    {Motion::kLateral}},
        // (ii) wheels 3, 4 failed: loses lateral; forward remains.
        FailureCase{"front_pair", static_cast<WheelMask>(bit(kRearLeft) | bit(kRearRight)),
                    {Motion::kForward},
                    {Motion::kLateral}}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

// Figure 8's strategy "moves forwards using wheel nodes 1 and 3" (2 and 4 failed): in the
// rigid body the left pair pushing forward also yaws the vehicle clockwise. Twist along
// M^-1 J_S^T f: with f = (1, 1) on rows FL (1,-1,-L), RL (1,1,-L): force (2, 0), torque
// -2L, so omega < 0 while vy stays ~0.
TEST(Plant, SameSidePairForwardAlsoTurnsClockwise) {
  std::mt19937_64 rng(21);
  Plant plant(open_floor(0.9), PlantConfig{}, rng);
  const Measured m = drive(plant, WheelVector(3, 0, 3, 0),
                           static_cast<WheelMask>(bit(kFrontRight) | bit(kRearRight)), 1.0, 0.5);
  std::printf("wheels 1+3 forward: (%.4f, %.4f, %.4f)\n", m.mean.x(), m.mean.y(), m.mean.z());
  EXPECT_GT(m.mean.x(), 0.05);
  EXPECT_LT(m.mean.z(), -0.1);
  EXPECT_LT(std::abs(m.mean.y()), 0.2 * m.mean.x());
}

// Slip: encoder-derived speed r * mean(wheel rate) against the speed integrated from
// the IMU's forward specific force, under a voltage ramp 0 -> 24 V over 2 s (wheel
// acceleration about 1 m/s^2 at the rim). On oil (mu 0.05) traction saturates at
// mu g = 0.49 m/s^2, so after 2 s the wheels run about 1 m/s ahead of the body; on
// concrete (mu 0.8) they stay together. Threshold: 0.3 m/s.
double max_encoder_imu_divergence(double mu, bool print) {
  std::mt19937_64 rng(14);
  Plant plant(open_floor(mu), PlantConfig{}, rng);
  const double r = plant.config().vehicle.kinematics.wheel_radius_m;
  const double h = plant.config().encoder.counts_per_rad;
  const double gear = plant.config().motor.gear_ratio;
  for (int k = 0; k < 200; ++k) plant.step(kDt);  // settle on the springs
  double rest_x = 0.0;  // bias estimate: mean of 200 samples at rest, as node 5 would
  for (int k = 0; k < 200; ++k) {
    plant.step(kDt);
    rest_x += plant.imu_sample().specific_force_m_s2.x() / 200;
  }
  double v_imu = 0.0;
  double worst = 0.0;
  std::array<std::int64_t, kWheelCount> prev{};
  for (int n = 0; n < kWheelCount; ++n) prev[n] = plant.encoder_counts(n);
  const int steps = 2000;
  const int window = 10;  // encoder speed over 10 ms
  for (int k = 1; k <= steps; ++k) {
    for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, 24.0 * k / steps);
    plant.step(kDt);
    v_imu += (plant.imu_sample().specific_force_m_s2.x() - rest_x) * kDt;
    if (k % window == 0) {
      double v_enc = 0.0;
      for (int n = 0; n < kWheelCount; ++n) {
        v_enc += r * static_cast<double>(plant.encoder_counts(n) - prev[n]) / (h * gear) / (window * kDt) / 4;
        prev[n] = plant.encoder_counts(n);
      }
      worst = std::max(worst, std::abs(v_enc - v_imu));
    }
  }
  if (print)
    std::printf("mu %.2f: final body speed %.3f m/s, IMU %.3f m/s, max |encoder - IMU| %.3f m/s\n",
                mu, plant.body_twist().x(), v_imu, worst);
  return worst;
}

TEST(Plant, EncoderAndImuDivergeOnOilNotOnConcrete) {
  EXPECT_GT(max_encoder_imu_divergence(0.05, true), 0.3);
  EXPECT_LT(max_encoder_imu_divergence(0.8, true), 0.3 / 3);
}

TEST(Plant, LowFrictionPatchOfTheWorldFileMakesTheWheelsSlip) {
  // A patch of mu 0.05 under the start: the same drive that grips on the open floor spins.
  const std::string patch =
      "patches:\n  - {name: oil, min_m: [15, 15], max_m: [25, 25], friction: 0.05}\n";
  std::mt19937_64 rng(15);
  Plant plant(open_floor(0.8, patch), PlantConfig{}, rng);
  for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, 24.0);
  for (int k = 0; k < 500; ++k) plant.step(kDt);
  EXPECT_DOUBLE_EQ(plant.world().wheels()[0].friction, 0.05);
  const double rim = plant.config().vehicle.kinematics.wheel_radius_m * plant.wheel_rate_rad_s(0);
  // mu g t = 0.49 * 0.5 s = 0.245 m/s at most for the body; the rim is far ahead.
  EXPECT_LT(plant.body_twist().x(), 0.05 * 9.81 * 0.5 * 1.05);
  EXPECT_GT(rim, 2 * plant.body_twist().x());
}

TEST(Plant, LongDriveLowersSocAsTheIntegratedCurrentSays) {
  std::mt19937_64 rng(16);
  PlantConfig config;
  config.battery.capacity_ah = 1.0;  // small battery so that 20 s shows
  Plant plant(open_floor(0.9), config, rng);
  const MecanumKinematics k(config.vehicle.kinematics);
  SpeedLoop loop;
  const double soc0 = plant.battery_soc();
  const double v0 = plant.battery_no_load_voltage_v();
  double charge_c = 0.0;
  double worst_current_mismatch = 0.0;
  for (int i = 0; i < 20000; ++i) {
    loop.apply(plant, k.inverse({0.6, 0.2, 0.1}), kDt);
    // Battery current expected in this step from the motors as they are now:
    // electronics + sum V_n i_n / V_bus (ideal H-bridges), V_bus = terminal voltage.
    const double v_bus = plant.battery_terminal_voltage_v();
    plant.step(kDt);
    double expected = config.electronics_current_a;
    for (int n = 0; n < kWheelCount; ++n) expected += plant.motor_voltage_v(n) * plant.motor_current_a(n) / v_bus;
    worst_current_mismatch = std::max(worst_current_mismatch, std::abs(expected - plant.battery_current_a()));
    charge_c += plant.battery_current_a() * kDt;
  }
  const double drop = soc0 - plant.battery_soc();
  std::printf("20 s drive: %.1f C drawn, SoC %.5f -> %.5f, no-load %.3f -> %.3f V\n", charge_c,
              soc0, plant.battery_soc(), v0, plant.battery_no_load_voltage_v());
  EXPECT_GT(charge_c, 20 * config.electronics_current_a);  // motors draw on top
  EXPECT_NEAR(drop, charge_c / 3600.0, 1e-9);  // 1 Ah = 3600 C
  EXPECT_LT(worst_current_mismatch, 1e-9);
  EXPECT_LT(plant.battery_no_load_voltage_v(), v0);
  EXPECT_LT(plant.battery_terminal_voltage_v(), plant.battery_no_load_voltage_v());  // sag
}

TEST(Plant, LaserRangesToAWallAreExactToTheUnit) {
  // Vehicle at (20, 20) facing +x; the laser sits 0.42 m ahead of the centre, so its
  // origin is at x = 20.42. A wall whose face is at x = 23.42 is 3.000 m ahead.
  // Beam at bearing b hits it at 3 / cos(b): 30 deg -> 3.46410 m, 45 deg -> 4.24264 m.
  const std::string wall =
      "obstacles:\n  - {name: wall, kind: wall, center_m: [23.52, 20], size_m: [0.2, 30, 2.5]}\n";
  for (LmsRange range : {LmsRange::k8mMillimetre, LmsRange::k80mCentimetre}) {
    std::mt19937_64 rng(17);
    PlantConfig config;
    config.laser.noise_m = 0.0;
    config.laser.range = range;
    Plant plant(open_floor(0.9, wall), config, rng);
    for (int k = 0; k < 30; ++k) plant.step(kDt);  // two mirror turns
    const LaserScan& scan = plant.laser_scan();
    ASSERT_GE(scan.scan_count, 1U);
    ASSERT_EQ(scan.values.size(), 181U);
    const bool mm = range == LmsRange::k8mMillimetre;
    EXPECT_EQ(scan.values[90], mm ? 3000 : 300);        // straight ahead
    EXPECT_EQ(scan.values[120], mm ? 3464 : 346);       // 30 deg left
    EXPECT_EQ(scan.values[60], mm ? 3464 : 346);        // 30 deg right
    EXPECT_EQ(scan.values[135], mm ? 4243 : 424);       // 45 deg left
    // Beam 0 points to the right (-y): no obstacle within 8 m, so overflow in 8 m mode;
    // the 80 m mode reaches nothing either (open floor).
    EXPECT_EQ(scan.values[0], kLmsOverflow);
  }
}

TEST(Plant, CollisionFlagWhenDrivingIntoABox) {
  const std::string box =
      "obstacles:\n  - {name: box, kind: box, center_m: [21.5, 20], size_m: [0.6, 1.0, 0.8]}\n";
  std::mt19937_64 rng(18);
  Plant plant(open_floor(0.9, box), PlantConfig{}, rng);
  bool hit = false;
  int hit_step = -1;
  for (int k = 0; k < 3000 && !hit; ++k) {
    for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, 6.0);
    plant.step(kDt);
    hit = plant.collision();
    if (hit) hit_step = k;
  }
  ASSERT_TRUE(hit);
  // Chassis front (x + 0.40) meets the box face at 21.2: the centre has moved ~0.8 m.
  EXPECT_NEAR(plant.pose().x_m, 20.8, 0.05) << hit_step;
}

TEST(Plant, PneumaticSwitchTakesItsTimeAndNormalWheelsCannotStrafe) {
  std::mt19937_64 rng(19);
  Plant plant(open_floor(0.9), PlantConfig{}, rng);
  for (int n = 0; n < kWheelCount; ++n) plant.set_wheel_mode(n, WheelMode::kNormal);
  // 0.4 s switch: still Mecanum after 0.1 s, normal after 0.45 s.
  for (int k = 0; k < 100; ++k) plant.step(kDt);
  EXPECT_EQ(plant.wheel_mode(0), WheelMode::kMecanum);
  EXPECT_TRUE(plant.wheel_switching(0));
  for (int k = 0; k < 350; ++k) plant.step(kDt);
  EXPECT_EQ(plant.wheel_mode(0), WheelMode::kNormal);
  EXPECT_FALSE(plant.wheel_switching(0));
  // The strafe wheel pattern on normal wheels: the sides' wheels fight, the body hardly
  // moves sideways.
  const MecanumKinematics k(plant.config().vehicle.kinematics);
  const Measured m = drive(plant, k.inverse({0.0, 0.4, 0.0}), 0, 1.0, 0.5);
  EXPECT_LT(std::abs(m.mean.y()), 0.04);
  // Forward still works: r omega within 2 %.
  const Measured f = drive(plant, k.inverse({0.5, 0.0, 0.0}), 0, 1.0, 0.5);
  EXPECT_NEAR(f.mean.x(), 0.5, 0.01);
}

TEST(Plant, WarehouseSensorsSeeTheScene) {
  WorldDescription w = load_world(AGV_FIXTURES_DIR "/worlds/warehouse.yaml");
  std::mt19937_64 rng(20);
  {
    // Start (2, 2) facing +x, on the wire from (2, 2) to (10, 2). The laser origin is at
    // (2.42, 2): beam 0 looks at -y and meets the south wall's face y = 0 at 2.000 m.
    PlantConfig config;
    config.laser.noise_m = 0.0;
    Plant plant(w, config, rng);
    for (int k = 0; k < 20; ++k) plant.step(kDt);
    const RfWireReading rf = plant.rf_wire();
    EXPECT_TRUE(rf.detected);
    EXPECT_LT(std::abs(rf.lateral_offset_m), 0.01);
    EXPECT_EQ(plant.laser_scan().values[0], 2000);
    // Left (+y): rack A's face y = 11.5 is 9.5 m away, beyond the 8 m range.
    EXPECT_EQ(plant.laser_scan().values[180], kLmsOverflow);
    // Ahead: nothing within the sonar's 4 m.
    EXPECT_FALSE(plant.ultrasonic_range().echo);
  }
  {
    // Facing -y: the sonar (0.41 m ahead of the centre) is 1.59 m from the south wall.
    w.start = Pose2{5.0, 2.0, -M_PI / 2};
    Plant plant(w, PlantConfig{}, rng);
    for (int k = 0; k < 20; ++k) plant.step(kDt);
    const UltrasonicReading u = plant.ultrasonic_range();
    EXPECT_TRUE(u.echo);
    EXPECT_NEAR(u.range_m, 1.59, 0.02);  // 4 sigma of the 5 mm noise
    // Across the wire (it runs along x here, the vehicle faces -y): no pickup.
    EXPECT_FALSE(plant.rf_wire().detected);
  }
}

TEST(Plant, RefusesInconsistentGearOrEncoder) {
  std::mt19937_64 rng(22);
  PlantConfig gear;
  gear.motor.gear_ratio = 30.0;  // kinematics says 20
  EXPECT_THROW(Plant(open_floor(0.9), gear, rng), std::invalid_argument);
  PlantConfig enc;
  enc.encoder.counts_per_rad = 100.0;
  EXPECT_THROW(Plant(open_floor(0.9), enc, rng), std::invalid_argument);
  EXPECT_THROW(Plant(open_floor(0.9), PlantConfig{}, rng).step(0.0), std::invalid_argument);
}

TEST(Plant, SameSeedSameRun) {
  // Same world, inputs and seed: identical pose, IMU and laser values; another seed
  // changes the noise.
  const WorldDescription w = load_world(AGV_FIXTURES_DIR "/worlds/warehouse.yaml");
  auto run = [&](std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    Plant plant(w, PlantConfig{}, rng);
    double acc = 0;
    for (int k = 0; k < 300; ++k) {
      for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, 3.0 + n);
      plant.step(kDt);
      acc += plant.imu_sample().specific_force_m_s2.x();
    }
    return std::make_tuple(plant.pose().x_m, plant.pose().yaw_rad, acc, plant.laser_scan().values);
  };
  EXPECT_EQ(run(5), run(5));
  EXPECT_NE(std::get<2>(run(5)), std::get<2>(run(6)));
  EXPECT_NE(std::get<3>(run(5)), std::get<3>(run(6)));
}

// The drive of the laser tests: a slow curve with a wheel pattern changing every 0.25 s
// (the chassis pitches and rolls on its springs), in the warehouse near rack A.
WheelVector laser_drive_voltages(int step) {
  WheelVector v;
  const int leg = step / 250;
  for (int n = 0; n < kWheelCount; ++n) v[n] = 4.0 + 1.5 * ((leg + n) % 3) - (n % 2 == leg % 2 ? 1.0 : 0.0);
  return v;
}

WorldDescription laser_world() {
  WorldDescription w = load_world(AGV_FIXTURES_DIR "/worlds/warehouse.yaml");
  w.start = Pose2{6.0, 9.0, 0.6};  // rack A (y 11.5 to 12.5) ahead and to the left, walls in reach
  return w;
}

// The noise-free laser comparisons' set-up: the plant in laser_world() and a World of the
// same description to cast reference beams through.
struct NoiseFreeLaserRig {
  static PlantConfig noise_free() {
    PlantConfig c;
    c.laser.noise_m = 0.0;
    return c;
  }
  WorldDescription world = laser_world();
  std::mt19937_64 rng{23};
  PlantConfig config = noise_free();
  Plant plant{world, config, rng};
  std::mt19937_64 other{24};  // the reference world's bumps (which no beam sees)
  World scene{world, config.vehicle, other};
};

TEST(Plant, LaserMeasuredWhenReadIsTheScanMeasuredAsItsBeamsFired) {
  // Noise-free, every scan read once (at the step it completes) equals, to the unit, the
  // scan measured beam by beam as the mirror passed each one, from the pose of the step
  // it fired in: LmsScanner::advance stepped beside the plant, each step's beams cast
  // from the plant's pose after that step through a World of the same description (its
  // fan of that pose), as the plant measured them before it deferred the beams.
  NoiseFreeLaserRig rig;
  const WorldDescription& w = rig.world;
  const PlantConfig& config = rig.config;
  Plant& plant = rig.plant;
  World& scene = rig.scene;
  LmsScanner reference(config.laser);
  const double reach = reference.max_range_m() + 0.01;  // the plant's reach without noise
  std::uint64_t compared = 0;
  std::uint64_t last = 0;
  int beams = 0;
  int hits = 0;
  for (int k = 0; k < 3000; ++k) {
    const WheelVector v = laser_drive_voltages(k);
    for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, v[n]);
    const std::int64_t t0 = plant.time_ns();
    plant.step(kDt);
    const BodyMotion& m = plant.motion();
    bool fan = false;
    reference.advance(t0, plant.time_ns(), [&](int beam) {
      if (!fan) scene.begin_fan(m.position_m + m.rotation * config.laser.position_body_m, reach);
      fan = true;
      return scene.fan_distance_m(m.rotation * reference.beam_direction(beam));
    });
    const LaserScan& scan = plant.laser_scan();
    ASSERT_EQ(scan.scan_count, reference.latest().scan_count) << "step " << k;
    if (scan.scan_count == last) continue;
    last = scan.scan_count;
    ASSERT_EQ(scan.completed_ns, reference.latest().completed_ns);
    ASSERT_EQ(scan.values, reference.latest().values) << "scan " << scan.scan_count;
    ++compared;
    for (std::uint16_t value : scan.values) {
      ++beams;
      hits += value == kLmsOverflow ? 0 : 1;
    }
  }
  std::printf("%llu scans, %d beams compared, %d hits\n", static_cast<unsigned long long>(compared), beams, hits);
  EXPECT_GE(compared, 220U);  // 75 a second for 3 s
  EXPECT_GT(hits, beams / 2);  // walls and racks, not only overflow
  EXPECT_GT(plant.pose().y_m - w.start.y_m, 0.3);  // the scans are from poses along a drive
}

TEST(Plant, LaserMeasuredFromTheLatestPoseInsteadWouldDiffer) {
  // The failing side: the same comparison with every beam of a scan cast from the pose
  // of the step it completed in (the scan measured at once when read, not from the
  // poses its beams fired at) differs in most scans while the vehicle moves.
  NoiseFreeLaserRig rig;
  const PlantConfig& config = rig.config;
  Plant& plant = rig.plant;
  World& scene = rig.scene;
  LmsScanner laser(config.laser);
  const double reach = laser.max_range_m() + 0.01;
  int scans = 0;
  int differing = 0;
  std::uint64_t last = 0;
  for (int k = 0; k < 3000; ++k) {
    const WheelVector v = laser_drive_voltages(k);
    for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, v[n]);
    plant.step(kDt);
    const LaserScan& scan = plant.laser_scan();
    if (scan.scan_count == last) continue;
    last = scan.scan_count;
    const BodyMotion& m = plant.motion();
    scene.begin_fan(m.position_m + m.rotation * config.laser.position_body_m, reach);
    std::vector<std::uint16_t> at_once(scan.values.size());
    for (int b = 0; b < laser.beam_count(); ++b)
      at_once[static_cast<std::size_t>(b)] = laser.encode(scene.fan_distance_m(m.rotation * laser.beam_direction(b)));
    ++scans;
    differing += at_once == scan.values ? 0 : 1;
  }
  EXPECT_GT(differing, scans * 3 / 4) << differing << " of " << scans;
}

// One step of the laser tests' drive, with the IMU and the sonar sampled as the bench
// does; returns what the step gave that is not the laser.
struct NonLaserOutputs {
  double x_m, y_m, yaw_rad, imu_x, imu_z, sonar_m;
  std::int64_t counts0;
  bool operator==(const NonLaserOutputs&) const = default;
};
NonLaserOutputs laser_drive_step(Plant& plant, int k) {
  const WheelVector v = laser_drive_voltages(k);
  for (int n = 0; n < kWheelCount; ++n) plant.set_motor_voltage(n, v[n]);
  plant.step(kDt);
  const ImuSample imu = plant.imu_sample();
  const double sonar = k % 50 == 0 ? plant.ultrasonic_range().range_m : 0.0;
  return {plant.pose().x_m, plant.pose().y_m, plant.pose().yaw_rad, imu.specific_force_m_s2.x(),
          imu.specific_force_m_s2.z(), sonar, plant.encoder_counts(0)};
}

TEST(Plant, ReadingTheLaserChangesNothingElseAndAScanReadsTheSameWheneverItIsRead) {
  // Three runs of one seed: one reads the laser at every step, one every 37 ms, one
  // never until the end. The poses, IMU samples (their noise), sonar and encoder counts
  // are the same to the bit, and every scan read in two runs has the same values.
  const WorldDescription w = laser_world();
  auto run = [&](int read_every, std::vector<NonLaserOutputs>& outputs,
                 std::map<std::uint64_t, std::vector<std::uint16_t>>& scans) {
    std::mt19937_64 rng(29);
    Plant plant(w, PlantConfig{}, rng);
    for (int k = 0; k < 2000; ++k) {
      outputs.push_back(laser_drive_step(plant, k));
      if (read_every > 0 && k % read_every == 0) {
        const LaserScan& s = plant.laser_scan();
        scans.emplace(s.scan_count, s.values);
      }
    }
    const LaserScan& s = plant.laser_scan();
    scans.emplace(s.scan_count, s.values);
  };
  std::vector<NonLaserOutputs> every_step, every_37, never;
  std::map<std::uint64_t, std::vector<std::uint16_t>> scans_1, scans_37, scans_end;
  run(1, every_step, scans_1);
  run(37, every_37, scans_37);
  run(0, never, scans_end);
  ASSERT_EQ(every_step.size(), never.size());
  for (std::size_t k = 0; k < never.size(); ++k) {
    ASSERT_EQ(every_step[k], never[k]) << "step " << k;
    ASSERT_EQ(every_37[k], never[k]) << "step " << k;
  }
  EXPECT_GE(scans_1.size(), 149U);  // every scan of 2 s at 75 Hz
  EXPECT_LT(scans_37.size(), scans_1.size());
  int shared = 0;
  for (const auto& [count, values] : scans_37) {
    ASSERT_TRUE(scans_1.count(count)) << count;
    EXPECT_EQ(values, scans_1.at(count)) << "scan " << count;
    ++shared;
  }
  ASSERT_EQ(scans_end.size(), 1U);
  EXPECT_EQ(scans_end.begin()->second, scans_1.at(scans_end.begin()->first));
  EXPECT_GT(shared, 40);
  // The scans are noisy: two successive scans of an almost unchanged scene differ.
  EXPECT_NE(scans_1.rbegin()->second, std::next(scans_1.rbegin())->second);
}

TEST(Plant, TheLaserDrawnFromTheRunsGeneratorWhenReadWouldChangeTheImu) {
  // The failing side of the test above: a laser that drew its noise from the run's
  // generator when read (one normal per beam) moves the IMU's noise by the reads.
  const WorldDescription w = laser_world();
  auto run = [&](bool read) {
    std::mt19937_64 rng(29);
    Plant plant(w, PlantConfig{}, rng);
    std::normal_distribution<double> draw(0.0, 1.0);
    std::vector<NonLaserOutputs> out;
    std::uint64_t last = 0;
    for (int k = 0; k < 500; ++k) {
      out.push_back(laser_drive_step(plant, k));
      if (read && plant.laser_scan().scan_count != last) {
        last = plant.laser_scan().scan_count;
        for (int b = 0; b < plant.laser().beam_count(); ++b) draw(rng);
      }
    }
    return out;
  };
  const std::vector<NonLaserOutputs> read = run(true);
  const std::vector<NonLaserOutputs> unread = run(false);
  int differing = 0;
  for (std::size_t k = 0; k < read.size(); ++k) differing += read[k] == unread[k] ? 0 : 1;
  EXPECT_GT(differing, 400);
}

TEST(Plant, StepsAndLaserReadsAllocateNothing) {
  std::mt19937_64 rng(31);
  Plant plant(laser_world(), PlantConfig{}, rng);
  for (int k = 0; k < 100; ++k) laser_drive_step(plant, k);
  (void)plant.laser_scan();
  const long before = g_allocations.load();
  std::uint64_t scans = 0;
  for (int k = 100; k < 2100; ++k) {
    laser_drive_step(plant, k);
    if (k % 3 == 0) scans = plant.laser_scan().scan_count;
  }
  const long during = g_allocations.load() - before;
  EXPECT_EQ(during, 0) << "allocations over 2 s of steps and " << scans << " scans";
  EXPECT_GE(scans, 150U);
  // The counter counts: one vector of the scan's values is one allocation.
  const std::vector<std::uint16_t> copy = plant.laser_scan().values;
  EXPECT_EQ(g_allocations.load() - before, 1) << copy.size();
}

}  // namespace
}  // namespace hil::plant
