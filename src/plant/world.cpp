#include "plant/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <btBulletDynamicsCommon.h>
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <LinearMath/btTransformUtil.h>

#include "plant/bullet_convert.hpp"
#include "plant/wheels.hpp"

namespace hil::plant {

namespace {
// Collision groups: which objects rays and the chassis see.
constexpr int kFloorGroup = 1 << 6;
constexpr int kObstacleGroup = 1 << 7;
constexpr int kChassisGroup = 1 << 8;
constexpr int kRayGroup = 1 << 9;  // broadphase ray tests, if any
}  // namespace

struct World::Bullet {
  // One moving body meets a handful of static ones: small pools (Bullet falls back to the
  // heap beyond them) instead of the default 4096 entries each, which cost more to set up
  // than a scenario's whole collision detection.
  static btDefaultCollisionConstructionInfo pools() {
    btDefaultCollisionConstructionInfo info;
    info.m_defaultMaxPersistentManifoldPoolSize = 64;
    info.m_defaultMaxCollisionAlgorithmPoolSize = 64;
    return info;
  }
  btDefaultCollisionConfiguration config{pools()};
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::vector<std::unique_ptr<btTriangleMesh>> meshes;  // before shapes: outlives them
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btDefaultMotionState>> motion_states;
  std::vector<std::unique_ptr<btRigidBody>> statics;
  std::unique_ptr<btRigidBody> chassis;
  // Rough areas: height fields outside the dynamics world (only the wheels' rays test
  // them, so they cost nothing on smooth floor). Heights before shapes: outlive them.
  std::vector<std::vector<float>> rough_heights;
  std::vector<std::unique_ptr<btCollisionShape>> rough_shapes;
  std::vector<std::unique_ptr<btCollisionObject>> rough_objects;
  btCollisionObject* floor = nullptr;
  // Sensor rays test the obstacles directly: a slab test against each obstacle's
  // bounding box, then the exact test against the box the ray enters before its closest
  // hit so far: analytically against the oriented box in its own frame (ray_distance_m),
  // or Bullet's ray test against its triangle mesh (bullet_ray_distance_m, the reference).
  // For the few dozen obstacles of a floor this is cheaper than a broadphase walk or one
  // BVH over all of them.
  struct RayTarget {
    Eigen::Vector3d min_m;     // bounding box in the world frame, exact
    Eigen::Vector3d max_m;
    Eigen::Vector3d centre_m;  // the box: centre, half sizes, yaw about z
    Eigen::Vector3d half_m;
    double cos_yaw;
    double sin_yaw;
    bool axis_aligned;         // the bounding box is the box
    btRigidBody* body;
  };
  std::vector<RayTarget> ray_targets;
  std::unique_ptr<WheelSets> wheels;

  btRigidBody* add_static(std::unique_ptr<btCollisionShape> shape, const btTransform& tf,
                          int group, int mask) {
    shapes.push_back(std::move(shape));
    motion_states.push_back(std::make_unique<btDefaultMotionState>(tf));
    btRigidBody::btRigidBodyConstructionInfo info(0, motion_states.back().get(),
                                                   shapes.back().get());
    statics.push_back(std::make_unique<btRigidBody>(info));
    world.addRigidBody(statics.back().get(), group, mask);
    return statics.back().get();
  }

