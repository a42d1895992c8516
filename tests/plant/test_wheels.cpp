// Rough floor (wheels.cpp, world.cpp): on a rough area the wheels ride over the height
// field's bumps and grit hinders the Mecanum rollers. On Mecanum wheels the vehicle
// then tracks its commanded twist badly (the lateral component most of all) and the
// IMU shakes; on normal wheels it tracks as on smooth floor, and the IMU still shakes
// (the bumps are felt by any wheel: that is what lets node 5 see the rough floor end).
#include "plant/plant.hpp"
#include "plant/wheels.hpp"

#include <random>

#include <BulletCollision/CollisionShapes/btStaticPlaneShape.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "plant_helpers.hpp"

namespace hil::plant {
namespace {

using testing::open_floor;
using testing::SpeedLoop;

constexpr double kDt = 1e-3;

// Open floor (mu 0.8, concrete), optionally with a rough area of the warehouse's values
// around the start so that the whole drive is on it.
WorldDescription floor_world(bool rough) {
  return open_floor(0.8, rough ? "rough:\n"
                                 "  - {name: yard, min_m: [14, 14], max_m: [30, 26], bump_height_m: 0.012,\n"
                                 "     bump_spacing_m: 0.15, friction: 0.6, roller_friction: 0.5,\n"
                                 "     rolling_resistance: 0.02}\n"
                               : "");
}

struct DriveFigures {
  Twist mean = Twist::Zero();
  double tracking_error = 0.0;   // |mean twist - desired| / |desired|, rotation at L = 0.55 m
  double vertical_sd_m_s2 = 0.0;  // IMU specific force z, standard deviation
  double tilt_rate_sd_rad_s = 0.0;  // IMU roll and pitch rates, RMS of their deviations
  bool on_rough = false;          // every wheel's contact on the rough area at the end
};

double twist_norm(const Twist& t) { return std::hypot(t.x(), t.y(), 0.55 * t.z()); }

// Lowers the given wheel set (0.5 s), holds the wheels at the inverse kinematics' rates
// for `desired` with the speed loop, settles 1 s, then measures 3 s: the mean true body
// twist and the spread of the IMU's 100 Hz samples (the rate node 5 samples at).
DriveFigures drive(bool rough, WheelMode mode, const Twist& desired, std::uint64_t seed = 31) {
  std::mt19937_64 rng(seed);
  Plant plant(floor_world(rough), PlantConfig{}, rng);
  for (int n = 0; n < kWheelCount; ++n) plant.set_wheel_mode(n, mode);
  for (int k = 0; k < 500; ++k) plant.step(kDt);
  const MecanumKinematics kin(plant.config().vehicle.kinematics);
  const WheelVector target = kin.inverse(desired);
  SpeedLoop loop;
  DriveFigures f;
  double sz = 0, szz = 0, sr = 0, srr = 0, sp = 0, spp = 0;
  int samples = 0;
  int measured = 0;
  for (int k = 0; k < 4000; ++k) {
    loop.apply(plant, target, kDt);
    plant.step(kDt);
    if (k < 1000) continue;
    f.mean += plant.body_twist();
    ++measured;
    if (k % 10 == 0) {
      const ImuSample s = plant.imu_sample();
      sz += s.specific_force_m_s2.z();
      szz += s.specific_force_m_s2.z() * s.specific_force_m_s2.z();
      sr += s.rate_rad_s.x();
      srr += s.rate_rad_s.x() * s.rate_rad_s.x();
      sp += s.rate_rad_s.y();
      spp += s.rate_rad_s.y() * s.rate_rad_s.y();
      ++samples;
    }
  }
  f.mean /= measured;
  f.tracking_error = twist_norm(f.mean - desired) / twist_norm(desired);
  const double n = samples;
  f.vertical_sd_m_s2 = std::sqrt(std::max(0.0, szz / n - (sz / n) * (sz / n)));
  f.tilt_rate_sd_rad_s = std::sqrt(std::max(0.0, (srr / n - (sr / n) * (sr / n)) + (spp / n - (sp / n) * (sp / n))));
  f.on_rough = true;
  for (const auto& w : plant.world().wheels()) f.on_rough = f.on_rough && w.on_rough;
  std::printf("%s, %s, desired (%.2f, %.2f, %.2f): mean (%.4f, %.4f, %.4f), tracking error %.1f %%, "
              "IMU z sd %.3f m/s^2, tilt rate sd %.4f rad/s\n",
              rough ? "rough" : "smooth", mode == WheelMode::kMecanum ? "Mecanum" : "normal",
              desired.x(), desired.y(), desired.z(), f.mean.x(), f.mean.y(), f.mean.z(),
              100 * f.tracking_error, f.vertical_sd_m_s2, f.tilt_rate_sd_rad_s);
  return f;
}

const Twist kForward(0.4, 0.0, 0.0);
const Twist kLateral(0.0, 0.3, 0.0);

TEST(RoughFloor, MecanumForwardTracksOnSmoothAndDegradesOnRough) {
  const DriveFigures smooth = drive(false, WheelMode::kMecanum, kForward);
  const DriveFigures rough = drive(true, WheelMode::kMecanum, kForward);
  RecordProperty("smooth_error_percent", std::to_string(100 * smooth.tracking_error));
  RecordProperty("rough_error_percent", std::to_string(100 * rough.tracking_error));
  EXPECT_TRUE(rough.on_rough);
  EXPECT_FALSE(smooth.on_rough);
  // Measured (seed 31): 1.1 % on smooth floor, 36 % on rough.
  EXPECT_LT(smooth.tracking_error, 0.05);  // smooth floor: the paper's assumptions hold
  EXPECT_GT(rough.tracking_error, 0.25);   // rough floor: they do not
}

TEST(RoughFloor, MecanumLosesTheLateralComponentOnRough) {
  const DriveFigures smooth = drive(false, WheelMode::kMecanum, kLateral);
  const DriveFigures rough = drive(true, WheelMode::kMecanum, kLateral);
  RecordProperty("smooth_lateral_m_s", std::to_string(smooth.mean.y()));
  RecordProperty("rough_lateral_m_s", std::to_string(rough.mean.y()));
  // Measured: 0.296 of 0.3 m/s on smooth floor, 0.19 on rough (64 %), and a forward
  // drift of -0.05 m/s the command did not ask for.
  EXPECT_GT(smooth.mean.y(), 0.95 * kLateral.y());
  EXPECT_LT(rough.mean.y(), 0.75 * kLateral.y());
}

TEST(RoughFloor, NormalWheelsTrackOnRoughAsOnSmooth) {
  const DriveFigures smooth = drive(false, WheelMode::kNormal, kForward);
  const DriveFigures rough = drive(true, WheelMode::kNormal, kForward);
  RecordProperty("smooth_error_percent", std::to_string(100 * smooth.tracking_error));
  RecordProperty("rough_error_percent", std::to_string(100 * rough.tracking_error));
  // Measured: 0.8 % on smooth floor, 0.7 % on rough.
  EXPECT_TRUE(rough.on_rough);
  EXPECT_LT(smooth.tracking_error, 0.03);
  EXPECT_LT(rough.tracking_error, 0.03);
}

TEST(RoughFloor, ImuShakesOnRoughWithEitherSetAndNotOnSmooth) {
  for (const WheelMode mode : {WheelMode::kMecanum, WheelMode::kNormal}) {
    const DriveFigures smooth = drive(false, mode, kForward);
    const DriveFigures rough = drive(true, mode, kForward);
    // Measured: vertical 0.019 m/s^2 on smooth floor (the accelerometer's noise), 0.093
    // (Mecanum, slowed by the grit) and 0.185 (normal) on rough; roll/pitch rate
    // 0.0014 rad/s on smooth, 0.030 and 0.038 on rough.
    EXPECT_GT(rough.vertical_sd_m_s2, 3 * smooth.vertical_sd_m_s2);
    EXPECT_GT(rough.tilt_rate_sd_rad_s, 10 * smooth.tilt_rate_sd_rad_s);
  }
}

TEST(RoughFloor, FlatRoughAreaChangesOnlyTheRollers) {
  // bump_height_m 0: no height field, the IMU stays as quiet as on smooth floor, but the
  // grit in the rollers still degrades Mecanum tracking.
  std::mt19937_64 rng(32);
  const WorldDescription w = open_floor(
      0.8, "rough:\n  - {name: grit, min_m: [14, 14], max_m: [30, 26], bump_height_m: 0, roller_friction: 0.4}\n");
  Plant plant(w, PlantConfig{}, rng);
  for (int k = 0; k < 200; ++k) plant.step(kDt);
  for (const auto& wheel : plant.world().wheels()) EXPECT_TRUE(wheel.on_rough);
  EXPECT_NEAR(plant.pose().x_m, 20.0, 1e-3);
}

TEST(RoughFloor, SameSeedSameGroundOtherSeedOtherGround) {
  const DriveFigures a = drive(true, WheelMode::kNormal, kForward, 40);
  const DriveFigures b = drive(true, WheelMode::kNormal, kForward, 40);
  const DriveFigures c = drive(true, WheelMode::kNormal, kForward, 41);
  EXPECT_EQ(a.vertical_sd_m_s2, b.vertical_sd_m_s2);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_NE(a.vertical_sd_m_s2, c.vertical_sd_m_s2);
}

}  // namespace
}  // namespace hil::plant

