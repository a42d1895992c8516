// The sensors' analytic rays (World::ray_distance_m, begin_fan / fan_distance_m) against
// Bullet's ray tests on the same scene (World::bullet_ray_distance_m: the floor plane and
// the obstacles' triangle meshes), so that the physics engine stays the reference: random
// seeded rays and LMS291 scans from random seeded poses in the fixture world and in a
// world of yawed boxes agree within 1 mm and on every hit or miss.
#include "plant/world.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <utility>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "plant/sensors.hpp"
#include "plant_helpers.hpp"

namespace hil::plant {
namespace {

constexpr double kToleranceM = 0.001;

WorldDescription warehouse() { return load_world(std::string(AGV_FIXTURES_DIR) + "/worlds/warehouse.yaml"); }

// Boxes at yaws that exercise every quadrant, one of them tall and thin, one flat.
WorldDescription yawed_boxes(double extra_yaw_deg = 0.0) {
  return testing::open_floor(0.8, fmt::format(
      "obstacles:\n"
      "  - {{name: a, kind: box, center_m: [15, 20], size_m: [2.0, 0.8, 1.0], yaw_deg: {}}}\n"
      "  - {{name: b, kind: box, center_m: [25, 20], size_m: [1.2, 1.2, 0.3], yaw_deg: 45}}\n"
      "  - {{name: c, kind: rack, center_m: [20, 27], size_m: [6.0, 0.5, 3.0], yaw_deg: 100}}\n"
      "  - {{name: d, kind: wall, center_m: [20, 13], size_m: [8.0, 0.2, 2.5], yaw_deg: -30}}\n"
      "  - {{name: e, kind: box, center_m: [17, 16], size_m: [0.6, 0.6, 0.6], yaw_deg: 200}}\n",
      15.0 + extra_yaw_deg));
}

// A world built from its description, as every test here needs one. The generator draws
// only the bumps of rough areas, which these worlds have none of.
struct Scene {
  explicit Scene(WorldDescription d) : description(std::move(d)), world(description, VehicleParams{}, rng) {}
  WorldDescription description;
  std::mt19937_64 rng{5};
  World world;
};

struct Comparison {
  int rays = 0;
  int hits = 0;
  int hit_disagreements = 0;  // one hits, the other misses
  double max_error_m = 0.0;   // over the rays both hit
};

void compare(Comparison& c, double analytic, double bullet) {
  ++c.rays;
  if ((analytic >= 0) != (bullet >= 0)) {
    ++c.hit_disagreements;
    return;
  }
  if (analytic < 0) return;
  ++c.hits;
  c.max_error_m = std::max(c.max_error_m, std::abs(analytic - bullet));
}

// The analytic rays agree with Bullet's: on every hit or miss, within the tolerance, and
// at least one ray in `hit_share_divisor` meets the scene (so the check is not empty).
void expect_agreement(const Comparison& c, int hit_share_divisor, const std::string& label) {
  EXPECT_EQ(c.hit_disagreements, 0) << label;
  EXPECT_GT(c.hits, c.rays / hit_share_divisor) << label;
  EXPECT_LT(c.max_error_m, kToleranceM) << label;
}

// Rays from anywhere over the floor (inside boxes too) in any direction, 0.2 to 12 m long.
Comparison random_rays(const World& world, const WorldDescription& w, std::uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0.0, w.floor_size_m.x());
  std::uniform_real_distribution<double> y(0.0, w.floor_size_m.y());
  std::uniform_real_distribution<double> z(0.02, 3.5);
  std::normal_distribution<double> dir(0.0, 1.0);
  std::uniform_real_distribution<double> len(0.2, 12.0);
  Comparison c;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d from(x(rng), y(rng), z(rng));
    Eigen::Vector3d d(dir(rng), dir(rng), 0.3 * dir(rng));
    d.normalize();
    const Eigen::Vector3d to = from + d * len(rng);
    const bool floor = i % 2 == 0;
    compare(c, world.ray_distance_m(from, to, floor), world.bullet_ray_distance_m(from, to, floor));
  }
  return c;
}

