// The plant's two rates (docs/plant.md, "Two rates"): Bullet's chassis step of 4 ms with
// the forces sub-stepped at 1 ms against the reference, Bullet stepped at every 1 ms
// sub-step, over a seeded set of manoeuvres on smooth floor, on a rough area and across
// an oil patch. The trajectories, the wheel rates and the IMU's vibration must agree
// within the tolerances below; with the forces stepped at the chassis rate (no
// sub-steps) they do not.
#include "plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "plant_helpers.hpp"

namespace hil::plant {
namespace {

using testing::open_floor;
using testing::SpeedLoop;

constexpr std::int64_t kMs = 1'000'000;

// A manoeuvre: a floor and a twist held for a second at a time.
struct Manoeuvre {
  std::string name;
  WorldDescription world;
  std::vector<Twist> legs;  // one per second
};

// Seeded: legs of random forward, lateral and turning speeds (the paper's AGV drives at
// up to 0.5 m/s), on three floors the plant treats differently.
std::vector<Manoeuvre> manoeuvres(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> v(-0.5, 0.5);
  std::uniform_real_distribution<double> w(-0.6, 0.6);
  const std::string rough =
      "rough:\n  - {name: yard, min_m: [14, 14], max_m: [26, 26], bump_height_m: 0.012,\n"
      "     bump_spacing_m: 0.15, friction: 0.6, roller_friction: 0.5, rolling_resistance: 0.02}\n";
  const std::string oil = "patches:\n  - {name: oil, min_m: [20.3, 14], max_m: [26, 26], friction: 0.05}\n";
  std::vector<Manoeuvre> out;
  const std::pair<const char*, std::string> floors[] = {{"smooth", ""}, {"rough", rough}, {"oil", oil}};
  for (int k = 0; k < 6; ++k) {
    const auto& [name, extra] = floors[k % 3];
    Manoeuvre m{fmt::format("{} {}", name, k), open_floor(0.8, extra), {}};
    for (int leg = 0; leg < 5; ++leg) m.legs.emplace_back(v(rng), v(rng), w(rng));
    out.push_back(std::move(m));
  }
  return out;
}

struct Trace {
  std::vector<Pose2> pose;                  // every 10 ms
  std::vector<WheelVector> rates;           // every 10 ms
  std::vector<ImuSample> imu;               // every 10 ms, the IMU without noise
};

// Drives the plant through the manoeuvre in steps of `drive_ns` (the speed loop too) and
// samples it every 10 of them.
Trace run(const Manoeuvre& m, const StepParams& steps, std::int64_t drive_ns = kMs) {
  std::mt19937_64 rng(77);  // the ground's bumps: the same for both runs
  PlantConfig config;
  config.vehicle.steps = steps;
  Plant plant(m.world, config, rng);
  const MecanumKinematics kin(config.vehicle.kinematics);
  SpeedLoop loop;
  Trace t;
  const std::int64_t steps_per_leg = 1000 * kMs / drive_ns;  // each leg lasts 1 s
  for (const Twist& leg : m.legs) {
    const WheelVector target = kin.inverse(leg);
    for (std::int64_t k = 0; k < steps_per_leg; ++k) {
      loop.apply(plant, target, static_cast<double>(drive_ns) / 1e9);  // 1e-3 exactly, as a literal would be
      plant.step_ns(drive_ns);
      if (k % 10 == 9) {
        t.pose.push_back(plant.pose());
        WheelVector r;
        for (int n = 0; n < kWheelCount; ++n) r[n] = plant.wheel_rate_rad_s(n);
        t.rates.push_back(r);
        t.imu.push_back(plant.imu_truth_sample());
      }
    }
  }
  return t;
}

struct Deviation {
  double position = 0;    // largest distance between the two poses over the reference's path length
  double yaw_rad = 0;     // largest heading difference
  double wheel_rate = 0;  // largest wheel-rate difference over the largest rate
  double vibration = 0;   // the IMU's spread (z specific force, roll and pitch rates): largest relative difference
};

// Standard deviation of f over the samples.
template <typename F>
double spread(const std::vector<ImuSample>& s, F f) {
  double sum = 0;
  double sum2 = 0;
  for (const ImuSample& x : s) {
    sum += f(x);
    sum2 += f(x) * f(x);
  }
  const double n = static_cast<double>(s.size());
  return std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
}

Deviation compare(const Trace& a, const Trace& ref) {
  Deviation d;
  double top_rate = 0;
  double rate = 0;
  double path = 0;
  double position = 0;
  for (std::size_t i = 0; i < ref.pose.size(); ++i) {
    if (i > 0) path += std::hypot(ref.pose[i].x_m - ref.pose[i - 1].x_m, ref.pose[i].y_m - ref.pose[i - 1].y_m);
    position = std::max(position, std::hypot(a.pose[i].x_m - ref.pose[i].x_m, a.pose[i].y_m - ref.pose[i].y_m));
    d.yaw_rad = std::max(d.yaw_rad, std::abs(std::remainder(a.pose[i].yaw_rad - ref.pose[i].yaw_rad, 2 * std::numbers::pi)));
    top_rate = std::max(top_rate, ref.rates[i].cwiseAbs().maxCoeff());
    rate = std::max(rate, (a.rates[i] - ref.rates[i]).cwiseAbs().maxCoeff());
  }
  d.position = position / path;
  d.wheel_rate = rate / top_rate;
  const auto fz = [](const ImuSample& x) { return x.specific_force_m_s2.z(); };
  const auto wx = [](const ImuSample& x) { return x.rate_rad_s.x(); };
  const auto wy = [](const ImuSample& x) { return x.rate_rad_s.y(); };
  const auto rel = [&](auto f) { return std::abs(spread(a.imu, f) - spread(ref.imu, f)) / spread(ref.imu, f); };
  d.vibration = std::max({rel(fz), rel(wx), rel(wy)});
  return d;
}

// Tolerances over 5 s of driving (measured with the defaults: at most 0.5 % of the path,
// 0.9 degree, 3.4 %, 5 %, the largest all sliding on oil): positions within 1 % of the
// distance driven, headings within 2 degrees, wheel rates within 5 % of the fastest, and
// the IMU's spread (what node 5's rough-floor detector judges) within 15 %.
constexpr double kPositionTol = 0.01;
constexpr double kYawTolRad = 2.0 * std::numbers::pi / 180;
constexpr double kWheelRateTol = 0.05;
constexpr double kVibrationTol = 0.15;

bool within(const Deviation& d) {
  return d.position <= kPositionTol && d.yaw_rad <= kYawTolRad && d.wheel_rate <= kWheelRateTol &&
         d.vibration <= kVibrationTol;
}

void print(const std::string& name, const Deviation& d) {
  std::printf("%-9s position %.3f %% of the path, yaw %.4f deg, wheel rates %.3f %%, vibration %.1f %%\n",
              name.c_str(), 100 * d.position, d.yaw_rad * 180 / std::numbers::pi, 100 * d.wheel_rate,
              100 * d.vibration);
}

StepParams reference() {
  StepParams s;
  s.chassis_step_ns = s.force_step_ns;
  return s;
}

TEST(PlantSteps, TheChassisStepAgreesWithTheOneMillisecondReference) {
  const StepParams fast;  // the defaults
  ASSERT_EQ(fast.force_step_ns, 1 * kMs);
  ASSERT_EQ(fast.chassis_step_ns, 4 * kMs);
  for (const Manoeuvre& m : manoeuvres(2024)) {
    const Deviation d = compare(run(m, fast), run(m, reference()));
    print(m.name, d);
    EXPECT_TRUE(within(d)) << m.name;
  }
}

TEST(PlantSteps, ForcesAtTheChassisRateDepartFromTheReference) {
  // The planted error: the forces stepped with the chassis (one sub-step per 4 ms).
  StepParams wrong;
  wrong.force_step_ns = wrong.chassis_step_ns;
  int departed = 0;
  const std::vector<Manoeuvre> set = manoeuvres(2024);
  for (const Manoeuvre& m : set) {
    // The plant splits each 4 ms step into one sub-step; the bench's 1 ms steps would
    // be sub-steps of their own, so drive it in 4 ms steps here.
    const Deviation d = [&] {
      const Trace t = run(m, wrong, 4 * kMs);
      const Trace ref = run(m, reference());
      Trace sampled;  // the reference at the same instants (every 40 ms)
      for (std::size_t i = 3; i < ref.pose.size(); i += 4) {
        sampled.pose.push_back(ref.pose[i]);
        sampled.rates.push_back(ref.rates[i]);
        sampled.imu.push_back(ref.imu[i]);
      }
      return compare(t, sampled);
    }();
    print(m.name, d);
    departed += within(d) ? 0 : 1;
  }
  EXPECT_EQ(departed, static_cast<int>(set.size()));
}

TEST(PlantSteps, BulletStepsEveryChassisStepAndTheForcesEverySubStep) {
  std::mt19937_64 rng(5);
  Plant plant(open_floor(0.8), PlantConfig{}, rng);
  for (int k = 0; k < 10; ++k) plant.step_ns(kMs);
  EXPECT_EQ(plant.world().chassis_steps(), 2);  // at 4 and 8 ms
  plant.step_ns(6 * kMs);                       // six sub-steps of 1 ms
  EXPECT_EQ(plant.world().chassis_steps(), 4);  // at 12 and 16 ms
  EXPECT_EQ(plant.time_ns(), 16 * kMs);
}

TEST(PlantSteps, RefusesAChassisStepThatIsNoMultipleOfTheForceStep) {
  std::mt19937_64 rng(5);
  PlantConfig config;
  config.vehicle.steps.chassis_step_ns = 2'500'000;
  EXPECT_THROW(Plant(open_floor(0.8), config, rng), std::invalid_argument);
  config.vehicle.steps.chassis_step_ns = 500'000;  // shorter than the force step
  EXPECT_THROW(Plant(open_floor(0.8), config, rng), std::invalid_argument);
  config.vehicle.steps.chassis_step_ns = 2'000'000;
  EXPECT_NO_THROW(Plant(open_floor(0.8), config, rng));
}

}  // namespace
}  // namespace hil::plant