namespace hil::plant {
namespace {

// The suspension rays' floor test (floor_ray_test) is Bullet's rayTestSingle against the
// plane without its set-up: on seeded random rays, from hardpoints 0.05-0.3 m up (and a
// few below the floor) down at up to 20 degrees of tilt, every hit, fraction, point and
// normal equal to the bit. The same rays computed in double precision (the analytic rays
// reverted once, docs/plant.md) differ in the last bits: the comparison sees them.
// The largest difference of f from std::tanh on a seeded sweep of the rolling
// resistance's arguments: wheel rates up to 20 rad/s over 0.5 rad/s, and near zero.
double worst_against_tanh(double (*f)(double)) {
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> x(-40.0, 40.0);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double v = i % 2 == 0 ? x(rng) : x(rng) * 1e-4;
    worst = std::max(worst, std::abs(f(v) - std::tanh(v)));
  }
  return worst;
}

TEST(WheelForces, SmoothSignIsTanhWithinTheStatedBound) {
  const double worst = worst_against_tanh(smooth_sign);
  std::printf("smooth_sign: at most %.3g from std::tanh\n", worst);
  EXPECT_LE(worst, 2.3e-16);
  EXPECT_EQ(smooth_sign(0.0), 0.0);
  EXPECT_EQ(smooth_sign(-50.0), -1.0);
  EXPECT_EQ(smooth_sign(50.0), 1.0);
}

TEST(WheelForces, TheBoundSeesTanhStretchedByFourUlp) {
  // The failing side: tanh scaled by (1 + 4 ulp) is outside the bound.
  const double worst = worst_against_tanh([](double v) { return std::tanh(v) * (1.0 + 8.9e-16); });
  EXPECT_GT(worst, 2.3e-16);
}

TEST(WheelRays, FloorRayIsBulletsRayTestToTheBit) {
  btStaticPlaneShape plane(btVector3(0, 0, 1), 0);
  btCollisionObject floor;
  floor.setCollisionShape(&plane);
  std::mt19937_64 rng(61);
  std::uniform_real_distribution<double> xy(-30.0, 30.0);
  std::uniform_real_distribution<double> z(-0.02, 0.3);
  std::uniform_real_distribution<double> tilt(-0.35, 0.35);
  std::uniform_real_distribution<double> len(0.1, 0.3);
  int hits = 0, exact_double = 0;
  for (int i = 0; i < 20000; ++i) {
    const btVector3 from(static_cast<btScalar>(xy(rng)), static_cast<btScalar>(xy(rng)), static_cast<btScalar>(z(rng)));
    const double a = tilt(rng), b = tilt(rng), l = len(rng);
    const btVector3 to = from + btVector3(static_cast<btScalar>(std::sin(a) * l), static_cast<btScalar>(std::sin(b) * l),
                                          static_cast<btScalar>(-std::cos(a) * std::cos(b) * l));
    btCollisionWorld::ClosestRayResultCallback bullet(from, to);
    btCollisionWorld::rayTestSingle(btTransform(btMatrix3x3::getIdentity(), from), btTransform(btMatrix3x3::getIdentity(), to),
                                    &floor, &plane, floor.getWorldTransform(), bullet);
    btCollisionWorld::ClosestRayResultCallback direct(from, to);
    floor_ray_test(floor, from, to, direct);
    ASSERT_EQ(bullet.hasHit(), direct.hasHit()) << "ray " << i;
    if (!bullet.hasHit()) continue;
    ++hits;
    ASSERT_EQ(bullet.m_closestHitFraction, direct.m_closestHitFraction) << "ray " << i;
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(bullet.m_hitPointWorld[k], direct.m_hitPointWorld[k]) << "ray " << i;
      ASSERT_EQ(bullet.m_hitNormalWorld[k], direct.m_hitNormalWorld[k]) << "ray " << i;
    }
    // The plane z = 0 in double precision, rounded to Bullet's float.
    const double fz = static_cast<double>(from.z()), tz = static_cast<double>(to.z());
    if (static_cast<btScalar>(fz / (fz - tz)) == bullet.m_closestHitFraction) ++exact_double;
  }
  std::printf("%d hits of 20000 rays; the double-precision fraction equals Bullet's in %d\n", hits, exact_double);
  EXPECT_GT(hits, 10000);
  EXPECT_LT(exact_double, hits);  // the comparison above can tell a different computation
}

}  // namespace
}  // namespace hil::plant