// Full 181-beam scans from random poses on the floor (up to 3 degrees of pitch and roll,
// the scanner 0.2 m above a chassis centre 0.15-0.25 m up): the fan of each pose against
// Bullet's rays of the same beams.
Comparison random_scans(World& world, const WorldDescription& w, std::uint64_t seed, int poses) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0.5, w.floor_size_m.x() - 0.5);
  std::uniform_real_distribution<double> y(0.5, w.floor_size_m.y() - 0.5);
  std::uniform_real_distribution<double> yaw(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> tilt(-3.0 * std::numbers::pi / 180, 3.0 * std::numbers::pi / 180);
  std::uniform_real_distribution<double> height(0.15, 0.25);
  const LaserConfig config;
  const LmsScanner scanner(config);
  const double reach = scanner.max_range_m() + 0.04;
  Comparison c;
  for (int p = 0; p < poses; ++p) {
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3d centre(x(rng), y(rng), height(rng));
    const Eigen::Vector3d origin = centre + r * config.position_body_m;
    world.begin_fan(origin, reach);
    for (int b = 0; b < scanner.beam_count(); ++b) {
      const Eigen::Vector3d d = r * scanner.beam_direction(b);
      const double fan = world.fan_distance_m(d);
      const double direct = world.ray_distance_m(origin, origin + d * reach);
      // The fan is the direct ray with fewer obstacles to test: the same distance.
      EXPECT_NEAR(fan, direct, 1e-9) << "pose " << p << " beam " << b;
      compare(c, fan, world.bullet_ray_distance_m(origin, origin + d * reach));
    }
  }
  return c;
}

TEST(WorldRays, AnalyticRaysAgreeWithBulletInTheWarehouse) {
  Scene s(warehouse());
  expect_agreement(random_rays(s.world, s.description, 41, 20000), 4, "warehouse");
}

TEST(WorldRays, AnalyticRaysAgreeWithBulletOnYawedBoxes) {
  Scene s(yawed_boxes());
  expect_agreement(random_rays(s.world, s.description, 42, 20000), 10, "yawed boxes");
}

TEST(WorldRays, LaserScansAgreeWithBulletFromRandomPoses) {
  for (WorldDescription w : {warehouse(), yawed_boxes()}) {
    Scene s(std::move(w));
    expect_agreement(random_scans(s.world, s.description, 43, 200), 10, s.description.source);
  }
}

TEST(WorldRays, TheComparisonSeesABoxTurnedByOneDegree) {
  // Analytic rays of a world whose box a is turned by 1 degree against Bullet's rays of the
  // true world: the comparison above must fail then.
  Scene truth(yawed_boxes());
  Scene turned(yawed_boxes(1.0));
  std::mt19937_64 rays(44);
  std::uniform_real_distribution<double> x(0.0, 40.0);
  std::uniform_real_distribution<double> y(0.0, 40.0);
  std::uniform_real_distribution<double> z(0.02, 1.0);
  std::normal_distribution<double> dir(0.0, 1.0);
  Comparison c;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d from(x(rays), y(rays), z(rays));
    const Eigen::Vector3d d = Eigen::Vector3d(dir(rays), dir(rays), 0.0).normalized();
    compare(c, turned.world.ray_distance_m(from, from + d * 12.0), truth.world.bullet_ray_distance_m(from, from + d * 12.0));
  }
  EXPECT_TRUE(c.hit_disagreements > 0 || c.max_error_m > kToleranceM)
      << c.hit_disagreements << " disagreements, " << c.max_error_m << " m";
}

TEST(WorldRays, RayFromInsideABoxHitsItsFarSideAndTheFloorFromBelow) {
  // As Bullet's two-sided triangles: from the centre of box a (2.0 x 0.8 x 1.0 at yaw 15
  // degrees), along its long axis, the far face is 1.0 m away; a ray from below the floor
  // upwards meets the plane.
  Scene s(yawed_boxes());
  const World& world = s.world;
  const double yaw = 15.0 * std::numbers::pi / 180;
  const Eigen::Vector3d centre(15, 20, 0.5);
  const Eigen::Vector3d along(std::cos(yaw), std::sin(yaw), 0.0);
  EXPECT_NEAR(world.ray_distance_m(centre, centre + along * 5.0), 1.0, 1e-12);
  EXPECT_NEAR(world.bullet_ray_distance_m(centre, centre + along * 5.0), 1.0, kToleranceM);
  const Eigen::Vector3d below(5, 5, -0.5);
  EXPECT_NEAR(world.ray_distance_m(below, below + Eigen::Vector3d(0, 0, 2)), 0.5, 1e-12);
  EXPECT_LT(world.ray_distance_m(below, below + Eigen::Vector3d(0, 0, 2), false), 0.0);
  EXPECT_LT(world.ray_distance_m(below, below + Eigen::Vector3d(0, 0, -2)), 0.0);
}

}  // namespace
}  // namespace hil::plant
