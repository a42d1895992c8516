// The inertial node's rough-floor detector (bench/rough_detector.hpp), fed by the real
// plant: the vehicle drives at 0.4 m/s across smooth floor, a 4 m rough area of the
// warehouse's values, and smooth floor again, the IMU sampled every 5 ms as node 5 does.
#include "bench/nodes/rough_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "plant/kinematics.hpp"
#include "plant/plant.hpp"

namespace {

using namespace hil::bench;
using hil::can::TimeNs;
namespace pl = hil::plant;

struct Crossing {
  double rough_from_s = -1;   // first time the detector said rough
  double smooth_from_s = -1;  // first time after that it said smooth again
  double enter_s = -1, leave_s = -1;  // the front wheels entered, the rear wheels left
  double peak_vertical = 0, peak_tilt = 0;
};

// The wheels' speed loops: feed-forward of the back EMF plus PI on the rate error, every
// 1 ms step, towards `target_rad_s` per wheel.
class SpeedLoops {
 public:
  explicit SpeedLoops(const pl::Plant& plant)
      : k_e_(plant.config().motor.torque_constant_nm_a * plant.config().motor.gear_ratio) {}
  template <typename Target>
  void drive(pl::Plant& plant, Target&& target_rad_s) {
    for (int n = 0; n < pl::kWheelCount; ++n) {
      const double target = target_rad_s(n);
      const double e = target - plant.wheel_rate_rad_s(n);
      integral_[static_cast<std::size_t>(n)] += e * 1e-3;
      plant.set_motor_voltage(n, k_e_ * target + 3.0 * e + 30.0 * integral_[static_cast<std::size_t>(n)]);
    }
  }