  ~Bullet() {
    if (chassis) world.removeRigidBody(chassis.get());
    for (auto& s : statics) world.removeRigidBody(s.get());
  }
};

World::World(const WorldDescription& description, const VehicleParams& vehicle, std::mt19937_64& rng)
    : description_(description), vehicle_(vehicle), b_(std::make_unique<Bullet>()) {
  // Gravity acts at every force sub-step (World::step), with the wheels' forces that
  // balance it; in Bullet's longer step it would come in one lump.
  b_->world.setGravity(btVector3(0, 0, 0));
  // Only the chassis moves: the static objects' bounding boxes are computed once, when
  // they are added, not again every step.
  b_->world.setForceUpdateAllAabbs(false);

  // Floor: the plane z = 0. Obstacles: boxes as triangle meshes. Both because Bullet's
  // ray tests against them are exact ray/triangle intersections, whereas rays against
  // convex shapes (btBoxShape) go through an iterative convex cast with a tolerance of
  // the order of millimetres; the laser must be exact to the millimetre.
  btTransform identity;
  identity.setIdentity();
  b_->floor = b_->add_static(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), bs(0.0)),
                             identity, kFloorGroup, kChassisGroup | kRayGroup);

  for (const Obstacle& o : description_.obstacles) {
    auto mesh = std::make_unique<btTriangleMesh>();
    const btVector3 h = to_bt(o.size_m / 2);
    btVector3 c[8];
    for (int k = 0; k < 8; ++k)
      c[k] = btVector3((k & 1) ? h.x() : -h.x(), (k & 2) ? h.y() : -h.y(), (k & 4) ? h.z() : -h.z());
    // Two triangles per face, outward winding.
    const int faces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                             {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
    btTransform tf;
    tf.setIdentity();
    tf.setOrigin(btVector3(bs(o.center_m.x()), bs(o.center_m.y()), bs(o.size_m.z() / 2)));
    tf.setRotation(btQuaternion(btVector3(0, 0, 1), bs(o.yaw_rad)));
    for (const auto& f : faces) {
      mesh->addTriangle(c[f[0]], c[f[1]], c[f[2]]);
      mesh->addTriangle(c[f[0]], c[f[2]], c[f[3]]);
    }
    auto shape = std::make_unique<btBvhTriangleMeshShape>(mesh.get(), false);
    b_->meshes.push_back(std::move(mesh));
    btRigidBody* body = b_->add_static(std::move(shape), tf, kObstacleGroup, kChassisGroup | kRayGroup);
    Bullet::RayTarget target;
    target.centre_m = Eigen::Vector3d(o.center_m.x(), o.center_m.y(), o.size_m.z() / 2);
    target.half_m = o.size_m / 2;
    target.cos_yaw = std::cos(o.yaw_rad);
    target.sin_yaw = std::sin(o.yaw_rad);
    target.axis_aligned = o.yaw_rad == 0.0;
    const double ex = std::abs(target.cos_yaw) * target.half_m.x() + std::abs(target.sin_yaw) * target.half_m.y();
    const double ey = std::abs(target.sin_yaw) * target.half_m.x() + std::abs(target.cos_yaw) * target.half_m.y();
    target.min_m = target.centre_m - Eigen::Vector3d(ex, ey, target.half_m.z());
    target.max_m = target.centre_m + Eigen::Vector3d(ex, ey, target.half_m.z());
    target.body = body;
    b_->ray_targets.push_back(target);
  }

  // Chassis: a box, inertia from its dimensions; starts with the springs at static load.
  const ChassisParams& c = vehicle_.chassis;
  auto shape = std::make_unique<btBoxShape>(
      btVector3(bs(c.length_m / 2), bs(c.width_m / 2), bs(c.height_m / 2)));
  btVector3 inertia;
  shape->calculateLocalInertia(bs(c.mass_kg), inertia);
  const WheelSetParams& wp = vehicle_.wheels;
  const double static_compression =
      c.mass_kg * 9.81 / (kWheelCount * wp.suspension_stiffness_n_m);
  const double z0 = vehicle_.kinematics.wheel_radius_m + wp.suspension_rest_m -
                    static_compression - wp.hardpoint_z_m;
  btTransform start;
  start.setIdentity();
  start.setOrigin(btVector3(bs(description_.start.x_m), bs(description_.start.y_m), bs(z0)));
  start.setRotation(btQuaternion(btVector3(0, 0, 1), bs(description_.start.yaw_rad)));
  // No motion state: the plant reads the body's transform itself, and Bullet then has
  // nothing to synchronise after each step.
  btRigidBody::btRigidBodyConstructionInfo info(bs(c.mass_kg), nullptr, shape.get(), inertia);
  info.m_startWorldTransform = start;
  info.m_linearDamping = 0;
  info.m_angularDamping = 0;
  info.m_friction = bs(0.5);
  b_->shapes.push_back(std::move(shape));
  b_->chassis = std::make_unique<btRigidBody>(info);
  b_->chassis->setActivationState(DISABLE_DEACTIVATION);
  b_->world.addRigidBody(b_->chassis.get(), kChassisGroup, kFloorGroup | kObstacleGroup);

  // Rough areas: a grid of nodes bump_spacing apart, each node's height drawn uniformly
  // from [0, bump_height] with the run's generator, the border nodes at 0 so that the
  // ground rises out of the floor; Bullet's height field joins the nodes by triangles.
  std::vector<RoughGround> rough;
  for (const RoughArea& a : description_.rough) {
    if (!(a.bump_height_m > 0)) {
      rough.push_back({&a, nullptr});  // flat: only its friction differs
      continue;
    }
    const Eigen::Vector2d size = a.max_m - a.min_m;
    const int nx = std::max(2, static_cast<int>(std::lround(size.x() / a.bump_spacing_m)) + 1);
    const int ny = std::max(2, static_cast<int>(std::lround(size.y() / a.bump_spacing_m)) + 1);
    std::vector<float> h(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0.0F);
    std::uniform_real_distribution<double> bump(0.0, a.bump_height_m);
    for (int j = 1; j + 1 < ny; ++j)
      for (int i = 1; i + 1 < nx; ++i)
        h[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i)] =
            static_cast<float>(bump(rng));
    b_->rough_heights.push_back(std::move(h));
    auto field = std::make_unique<btHeightfieldTerrainShape>(
        nx, ny, b_->rough_heights.back().data(), bs(0.0), bs(a.bump_height_m), 2, false);
    field->setLocalScaling(btVector3(bs(size.x() / (nx - 1)), bs(size.y() / (ny - 1)), bs(1.0)));
    // The shape is centred on its bounding box: heights 0..H sit around H / 2.
    btTransform tf;
    tf.setIdentity();
    const Eigen::Vector2d centre = (a.min_m + a.max_m) / 2;
    tf.setOrigin(btVector3(bs(centre.x()), bs(centre.y()), bs(a.bump_height_m / 2)));
    auto object = std::make_unique<btCollisionObject>();
    object->setCollisionShape(field.get());
    object->setWorldTransform(tf);
    b_->rough_shapes.push_back(std::move(field));
    b_->rough_objects.push_back(std::move(object));
    rough.push_back({&a, b_->rough_objects.back().get()});
  }

  b_->wheels = std::make_unique<WheelSets>(b_->chassis.get(), b_->floor, vehicle_, description_,
                                           std::move(rough));
  b_->wheels->update_contacts();
  position_now_m_ = to_eigen(b_->chassis->getCenterOfMassPosition());
  rotation_now_ = to_eigen(b_->chassis->getCenterOfMassTransform().getBasis());
}

