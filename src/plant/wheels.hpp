#pragma once
// The four wheel sets, in the manner of btRaycastVehicle but on two rates (docs/plant.md,
// "Two rates"):
//  - geometry, at the chassis step (after each Bullet step): one ray per wheel from its
//    hardpoint down the chassis -z axis gives the contact point, its normal, the spring
//    compression, the floor's mu and the rough area under it (update_contacts);
//  - forces, at every force sub-step (apply_forces): the pneumatic switch, the spring
//    (its compression carried forward from the ray by the contact's own velocity along
//    the normal), the damper, the tyre/roller friction and the wheel spin, applied to
//    the chassis as impulses at the contact points, so that its velocity, which these
//    stiff forces act on, changes at every sub-step.
// The friction model per wheel:
//   Mecanum: traction only along the axis of the roller in contact, d_n (the roller turns
//     freely about that axis, so motion across it is free up to a small roller friction).
//     Slip along d_n: s = v_contact . d_n - r w (d_n . forward).
//   Normal: longitudinal slip v . forward - r w, lateral slip v . left (grip).
// Forces are regularised Coulomb: -mu N clamp(s / slip_ref), inside a friction circle of
// radius mu N, mu from the floor patch under the contact. On a rough area the ray also
// tests the area's height field (the wheel rides over its bumps, the contact normal
// tilts with them), and the area's roller friction and rolling resistance apply: grit
// that hinders the rollers resists the Mecanum wheel's motion across d_n. The wheel spin
// is integrated implicitly together with its traction force (stiff otherwise).

#include <array>
#include <vector>

#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <LinearMath/btVector3.h>

#include "plant/world.hpp"

class btRigidBody;
class btCollisionObject;

namespace hil::plant {

/// A rough area and its height field (nullptr when its bumps are 0 m high).
struct RoughGround {
  const RoughArea* area;
  const btCollisionObject* ground;
};

/// A suspension ray against the floor plane, `floor` a btStaticPlaneShape object at the
/// identity transform: what btCollisionWorld::rayTestSingle gives, to the bit (Bullet's
/// own plane triangles and triangle ray test, called directly, without its per-call set-up
/// of wrappers and transforms), recorded into `hit` as ClosestRayResultCallback records
/// it. tests/plant/test_wheels.cpp compares the two.
void floor_ray_test(const btCollisionObject& floor, const btVector3& from, const btVector3& to,
                    btCollisionWorld::ClosestRayResultCallback& hit);

/// tanh(x) as (1 - e) / (1 + e) with e = exp(-2 |x|): within 2.3e-16 of std::tanh, at
/// half its cost (glibc's tanh goes through expm1). The rolling resistance's turn
/// through zero, for every wheel at every force sub-step.
double smooth_sign(double x);

class WheelSets {
 public:
  /// `floor` is the ground the suspension rays test (directly, without the broadphase);
  /// `rough` the rough areas' height fields, tested where a ray ends inside their area.
  WheelSets(btRigidBody* chassis, const btCollisionObject* floor, const VehicleParams& vehicle,
            const WorldDescription& world, std::vector<RoughGround> rough);

  /// The suspension rays from the chassis' present transform.
  void update_contacts();
  /// One force sub-step of dt_s (see the header comment).
  void apply_forces(double dt_s);

  std::array<WheelState, kWheelCount> state{};

 private:
  /// What a suspension ray found, kept until the next update_contacts.
  struct Contact {
    bool hit = false;
    btVector3 rel{0, 0, 0};     // contact point relative to the chassis' centre of mass
    btVector3 normal{0, 0, 1};
    btVector3 fwd{1, 0, 0};     // the chassis' forward axis (world frame) at the ray
    double compression_m = 0.0;  // at the ray, before the travel limit
    double carried_m = 0.0;      // compression gained since, from the contact's velocity
    double mu = 0.0;
    const RoughArea* rough = nullptr;
  };

  btRigidBody* chassis_;
  VehicleParams v_;
  const btCollisionObject* floor_;
  const WorldDescription* world_;
  std::vector<RoughGround> rough_;
  std::array<btVector3, kWheelCount> hardpoint_body_;
  std::array<Contact, kWheelCount> contact_{};
  bool fresh_ = true;  // no force sub-step since the rays
};

}  // namespace hil::plant
