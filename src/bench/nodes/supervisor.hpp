#pragma once
// The supervisory competency every node carries (paper, section 4): who is in charge,
// the mission's task state, motion planning and the paper's fault strategies, as pure
// logic over what the node has heard on the bus. No CAN and no plant in here: the node
// firmware feeds Observations in and sends the Decision's messages out.
//
// Who is in charge (the rule): the lowest-numbered node that is healthy and not booting. A
// node is healthy when its NodeStatus heartbeat was heard within kHeartbeatTimeoutNs and it
// reported itself error-active (a node counts its own controller state instead of a
// heartbeat); booting while its heartbeat says NodeState Boot (the 600 ms it listens after
// a reset, before it may take charge). Every node applies the same rule to the same bus
// traffic, so they agree without an election; when the node in charge falls silent or goes
// error-passive / bus-off, the next one takes over after the timeout. The last TaskState
// message on the bus states the current task and mission step, so the successor resumes
// the mission where it was.
// Handover: a node in charge that hears TASK from a lower-numbered node (within the
// heartbeat timeout) yields at once, whatever its own view of the heartbeats is, so two
// nodes that hear each other never both issue TASK for longer than one supervise cycle.
//
// Fault strategies (paper, section 5):
//   wheel nodes failed      -> command only the healthy wheels with the degraded inverse
//                              (at least two); when the wanted direction is not one the
//                              remaining wheels produce without turning, rotate until the
//                              clean direction points at the goal, then drive (Figure 8);
//   laser node failed       -> the ultrasonic node is the obstacle sensor;
//   both failed             -> stop until either recovers;
//   inertial node failed    -> RF-wire guidance only: follow the wire inside its area;
//   slip detected           -> slow down (kSlipSpeedFactor) and keep going to leave the patch;
//   low battery             -> abandon the mission and home to the charger along the wire;
//   rough floor             -> lower the normal wheels: stop while the cylinders move
//                              (kWheelSwitchNs), then forward and turning only; a move the
//                              plan wants sideways is re-planned as a turn towards it and
//                              forward once it lies within the turn's reach (the forward
//                              speed falls with the cosine of the angle off the nose, and
//                              is zero beyond 90 degrees); on smooth floor again, stop,
//                              raise them, and hold the heading the vehicle has then;
//   inertial node failed in a world with rough areas -> nothing on the bus can tell rough
//                              floor from smooth (the vibration and the encoder/IMU
//                              comparison are the inertial node's), so the normal wheels
//                              stay down for as long as it is down (RF-wire guidance needs
//                              only forward and turning).
//
// Conventions as the plant's (docs/plant.md): body x forward, y left, yaw counter-
// clockwise; wheels 1..4 = front-left, front-right, rear-left, rear-right.

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "bench/nodes/mission.hpp"
#include "can/frame.hpp"

namespace hil::bench {

inline constexpr TimeNs kHeartbeatTimeoutNs = 600'000'000;  // 3 missed 200 ms heartbeats
inline constexpr TimeNs kSensorTimeoutNs = 500'000'000;     // sensor data older is stale
inline constexpr double kSlipSpeedFactor = 0.4;
inline constexpr double kStopDistanceM = 0.45;   // obstacle this close ahead: stop
inline constexpr double kSlowDistanceM = 1.2;    // obstacle this close ahead: slow down
inline constexpr double kAlignToleranceRad = 0.12;  // rotate-then-drive alignment
/// Standing still while the wheel sets change: the plant's cylinders take 0.4 s.
inline constexpr TimeNs kWheelSwitchNs = 600'000'000;

/// Node liveness as seen by one node: last heartbeat per node and its reported state.
class HealthTracker {
 public:
  explicit HealthTracker(int self) : self_(self) {}
  /// A NodeStatus heartbeat from `node` (1..8); `error_active` as it reported.
  void heard(int node, TimeNs t_ns, bool error_active, bool booting = false);
  /// This node's own controller state.
  void self_state(bool error_active) { self_active_ = error_active; }
  bool healthy(int node, TimeNs now_ns) const;
  std::array<bool, kNodeCount> healthy_all(TimeNs now_ns) const;
  /// Nodes still listening after a boot: their heartbeat says NodeState Boot and the first
  /// Boot heartbeat of this boot is less than kBootCandidateNs old. Not eligible to lead.
  std::array<bool, kNodeCount> booting_all(TimeNs now_ns) const;
  int self() const { return self_; }