World::~World() = default;

void World::step(std::int64_t dt_ns) {
  btRigidBody& body = *b_->chassis;
  const double dt = static_cast<double>(dt_ns) * 1e-9;
  body.applyCentralImpulse(btVector3(0, 0, bs(-9.81 * vehicle_.chassis.mass_kg * dt)));
  // The pose moves in this sub-step with the velocity after gravity, as Bullet's own
  // step integrates it (velocity first, then the transform, then the actions).
  moved_m_ += to_eigen(body.getLinearVelocity()) * dt;
  turned_rad_ += to_eigen(body.getAngularVelocity()) * dt;
  since_chassis_step_ns_ += dt_ns;
  const double since = static_cast<double>(since_chassis_step_ns_) * 1e-9;
  if (since_chassis_step_ns_ >= vehicle_.steps.chassis_step_ns) {
    // Bullet's step over the sub-steps since its last: with their mean velocities its
    // integration moves the chassis by exactly what they moved it; the contacts' impulses
    // it adds are kept on the velocities of the last sub-step.
    const btVector3 v_end = body.getLinearVelocity();
    const btVector3 w_end = body.getAngularVelocity();
    const btVector3 v_mean = to_bt(moved_m_ / since);
    const btVector3 w_mean = to_bt(turned_rad_ / since);
    body.setLinearVelocity(v_mean);
    body.setAngularVelocity(w_mean);
    b_->world.stepSimulation(bs(since), 0, bs(since));
    body.setLinearVelocity(v_end + (body.getLinearVelocity() - v_mean));
    body.setAngularVelocity(w_end + (body.getAngularVelocity() - w_mean));
    collision_ = detect_collision();
    since_chassis_step_ns_ = 0;
    moved_m_.setZero();
    turned_rad_.setZero();
    ++chassis_steps_;
    b_->wheels->update_contacts();
    position_now_m_ = to_eigen(body.getCenterOfMassPosition());
    rotation_now_ = to_eigen(body.getCenterOfMassTransform().getBasis());
  } else {
    btTransform now;
    btTransformUtil::integrateTransform(body.getCenterOfMassTransform(), to_bt(moved_m_ / since),
                                        to_bt(turned_rad_ / since), bs(since), now);
    position_now_m_ = to_eigen(now.getOrigin());
    rotation_now_ = to_eigen(now.getBasis());
  }
  b_->wheels->apply_forces(dt);
}

