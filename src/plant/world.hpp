#pragma once
// The Bullet scene: floor (friction per patch from the world file), rough areas (a height
// field each, which only the wheels touch), static obstacles, the chassis rigid body and
// its four wheel sets (WheelSets, wheels.hpp), which cast a ray per wheel for the
// suspension and apply the Mecanum or normal-wheel friction forces; why this model:
// docs/plant.md. Two rates: Bullet steps the chassis (pose, contacts with obstacles, the
// suspension rays) every StepParams::chassis_step_ns; the forces act at every sub-step.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "plant/kinematics.hpp"
#include "plant/world_file.hpp"

class btRigidBody;
class btDiscreteDynamicsWorld;

namespace hil::plant {

class WheelSets;

struct ChassisParams {
  double length_m = 0.80;  // along x
  double width_m = 0.60;   // along y
  double height_m = 0.20;  // along z
  double mass_kg = 60.0;   // inertia from the box: m (b^2 + c^2) / 12 about each axis
};

struct WheelSetParams {
  double wheel_inertia_kg_m2 = 0.005;  // wheel (and hub) about its axle, without motor
  double suspension_rest_m = 0.10;     // spring length at zero load (hardpoint to hub)
  double suspension_travel_m = 0.05;   // maximum compression
  double suspension_stiffness_n_m = 20000.0;
  double suspension_damping_n_s_m = 1500.0;
  double hardpoint_z_m = 0.0;  // hardpoints at this height in the chassis frame (at the COM)
  /// Regularised Coulomb friction: force = -mu N clamp(slip / slip_ref, -1, 1); below
  /// slip_ref the contact behaves like a stiff damper, above it the traction saturates.
  double slip_ref_m_s = 0.05;
  /// Rolling friction of the free rollers (Mecanum) and of the tyre (normal), as a
  /// fraction of the normal force, on smooth floor (a rough area has its own).
  double roller_friction = 0.01;
  double rolling_resistance = 0.005;
  double switch_time_s = 0.4;  // pneumatic cylinder: Mecanum <-> normal wheel
};

/// The plant's two rates (docs/plant.md, "Two rates").
struct StepParams {
  /// Forces: motors, wheel spin, traction, suspension, gravity, encoders, battery and
  /// the laser's beams; a plant step longer than this is split into sub-steps of at most
  /// this length.
  std::int64_t force_step_ns = 1'000'000;
  /// Bullet's step: the chassis' pose integrated with the mean velocity of the sub-steps
  /// since the last one, contacts with obstacles solved, the suspension rays cast. A
  /// multiple of force_step_ns; equal to it steps Bullet at every sub-step (the reference
  /// the longer step is tested against, tests/plant/test_steps.cpp).
  std::int64_t chassis_step_ns = 4'000'000;
};

struct VehicleParams {
  KinematicsParams kinematics;  // wheel positions and radius
  ChassisParams chassis;
  WheelSetParams wheels;
  StepParams steps;
};

enum class WheelMode { kMecanum, kNormal };

/// Per-wheel state the wheel action keeps, readable by the plant.
struct WheelState {
  double rate_rad_s = 0.0;       // wheel spin, positive forward
  double drive_torque_nm = 0.0;  // input: motor torque at the wheel for the next step
  double extra_inertia_kg_m2 = 0.0;  // input: reflected motor rotor inertia
  double mode_position = 0.0;    // 0 = Mecanum set down, 1 = normal set down
  WheelMode target_mode = WheelMode::kMecanum;
  bool in_contact = false;
  double normal_force_n = 0.0;
  double friction = 0.0;         // mu under the wheel
  bool on_rough = false;         // the contact is on a rough area
  double slip_m_s = 0.0;         // traction-direction slip speed (diagnostics)
};

class World {
 public:
  /// `rng` (the run's generator) draws the bump heights of the rough areas; it is used
  /// only here, and not at all when the world has no rough area.
  World(const WorldDescription& description, const VehicleParams& vehicle, std::mt19937_64& rng);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// One force sub-step of dt_ns (at most vehicle.steps.force_step_ns): gravity, then
  /// Bullet's step when chassis_step_ns have passed since the last one (the suspension
  /// rays after it), then the wheels' forces.
  void step(std::int64_t dt_ns);
  /// Bullet steps taken (the chassis' rate, for tests).
  std::int64_t chassis_steps() const { return chassis_steps_; }