 private:
  int self_;
  bool self_active_ = true;
  std::array<std::optional<TimeNs>, kNodeCount> last_{};
  std::array<bool, kNodeCount> active_{};
  std::array<std::optional<TimeNs>, kNodeCount> boot_since_{};  // first Boot heartbeat
};

/// A booting node listens kHeartbeatTimeoutNs, and its first heartbeat comes at most one
/// heartbeat period (200 ms) after the boot: from its first Boot heartbeat plus this it may
/// already be in charge, so the others count it as a candidate (no node takes charge for
/// a moment when all boot together; a higher node stops no later than the lower one starts).
inline constexpr TimeNs kBootCandidateNs = kHeartbeatTimeoutNs - 200'000'000;

/// The rule: lowest-numbered healthy node that is not booting, or 0 if none is.
int node_in_charge(const std::array<bool, kNodeCount>& healthy,
                   const std::array<bool, kNodeCount>& booting = {});

/// The handover rule on top of node_in_charge(): a node the rule puts in charge acts on it
/// (issues TASK and wheel commands) only when it is not still listening after its own boot
/// (`now_ns` < `listen_until_ns`) and no lower-numbered node issued TASK within
/// kHeartbeatTimeoutNs (`lower_task_ns`: the last such TASK heard, -1 none): it yields to
/// that node at once, whatever its own view of the heartbeats is.
bool acts_in_charge(bool in_charge, TimeNs now_ns, TimeNs listen_until_ns, TimeNs lower_task_ns);

enum class ObstacleSource : std::uint8_t { laser, ultrasonic, none };
ObstacleSource choose_obstacle_sensor(bool laser_ok, bool ultrasonic_ok);
const char* to_string(ObstacleSource s);

enum class Guidance : std::uint8_t { inertial, rf_wire, none };
Guidance choose_guidance(bool inertial_ok, bool rf_ok);
const char* to_string(Guidance g);

/// The 4x3 wheel Jacobian (wheel rate rad/s = J * body twist), as the plant defines it.
using WheelJacobian = Eigen::Matrix<double, 4, 3>;
WheelJacobian mecanum_jacobian(double half_wheelbase_m, double half_track_m,
                               double wheel_radius_m);

enum class MotionPhase : std::uint8_t { drive, rotate, stopped };
const char* to_string(MotionPhase p);

struct WheelPlan {
  std::array<double, 4> rate_rad_s{};  // failed wheels: 0 and not commanded
  std::array<bool, 4> command{};       // send a command to this wheel
  MotionPhase phase = MotionPhase::stopped;
  Eigen::Vector3d twist = Eigen::Vector3d::Zero();  // body twist the plan asks for
};

/// What a set of healthy wheels can do: full omni (rank 3), or two wheels with one
/// rotation-free translation direction.
struct WheelCapability {
  int healthy = 0;
  int rank = 0;
  /// Two wheels: the unit body-frame translation they produce with no rotation.
  std::optional<Eigen::Vector2d> clean_direction;
};
WheelCapability wheel_capability(const WheelJacobian& j, const std::array<bool, 4>& healthy);

/// Plans wheel rates to move at body velocity `v_body_m_s` with yaw rate `wz_rad_s`
/// on the healthy wheels. Two wheels: drive along ±clean direction when the wanted
/// direction is within kAlignToleranceRad of it, else rotate towards it (Figure 8).
/// Fewer than two healthy wheels: stopped.
/// `align_tolerance_rad`: how far off the clean direction may be and still drive (the
/// supervisor widens it while driving, for hysteresis). Rotation runs at least
/// kMinRotateRadS so a small misalignment is not chased at a crawl.
WheelPlan plan_wheels(const WheelJacobian& j, const std::array<bool, 4>& healthy,
                      const Eigen::Vector2d& v_body_m_s, double wz_rad_s,
                      double max_rotate_rad_s = 0.5,
                      double align_tolerance_rad = kAlignToleranceRad);
/// The same with the healthy set's capability given (wheel_capability(j, healthy)).
WheelPlan plan_wheels(const WheelJacobian& j, const WheelCapability& capability,
                      const std::array<bool, 4>& healthy, const Eigen::Vector2d& v_body_m_s,
                      double wz_rad_s, double max_rotate_rad_s, double align_tolerance_rad);
inline constexpr double kMinRotateRadS = 0.25;
inline constexpr double kDriveToleranceRad = 0.35;  // once driving, keep driving within

/// Everything a node knows when it decides (from bus messages it received).
struct Observations {
  TimeNs now_ns = 0;
  std::array<bool, kNodeCount> healthy{};  // from HealthTracker
  std::array<bool, kNodeCount> booting{};  // heartbeat said Boot: not eligible to lead
  std::optional<Pose2> pose;               // inertial node's estimate, if fresh
  /// Obstacle distance by body direction: 8 sectors of 45 deg, sector 0 centred ahead,
  /// counter-clockwise; m, +inf when clear. From the laser (front 5) or ultrasonic (all 8).
  std::optional<std::array<double, 8>> laser_sectors_m;
  std::optional<std::array<double, 8>> ultrasonic_sectors_m;
  bool rf_detected = false;
  double rf_offset_m = 0.0;        // signed lateral offset of the wire, body y (left +)
  double rf_heading_rad = 0.0;     // wire direction (towards the charger) from body x
  bool at_charger = false;         // the charger's marker is under the vehicle
  std::optional<double> battery_v;
  bool slip = false;
  bool rough_floor = false;
};

enum class TaskCode : std::uint8_t {
  idle = 0, go_to = 1, home = 2, wait = 3, stop_blind = 4, done = 5, follow_wire = 6
};
const char* to_string(TaskCode t);

struct Decision {
  int leader = 0;            // node in charge
  bool in_charge = false;    // this node is
  TaskCode task = TaskCode::idle;
  int mission_step = 0;      // index of the current task
  WheelPlan wheels;
  bool normal_wheels = false;
  bool switching_wheels = false;  // standing while the cylinders move (kWheelSwitchNs)
  ObstacleSource obstacle = ObstacleSource::none;
  Guidance guidance = Guidance::none;
  double speed_factor = 1.0;
  bool homing = false;       // low battery: going home
};

/// The mission state machine and motion planning. One per node; only the node in charge
/// acts on its Decision, the others track the TaskState messages to be ready to take over.
class Supervisor {
 public:
  Supervisor(int self, std::vector<Task> mission, World world, double low_battery_v,
             WheelJacobian j);