bool World::detect_collision() const {
  btDispatcher* d = b_->world.getDispatcher();
  const int count = d->getNumManifolds();
  for (int i = 0; i < count; ++i) {
    const btPersistentManifold* m = d->getManifoldByIndexInternal(i);
    const btCollisionObject* a = m->getBody0();
    const btCollisionObject* b = m->getBody1();
    const btCollisionObject* other = a == b_->chassis.get() ? b : (b == b_->chassis.get() ? a : nullptr);
    if (other == nullptr) continue;
    if ((other->getBroadphaseHandle()->m_collisionFilterGroup & kObstacleGroup) == 0) continue;
    for (int k = 0; k < m->getNumContacts(); ++k) {
      if (m->getContactPoint(k).getDistance() < bs(0.001)) return true;
    }
  }
  return false;
}

std::array<WheelState, kWheelCount>& World::wheels() { return b_->wheels->state; }
const std::array<WheelState, kWheelCount>& World::wheels() const { return b_->wheels->state; }

Eigen::Vector3d World::position_m() const { return position_now_m_; }
Eigen::Matrix3d World::rotation() const { return rotation_now_; }
Eigen::Vector3d World::linear_velocity_m_s() const {
  return to_eigen(b_->chassis->getLinearVelocity());
}
Eigen::Vector3d World::angular_velocity_rad_s() const {
  return to_eigen(b_->chassis->getAngularVelocity());
}
double World::yaw_rad() const {
  const Eigen::Matrix3d r = rotation();
  return std::atan2(r(1, 0), r(0, 0));
}