  std::array<WheelState, kWheelCount>& wheels();
  const std::array<WheelState, kWheelCount>& wheels() const;

  /// Chassis pose and velocities in the world frame. Between Bullet's steps the pose is
  /// the one its next step integrates to from the sub-steps so far (before contacts).
  Eigen::Vector3d position_m() const;
  Eigen::Matrix3d rotation() const;  // body -> world
  Eigen::Vector3d linear_velocity_m_s() const;
  Eigen::Vector3d angular_velocity_rad_s() const;
  double yaw_rad() const;

  /// Closest hit of a ray against floor and obstacles (not the chassis): distance from
  /// `from` in metres, or a negative value when nothing is hit before `to`. Computed
  /// analytically in double precision: the plane z = 0 and each obstacle as an oriented
  /// box (slab test in its own frame), after a bounding-box test. A ray that starts inside
  /// a box hits its far side, as Bullet's two-sided triangles do.
  double ray_distance_m(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                        bool include_floor = true) const;
  /// Rays from one origin, none longer than `reach_m` (a laser scan's beams of one step):
  /// keeps the obstacles whose bounding box comes within reach, each with the horizontal
  /// wedge from the origin that holds its footprint, for fan_distance_m.
  void begin_fan(const Eigen::Vector3d& origin, double reach_m, bool include_floor = true);
  /// ray_distance_m(origin, origin + dir * reach) of the last begin_fan, `dir` a unit
  /// vector, tested only against the obstacles begin_fan kept whose wedge holds the
  /// ray's horizontal direction (a ray outside it cannot reach the box).
  double fan_distance_m(const Eigen::Vector3d& dir) const;
  /// The same through Bullet's ray tests against the floor plane and the obstacles'
  /// triangle meshes (single precision): the reference the analytic rays are tested
  /// against (tests/plant/test_world.cpp).
  double bullet_ray_distance_m(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                               bool include_floor = true) const;

  /// True when the chassis touched an obstacle during the last step.
  bool chassis_collision() const { return collision_; }

  const WorldDescription& description() const { return description_; }
  const VehicleParams& vehicle() const { return vehicle_; }
  btDiscreteDynamicsWorld& bullet();

 private:
  struct Bullet;
  bool detect_collision() const;

  WorldDescription description_;
  VehicleParams vehicle_;
  std::unique_ptr<Bullet> b_;
  bool collision_ = false;
  // Since Bullet's last step: the time and the sums of the chassis' velocities times the
  // sub-steps' lengths (what its pose moves by).
  std::int64_t since_chassis_step_ns_ = 0;
  Eigen::Vector3d moved_m_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d turned_rad_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d position_now_m_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation_now_ = Eigen::Matrix3d::Identity();
  std::int64_t chassis_steps_ = 0;
  // The fan of begin_fan: origin, reach, and per obstacle within reach its index and the
  // origin in the obstacle's frame.
  struct FanTarget {
    std::size_t target;
    double origin_local[3];
    // The wedge, as its right and left edges (unit, horizontal), or all directions when
    // the origin stands over the footprint.
    bool everywhere;
    double right[2];
    double left[2];
  };
  Eigen::Vector3d fan_origin_ = Eigen::Vector3d::Zero();
  double fan_reach_m_ = 0.0;
  bool fan_floor_ = true;
  std::vector<FanTarget> fan_;
};

}  // namespace hil::plant