  Decision step(const Observations& obs);

  /// A TaskState heard from the node in charge: adopt its mission step and mode.
  void adopt(int mission_step, bool homing);
  int mission_step() const { return step_; }
  bool homing() const { return homing_; }

 private:
  Eigen::Vector2d wire_follow_velocity(const Observations& obs, double speed) const;
  double obstacle_speed_factor(const std::array<double, 8>& sectors,
                               const Eigen::Vector2d& v_body) const;

  int self_;
  std::vector<Task> mission_;
  World world_;
  double low_battery_v_;
  WheelJacobian j_;
  std::array<std::optional<WheelCapability>, 16> capability_;  // by healthy set (bit i: wheel i+1)
  int step_ = 0;
  bool homing_ = false;
  std::optional<TimeNs> wait_until_ns_;
  double hold_yaw_rad_ = 0.0;
  bool driving_clean_ = false;  // two wheels: driving along the clean direction
  bool have_hold_yaw_ = false;
  bool normal_down_ = false;       // the set the last decision asked for
  TimeNs switch_until_ns_ = -1;    // standing until then: the sets are changing
};

/// Nearest point on a polyline, the index of its segment and the distance to it.
struct WirePoint {
  Vec2 point;
  std::size_t segment = 0;
  double distance_m = 0.0;
};
WirePoint nearest_on_wire(const std::vector<Vec2>& wire, Vec2 p);

}  // namespace hil::bench