namespace {

// Entry fraction of the ray from + t dir (t in [0, leave]) into the axis-aligned box
// [lo, hi], or a value above `leave` when it misses or enters only beyond it.
double slab_enter(const Eigen::Vector3d& from, const Eigen::Vector3d& dir, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi, double leave) {
  double enter = 0.0;
  for (int k = 0; k < 3 && enter <= leave; ++k) {
    if (std::abs(dir[k]) < 1e-12) {
      if (from[k] < lo[k] || from[k] > hi[k]) return 2.0;
      continue;
    }
    double t0 = (lo[k] - from[k]) / dir[k];
    double t1 = (hi[k] - from[k]) / dir[k];
    if (t0 > t1) std::swap(t0, t1);
    enter = std::max(enter, t0);
    leave = std::min(leave, t1);
  }
  return enter <= leave ? enter : 2.0;
}

// First crossing of the box's surface by the ray o + t d (box frame, centred, half sizes
// h): the entry when o is outside, the exit when inside (two-sided faces); negative when
// the line misses the box, the box lies behind, or the crossing lies beyond `limit`.
double box_surface_fraction(const double o[3], const double d[3], const Eigen::Vector3d& h, double limit) {
  double near = -std::numeric_limits<double>::infinity();
  double far = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < -h[k] || o[k] > h[k]) return -1.0;
      continue;
    }
    double t0 = (-h[k] - o[k]) / d[k];
    double t1 = (h[k] - o[k]) / d[k];
    if (t0 > t1) std::swap(t0, t1);
    near = std::max(near, t0);
    far = std::min(far, t1);
    if (near > far || near > limit) return -1.0;
  }
  const double t = near >= 0 ? near : far;
  return t <= limit ? t : -1.0;
}

// Crossing of the plane z = 0 by from + t dir with t in [0, limit], or negative.
double floor_fraction(double from_z, double dir_z, double limit) {
  if (dir_z == 0.0) return -1.0;
  const double t = -from_z / dir_z;
  return t >= 0 && t <= limit ? t : -1.0;
}

}  // namespace

double World::ray_distance_m(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                             bool include_floor) const {
  const Eigen::Vector3d dir = to - from;
  double best = 1.0;  // fraction of the ray of the closest hit so far
  bool hit = false;
  // The floor is the plane z = 0 (two-sided, as Bullet's): a ray that stays above it
  // cannot hit it.
  if (include_floor) {
    const double t = floor_fraction(from.z(), dir.z(), best);
    if (t >= 0) {
      best = t;
      hit = true;
    }
  }
  for (const auto& target : b_->ray_targets) {
    const double enter = slab_enter(from, dir, target.min_m, target.max_m, best);
    if (enter > best) continue;
    double t = enter;
    if (!target.axis_aligned || enter == 0.0) {
      // In the box's frame: rotate by -yaw about z around its centre.
      const Eigen::Vector3d rel = from - target.centre_m;
      const double c = target.cos_yaw;
      const double s = target.sin_yaw;
      const double o[3] = {c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y(), rel.z()};
      const double d[3] = {c * dir.x() + s * dir.y(), -s * dir.x() + c * dir.y(), dir.z()};
      t = box_surface_fraction(o, d, target.half_m, best);
    }
    if (t >= 0) {
      best = t;
      hit = true;
    }
  }
  return hit ? best * dir.norm() : -1.0;
}