 private:
  double k_e_;
  std::array<double, pl::kWheelCount> integral_{};
};

// Rests 1 s, speeds up at 0.4 m/s^2 and drives from x = 20 to 30 along +x; the rough area spans x 23..27 (full width).
// `roller_friction`: the area's (0 for bumps without grit), `disagreement` fed as given.
Crossing cross(pl::WheelMode mode, double bump_height_m, bool disagreement, std::uint64_t seed = 51) {
  std::mt19937_64 rng(seed);
  const std::string text = fmt::format(
      "floor: {{size_m: [40, 40], friction: 0.8}}\nstart: {{pose: [20, 20, 0]}}\n"
      "rough:\n  - {{name: yard, min_m: [23, 10], max_m: [27, 30], bump_height_m: {}, bump_spacing_m: 0.15,\n"
      "     friction: 0.6, roller_friction: 0.5, rolling_resistance: 0.02}}\n",
      bump_height_m);
  pl::Plant plant(pl::parse_world(text, "crossing"), pl::PlantConfig{}, rng);
  for (int n = 0; n < pl::kWheelCount; ++n) plant.set_wheel_mode(n, mode);
  RoughDetector det;
  Crossing c;
  const double r = plant.config().vehicle.kinematics.wheel_radius_m;
  const double cruise = 0.4 / r;
  SpeedLoops loops(plant);
  for (int k = 0; k < 40000; ++k) {
    const double t = k * 1e-3;
    // At rest for 1 s (settling on the springs, node 5's calibration), then 0.4 m/s^2.
    const double target = cruise * std::clamp(t - 1.0, 0.0, 1.0);
    loops.drive(plant, [&](int) { return target; });
    plant.step(1e-3);
    const double x = plant.pose().x_m;
    if (c.enter_s < 0 && x + 0.30 >= 23) c.enter_s = t;
    if (c.leave_s < 0 && x - 0.30 > 27) c.leave_s = t;
    if (k % 5 == 0 && t >= 1.0) {
      const pl::ImuSample s = plant.imu_sample();
      double enc = 0;
      for (int n = 0; n < pl::kWheelCount; ++n) enc += plant.wheel_rate_rad_s(n) * r / 4;
      det.sample(static_cast<TimeNs>(k) * 1'000'000, s.specific_force_m_s2.z(), s.rate_rad_s.x(),
                 s.rate_rad_s.y(), enc, 0.0, disagreement);
      c.peak_vertical = std::max(c.peak_vertical, det.vertical_sd_m_s2());
      c.peak_tilt = std::max(c.peak_tilt, det.tilt_sd_rad_s());
      if (det.rough() && c.rough_from_s < 0) c.rough_from_s = t;
      if (!det.rough() && c.rough_from_s >= 0 && c.smooth_from_s < 0) c.smooth_from_s = t;
    }
    if (x > 29.5) break;
  }
  std::printf("%s, bumps %.3f m, disagreement %d: front wheels on rough at %.2f s, rough from %.2f s, "
              "rear wheels off at %.2f s, smooth from %.2f s; peak vertical sd %.3f m/s^2, tilt %.4f rad/s\n",
              mode == pl::WheelMode::kMecanum ? "Mecanum" : "normal", bump_height_m, disagreement ? 1 : 0,
              c.enter_s, c.rough_from_s, c.leave_s, c.smooth_from_s, c.peak_vertical, c.peak_tilt);
  return c;
}

TEST(RoughDetector, NormalWheelsAcrossRoughFloorSetsAndReleasesTheFlag) {
  const Crossing c = cross(pl::WheelMode::kNormal, 0.012, false);
  ASSERT_GE(c.rough_from_s, 0.0);
  EXPECT_GE(c.rough_from_s, c.enter_s);               // never before the area
  EXPECT_LE(c.rough_from_s - c.enter_s, 0.6);          // window 0.4 s plus the first bumps
  ASSERT_GE(c.smooth_from_s, 0.0);
  EXPECT_GE(c.smooth_from_s, c.leave_s);               // released on smooth floor only
  EXPECT_LE(c.smooth_from_s - c.leave_s, 1.6);         // window + 1 s quiet
}

TEST(RoughDetector, MecanumWheelsAcrossRoughFloorSetTheFlag) {
  const Crossing c = cross(pl::WheelMode::kMecanum, 0.012, true);
  ASSERT_GE(c.rough_from_s, 0.0);
  EXPECT_GE(c.rough_from_s, c.enter_s);
  EXPECT_LE(c.rough_from_s - c.enter_s, 0.6);
}

TEST(RoughDetector, SmoothFloorNeverRough) {
  // Bumps of 0 m: the same area, grit only, nothing to feel; with or without
  // disagreement (slip on a smooth floor is not rough floor).
  for (const bool dis : {false, true}) {
    const Crossing c = cross(pl::WheelMode::kNormal, 0.0, dis);
    EXPECT_LT(c.rough_from_s, 0.0);
    EXPECT_LT(c.peak_vertical, RoughDetectorLimits{}.vertical_low_m_s2);
  }
}

TEST(RoughDetector, StandingHoldsTheVerdictAndLowLimitsNeedDisagreement) {
  RoughDetector d;
  std::mt19937_64 rng(52);
  std::normal_distribution<double> noise(0.0, 1.0);
  TimeNs t = 0;
  auto feed = [&](double z_sd, double speed, bool dis, int n) {
    for (int i = 0; i < n; ++i, t += 5'000'000) d.sample(t, -9.81 + z_sd * noise(rng), 0.001 * noise(rng), 0.001 * noise(rng), speed, 0.0, dis);
  };
  feed(0.05, 0.4, false, 200);  // between the low and the high limit, encoders agree
  EXPECT_FALSE(d.rough());
  feed(0.05, 0.4, true, 200);   // the same with disagreement
  EXPECT_TRUE(d.rough());
  feed(0.02, 0.0, false, 400);  // standing still on it, quiet for 2 s
  EXPECT_TRUE(d.rough());
  feed(0.02, 0.4, false, 150);  // moving again: 0.6 s to be steady, then 1 s quiet
  EXPECT_TRUE(d.rough());
  feed(0.02, 0.4, false, 200);
  EXPECT_FALSE(d.rough());
}

// On smooth floor, on the Mecanum wheels: forward at 0.38 m/s, then the course turns
// to sideways (-y) in 0.25 s at an unchanged speed, as the supervisor does at a corner
// of the RF wire when homing, and on sideways. The chassis rolls and pitches on its
// springs while the velocity turns. `detector` is fed each sample (time, IMU, encoder
// velocity in the body frame); returns the largest tilt spread it saw.
template <typename Feed>
double change_course_on_smooth_floor(Feed&& detector) {
  std::mt19937_64 rng(53);
  pl::Plant plant(pl::parse_world("floor: {size_m: [40, 40], friction: 0.8}\nstart: {pose: [20, 20, 0]}\n", "course"),
                  pl::PlantConfig{}, rng);
  const pl::MecanumKinematics kin(plant.config().vehicle.kinematics);
  SpeedLoops loops(plant);
  double peak_tilt = 0;
  RoughDetector probe;  // for the spread only
  for (int k = 0; k < 9000; ++k) {
    const double t = k * 1e-3;
    const double speed = 0.38 * std::clamp(t - 1.0, 0.0, 1.0);
    const double turned = std::clamp((t - 5.0) / 0.25, 0.0, 1.0) * M_PI / 2;
    const pl::WheelVector target = kin.inverse(pl::Twist(speed * std::cos(turned), -speed * std::sin(turned), 0));
    loops.drive(plant, [&](int n) { return target(n); });
    plant.step(1e-3);
    if (k % 5 == 0 && t >= 1.0) {
      const pl::ImuSample s = plant.imu_sample();
      pl::WheelVector rates;
      for (int n = 0; n < pl::kWheelCount; ++n) rates(n) = plant.wheel_rate_rad_s(n);
      const pl::Twist enc = kin.forward(rates);
      const TimeNs now = static_cast<TimeNs>(k) * 1'000'000;
      detector(now, s.specific_force_m_s2.z(), s.rate_rad_s.x(), s.rate_rad_s.y(), enc.x(), enc.y());
      probe.sample(now, s.specific_force_m_s2.z(), s.rate_rad_s.x(), s.rate_rad_s.y(), enc.x(), enc.y(), false);
      peak_tilt = std::max(peak_tilt, probe.tilt_sd_rad_s());
    }
  }
  return peak_tilt;
}

TEST(RoughDetector, ChangingCourseAtAnUnchangedSpeedIsNotRoughFloor) {
  RoughDetector det;
  bool ever_rough = false;
  const double peak_tilt = change_course_on_smooth_floor([&](TimeNs t, double z, double gx, double gy, double vx, double vy) {
    det.sample(t, z, gx, gy, vx, vy, false);
    ever_rough = ever_rough || det.rough();
  });
  std::printf("course change on smooth floor: peak tilt spread %.4f rad/s (high limit %.4f)\n", peak_tilt,
              RoughDetectorLimits{}.tilt_high_rad_s);
  // The turn rolls the chassis past the high limit: only the steady test keeps it out.
  EXPECT_GT(peak_tilt, RoughDetectorLimits{}.tilt_high_rad_s);
  EXPECT_FALSE(ever_rough);
}

TEST(RoughDetector, JudgedOnTheSpeedAloneTheCourseChangeWouldBeRoughFloor) {
  // The failing case of the test above: the same samples with the encoders' speed given
  // as if it were all forward (the rule before the velocity vector) set the flag.
  RoughDetector det;
  bool ever_rough = false;
  change_course_on_smooth_floor([&](TimeNs t, double z, double gx, double gy, double vx, double vy) {
    det.sample(t, z, gx, gy, std::hypot(vx, vy), 0.0, false);
    ever_rough = ever_rough || det.rough();
  });
  EXPECT_TRUE(ever_rough);
}

// On smooth floor, on the Mecanum wheels, with node 5's view of the wheels: forward at
// 0.4 m/s, then at 5 s the supervisor's command steps to 0.4 m/s forward and 0.3 m/s to
// the right (low-battery's course change at seed 5: the wheels' targets from 0.4 m/s to
// 0.7 and 0.1 m/s at the rim). The wheel nodes ramp their targets at the commands'
// AccelLimit (20 rad/s^2); node 5 hears the commands at once and the encoders' velocity
// only in WHEELn_STATUS, every 25 ms, each the rate of the 5 ms before it. `detector`
// gets each 5 ms sample (time, IMU, encoder velocity in the body frame) and `command`
// the four rim speeds of each new command, at its time.
template <typename Feed, typename Command>
void command_step_on_smooth_floor(const pl::Twist& after, Feed&& detector, Command&& command) {
  std::mt19937_64 rng(54);
  pl::Plant plant(pl::parse_world("floor: {size_m: [40, 40], friction: 0.8}\nstart: {pose: [10, 20, 0]}\n", "step"),
                  pl::PlantConfig{}, rng);
  const pl::MecanumKinematics kin(plant.config().vehicle.kinematics);
  const double r = plant.config().vehicle.kinematics.wheel_radius_m;
  SpeedLoops loops(plant);
  pl::WheelVector ramped = pl::WheelVector::Zero(), target = pl::WheelVector::Zero();
  pl::WheelVector reported = pl::WheelVector::Zero();  // the rates of the last WHEELn_STATUS
  pl::WheelVector last_target = pl::WheelVector::Constant(-1.0);
  for (int k = 0; k < 8000; ++k) {
    const double t = k * 1e-3;
    const TimeNs now = static_cast<TimeNs>(k) * 1'000'000;
    if (k % 25 == 2) {  // the supervisor's 25 ms decision
      const double speed = 0.4 * std::clamp(t - 1.0, 0.0, 1.0);
      target = kin.inverse(t < 5.0 ? pl::Twist(speed, 0, 0) : after);
      if (target != last_target) {
        std::array<double, 4> rim{};
        for (int n = 0; n < pl::kWheelCount; ++n) rim[static_cast<std::size_t>(n)] = target(n) * r;
        command(now, rim);
        last_target = target;
      }
    }
    for (int n = 0; n < pl::kWheelCount; ++n) ramped(n) += std::clamp(target(n) - ramped(n), -20e-3, 20e-3);
    loops.drive(plant, [&](int n) { return ramped(n); });
    plant.step(1e-3);
    if (k % 25 == 1) {
      for (int n = 0; n < pl::kWheelCount; ++n) reported(n) = plant.wheel_rate_rad_s(n);
    }
    if (k % 5 == 0 && t >= 1.0) {
      const pl::ImuSample s = plant.imu_sample();
      const pl::Twist enc = kin.forward(reported);
      detector(now, s.specific_force_m_s2.z(), s.rate_rad_s.x(), s.rate_rad_s.y(), enc.x(), enc.y());
    }
  }
}

// Both fed as the seed-5 course change with the encoders and the IMU disagreeing from the
// step on (node 5's slip indicators, while the wheels speed up and the body follows):
// the tilt spread passes the low limit within 40 ms of the command, before the encoders'
// velocity, 25 ms old and the wheels still ramping, has left the steady band.
bool course_change_sets_rough_floor(bool commands_heard, double* peak_tilt) {
  RoughDetector det;
  bool ever_rough = false;
  command_step_on_smooth_floor(
      pl::Twist(0.4, -0.3, 0),
      [&](TimeNs t, double z, double gx, double gy, double vx, double vy) {
        det.sample(t, z, gx, gy, vx, vy, t > 5'000'000'000);
        ever_rough = ever_rough || det.rough();
        *peak_tilt = std::max(*peak_tilt, det.tilt_sd_rad_s());
      },
      [&](TimeNs t, const std::array<double, 4>& rim) {
        if (!commands_heard) return;
        for (std::size_t w = 0; w < rim.size(); ++w) det.commanded(t, w, rim[w]);
      });
  return ever_rough;
}

TEST(RoughDetector, ACommandedCourseChangeRestartsTheSteadyTest) {
  double peak_tilt = 0;
  EXPECT_FALSE(course_change_sets_rough_floor(true, &peak_tilt));
  std::printf("commanded course change on smooth floor: peak tilt spread %.4f rad/s (high limit %.4f)\n", peak_tilt,
              RoughDetectorLimits{}.tilt_high_rad_s);
  EXPECT_GT(peak_tilt, RoughDetectorLimits{}.tilt_high_rad_s);
}

TEST(RoughDetector, WithoutTheCommandsTheEncodersAloneTakeTheCourseChangeForRoughFloor) {
  // The failing case of the test above: the same run with the commands not heard (the
  // rule before) sets the flag.
  double peak_tilt = 0;
  EXPECT_TRUE(course_change_sets_rough_floor(false, &peak_tilt));
}

}  // namespace
