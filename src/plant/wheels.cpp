#include "plant/wheels.hpp"

#include <algorithm>
#include <cmath>

#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <BulletCollision/CollisionShapes/btConcaveShape.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>
#include <BulletCollision/NarrowPhaseCollision/btRaycastCallback.h>

#include "plant/bullet_convert.hpp"

namespace hil::plant {

void floor_ray_test(const btCollisionObject& floor, const btVector3& from, const btVector3& to,
                    btCollisionWorld::ClosestRayResultCallback& hit) {
  // The plane's two triangles around the ray's bounding box, and Bullet's ray test
  // against each; a hit is recorded as the closest-hit callback records one.
  struct Closest final : btTriangleRaycastCallback {
    Closest(const btVector3& f, const btVector3& t, unsigned flags) : btTriangleRaycastCallback(f, t, flags) {}
    btScalar reportHit(const btVector3& normal, btScalar fraction, int, int) override {
      hit_normal = normal;
      return fraction;
    }
    btVector3 hit_normal{0, 0, 0};
  };
  Closest rcb(from, to, hit.m_flags);
  rcb.m_hitFraction = hit.m_closestHitFraction;
  btVector3 lo = from;
  lo.setMin(to);
  btVector3 hi = from;
  hi.setMax(to);
  static_cast<const btConcaveShape*>(floor.getCollisionShape())->processAllTriangles(&rcb, lo, hi);
  if (rcb.m_hitFraction < hit.m_closestHitFraction) {
    hit.m_closestHitFraction = rcb.m_hitFraction;
    hit.m_collisionObject = &floor;
    hit.m_hitNormalWorld = floor.getWorldTransform().getBasis() * rcb.hit_normal;  // as Bullet turns it
    hit.m_hitPointWorld.setInterpolate3(hit.m_rayFromWorld, hit.m_rayToWorld, rcb.m_hitFraction);
  }
}

double smooth_sign(double x) {
  const double e = std::exp(-2.0 * std::abs(x));
  return std::copysign((1.0 - e) / (1.0 + e), x);
}

WheelSets::WheelSets(btRigidBody* chassis, const btCollisionObject* floor,
                     const VehicleParams& vehicle, const WorldDescription& world,
                     std::vector<RoughGround> rough)
    : chassis_(chassis), v_(vehicle), floor_(floor), world_(&world), rough_(std::move(rough)) {
  const MecanumKinematics k(vehicle.kinematics);
  for (int n = 0; n < kWheelCount; ++n) {
    const Eigen::Vector2d p = k.wheel_position_m(n);
    hardpoint_body_[n] = btVector3(bs(p.x()), bs(p.y()), bs(vehicle.wheels.hardpoint_z_m));
  }
}

void WheelSets::update_contacts() {
  const WheelSetParams& wp = v_.wheels;
  const double ray_len = wp.suspension_rest_m + v_.kinematics.wheel_radius_m;
  const btTransform& tf = chassis_->getCenterOfMassTransform();
  const btVector3 down = tf.getBasis() * btVector3(0, 0, -1);
  const btVector3 fwd = tf.getBasis() * btVector3(1, 0, 0);
  for (int n = 0; n < kWheelCount; ++n) {
    Contact& c = contact_[n];
    const btVector3 from = tf * hardpoint_body_[n];
    const btVector3 to = from + down * bs(ray_len);
    btCollisionWorld::ClosestRayResultCallback hit(from, to);
    btTransform from_tf(btMatrix3x3::getIdentity(), from);
    btTransform to_tf(btMatrix3x3::getIdentity(), to);
    floor_ray_test(*floor_, from, to, hit);
    // Rough ground: the same callback keeps the closer hit, the bumps above the plane.
    for (const RoughGround& g : rough_) {
      if (g.ground == nullptr || !g.area->contains(static_cast<double>(to.x()), static_cast<double>(to.y())))
        continue;
      btCollisionWorld::rayTestSingle(from_tf, to_tf, const_cast<btCollisionObject*>(g.ground),
                                      g.ground->getCollisionShape(), g.ground->getWorldTransform(), hit);
    }
    c.hit = hit.hasHit();
    c.carried_m = 0.0;
    if (!c.hit) continue;
    const double dist = static_cast<double>(hit.m_closestHitFraction) * ray_len;
    const btVector3 contact = hit.m_hitPointWorld;
    c.compression_m = ray_len - dist;
    c.normal = hit.m_hitNormalWorld.normalized();
    c.rel = contact - chassis_->getCenterOfMassPosition();
    c.fwd = fwd;
    const double x = static_cast<double>(contact.x());
    const double y = static_cast<double>(contact.y());
    c.mu = world_->friction_at(x, y);
    c.rough = rough_.empty() ? nullptr : world_->rough_at(x, y);
  }
  fresh_ = true;
}

void WheelSets::apply_forces(double dt) {
  const btScalar dt_bt = bs(dt);
  const WheelSetParams& wp = v_.wheels;
  const double r = v_.kinematics.wheel_radius_m;
  const double inv_sqrt2 = 1.0 / std::sqrt(2.0);

  // The chassis moved since the rays by the velocity it has now (the chassis step
  // integrates its pose with the velocities of its sub-steps): carry each compression
  // forward by the contact's velocity along its normal, before any impulse of this
  // sub-step changes that velocity.
  if (!fresh_) {
    for (Contact& c : contact_) {
      if (c.hit) c.carried_m -= static_cast<double>(chassis_->getVelocityInLocalPoint(c.rel).dot(c.normal)) * dt;
    }
  }
  fresh_ = false;

  for (int n = 0; n < kWheelCount; ++n) {
    WheelState& w = state[n];
    const Contact& c = contact_[n];
    // Pneumatic switch: the cylinder moves at a constant rate; the set that is more than
    // half way down carries the vehicle.
    const double target = w.target_mode == WheelMode::kNormal ? 1.0 : 0.0;
    const double step = dt / std::max(wp.switch_time_s, 1e-9);
    w.mode_position = w.mode_position < target ? std::min(target, w.mode_position + step)
                                               : std::max(target, w.mode_position - step);
    const bool mecanum = w.mode_position < 0.5;
    const double inertia = wp.wheel_inertia_kg_m2 + w.extra_inertia_kg_m2;

    const double reach = c.compression_m + c.carried_m;  // the spring's compression now
    w.in_contact = c.hit && reach >= 0.0;
    w.on_rough = false;
    w.normal_force_n = 0.0;
    w.slip_m_s = 0.0;
    if (!w.in_contact) {  // wheel in the air: spins under its own torque
      w.rate_rad_s += dt * w.drive_torque_nm / inertia;
      continue;
    }
    const btVector3& normal = c.normal;
    const btVector3 vel = chassis_->getVelocityInLocalPoint(c.rel);

    const double compression = std::min(reach, wp.suspension_travel_m);
    const double compression_rate = -static_cast<double>(vel.dot(normal));
    const double fn = std::max(0.0, wp.suspension_stiffness_n_m * compression +
                                        wp.suspension_damping_n_s_m * compression_rate);
    w.normal_force_n = fn;
    const double mu = c.mu;
    w.friction = mu;
    const double limit = mu * fn;
    const RoughArea* rough = c.rough;
    w.on_rough = rough != nullptr;
    const double roller_friction = rough ? rough->roller_friction : wp.roller_friction;
    const double rolling_resistance = rough ? rough->rolling_resistance : wp.rolling_resistance;

    // Ground-plane directions at the contact.
    btVector3 ef = c.fwd - normal * c.fwd.dot(normal);
    ef.normalize();
    const btVector3 el = normal.cross(ef);
    // Traction direction u, its forward cosine k_c, and the free direction p.
    btVector3 u = ef;
    btVector3 p = el;
    double cu = 1.0;
    if (mecanum) {
      const double sigma = kRollerSign[n];
      u = (ef + el * bs(sigma)) * bs(inv_sqrt2);
      p = (el - ef * bs(sigma)) * bs(inv_sqrt2);
      cu = inv_sqrt2;
    }
    const double vu = static_cast<double>(vel.dot(u));
    const double vp = static_cast<double>(vel.dot(p));
    // Stiff region of the regularised Coulomb law: F = -k s with k = mu N / slip_ref.
    const double k = limit / wp.slip_ref_m_s;
    // Rolling resistance opposes the wheel's turning (smoothly through zero: tanh of
    // rate / 0.5 rad/s).
    const double rr = rolling_resistance * fn * r * smooth_sign(w.rate_rad_s / 0.5);
    const double tau = w.drive_torque_nm - rr;
    // Implicit: J w' = J w + dt (tau - r c F), F = k (c r w' - vu).
    double rate = (inertia * w.rate_rad_s + dt * tau + dt * r * cu * k * vu) /
                  (inertia + dt * k * cu * cu * r * r);
    double fu = k * (cu * r * rate - vu);
    // Across the traction direction: lateral grip (normal) or the rollers' friction.
    const double kp = mecanum ? (roller_friction * fn / wp.slip_ref_m_s) : k;
    const double fp_limit = mecanum ? roller_friction * fn : limit;
    double fp = std::clamp(-kp * vp, -fp_limit, fp_limit);
    // Friction circle: |(fu, fp)| <= mu N.
    const double mag = std::sqrt(fu * fu + fp * fp);
    if (mag > limit && mag > 0.0) {
      const double scale = limit / mag;
      fu *= scale;
      fp *= scale;
      rate = w.rate_rad_s + dt * (tau - r * cu * fu) / inertia;
    }
    w.rate_rad_s = rate;
    w.slip_m_s = vu - cu * r * rate;

    const btVector3 force = normal * bs(fn) + u * bs(fu) + p * bs(fp);
    chassis_->applyImpulse(force * dt_bt, c.rel);
  }
}

}  // namespace hil::plant