void World::begin_fan(const Eigen::Vector3d& origin, double reach_m, bool include_floor) {
  fan_origin_ = origin;
  fan_reach_m_ = reach_m;
  fan_floor_ = include_floor;
  fan_.clear();
  for (std::size_t i = 0; i < b_->ray_targets.size(); ++i) {
    const auto& target = b_->ray_targets[i];
    // Squared distance from the origin to the bounding box.
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double gap = std::max({target.min_m[k] - origin[k], 0.0, origin[k] - target.max_m[k]});
      d2 += gap * gap;
    }
    if (d2 > reach_m * reach_m) continue;
    const Eigen::Vector3d rel = origin - target.centre_m;
    const double c = target.cos_yaw;
    const double s = target.sin_yaw;
    FanTarget f{i, {c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y(), rel.z()}, true, {0, 0}, {0, 0}};
    // The footprint's corners as seen from the origin: the wedge between the one furthest
    // to the right and the one furthest to the left. The origin is outside the (convex)
    // footprint, so every corner lies in one open half-plane and "b is counter-clockwise
    // of a" (cross(a, b) > 0) orders them.
    const double hx = target.half_m.x();
    const double hy = target.half_m.y();
    if (std::abs(f.origin_local[0]) > hx || std::abs(f.origin_local[1]) > hy) {
      double right[2] = {0, 0};
      double left[2] = {0, 0};
      for (int k = 0; k < 4; ++k) {
        const double lx = (k & 1) ? hx : -hx;
        const double ly = (k & 2) ? hy : -hy;
        const double e[2] = {c * lx - s * ly - rel.x(), s * lx + c * ly - rel.y()};
        if (k == 0 || right[0] * e[1] - right[1] * e[0] < 0) {
          right[0] = e[0];
          right[1] = e[1];
        }
        if (k == 0 || left[0] * e[1] - left[1] * e[0] > 0) {
          left[0] = e[0];
          left[1] = e[1];
        }
      }
      const double nr = std::sqrt(right[0] * right[0] + right[1] * right[1]);
      const double nl = std::sqrt(left[0] * left[0] + left[1] * left[1]);
      f.right[0] = right[0] / nr;
      f.right[1] = right[1] / nr;
      f.left[0] = left[0] / nl;
      f.left[1] = left[1] / nl;
      f.everywhere = false;
    }
    fan_.push_back(f);
  }
}

double World::fan_distance_m(const Eigen::Vector3d& dir) const {
  double best = fan_reach_m_;  // metres: dir is a unit vector
  bool hit = false;
  if (fan_floor_) {
    const double t = floor_fraction(fan_origin_.z(), dir.z(), best);
    if (t >= 0) {
      best = t;
      hit = true;
    }
  }
  // A direction inside the wedge is left of its right edge and right of its left edge;
  // the margin keeps rounding from dropping a ray along an edge.
  constexpr double kEdge = -1e-9;
  for (const FanTarget& f : fan_) {
    if (!f.everywhere && (f.right[0] * dir.y() - f.right[1] * dir.x() < kEdge ||
                          dir.x() * f.left[1] - dir.y() * f.left[0] < kEdge))
      continue;
    const auto& target = b_->ray_targets[f.target];
    const double c = target.cos_yaw;
    const double s = target.sin_yaw;
    const double d[3] = {c * dir.x() + s * dir.y(), -s * dir.x() + c * dir.y(), dir.z()};
    const double t = box_surface_fraction(f.origin_local, d, target.half_m, best);
    if (t >= 0) {
      best = t;
      hit = true;
    }
  }
  return hit ? best : -1.0;
}

double World::bullet_ray_distance_m(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                    bool include_floor) const {
  const btVector3 f = to_bt(from);
  const btVector3 t = to_bt(to);
  btTransform from_tf;
  from_tf.setIdentity();
  from_tf.setOrigin(f);
  btTransform to_tf;
  to_tf.setIdentity();
  to_tf.setOrigin(t);
  // The callback keeps the closest hit over all calls (m_closestHitFraction shrinks).
  btCollisionWorld::ClosestRayResultCallback hit(f, t);
  if (include_floor && (from.z() <= 0 || to.z() <= 0))
    btCollisionWorld::rayTestSingle(from_tf, to_tf, b_->floor, b_->floor->getCollisionShape(),
                                    b_->floor->getWorldTransform(), hit);
  const Eigen::Vector3d dir = to - from;
  for (const auto& target : b_->ray_targets) {
    if (slab_enter(from, dir, target.min_m, target.max_m, static_cast<double>(hit.m_closestHitFraction)) >
        static_cast<double>(hit.m_closestHitFraction))
      continue;
    btCollisionWorld::rayTestSingle(from_tf, to_tf, target.body, target.body->getCollisionShape(),
                                    target.body->getWorldTransform(), hit);
  }
  if (!hit.hasHit()) return -1.0;
  return static_cast<double>(hit.m_closestHitFraction) * (to - from).norm();
}

btDiscreteDynamicsWorld& World::bullet() { return b_->world; }

}  // namespace hil::plant
