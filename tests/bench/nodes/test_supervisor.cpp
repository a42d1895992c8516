#include "bench/nodes/supervisor.hpp"

#include <cmath>
#include <numbers>

#include <Eigen/QR>
#include <gtest/gtest.h>

namespace {

using namespace hil::bench;
constexpr double kPi = std::numbers::pi;

// Plant geometry: l = 0.30, w = 0.25, r = 0.10, so the turning lever k = l + w = 0.55.
WheelJacobian J() { return mecanum_jacobian(0.30, 0.25, 0.10); }
std::array<bool, 4> wheels_except(std::initializer_list<int> failed) {
  std::array<bool, 4> h{true, true, true, true};
  for (int n : failed) h[static_cast<std::size_t>(n - 1)] = false;
  return h;
}

TEST(SupervisorRule, LowestHealthyNodeByHeartbeatTimeout) {
  HealthTracker h(3);  // as seen by node 3
  for (int n = 1; n <= 8; ++n) h.heard(n, 0, true);
  EXPECT_EQ(node_in_charge(h.healthy_all(100'000'000)), 1);
  // Node 1 falls silent; others keep beating (every 200 ms). At 600 ms (3 heartbeats)
  // it is still within the timeout, at 600 ms + 1 ns it is not and node 2 takes over.
  for (int n = 2; n <= 8; ++n) h.heard(n, 400'000'000, true);
  EXPECT_EQ(node_in_charge(h.healthy_all(600'000'000)), 1);
  EXPECT_EQ(node_in_charge(h.healthy_all(600'000'001)), 2);
  // Node 2 reports itself error-passive: not healthy, node 3 (self) is next.
  h.heard(2, 590'000'000, false);
  EXPECT_EQ(node_in_charge(h.healthy_all(600'000'001)), 3);
  // Self is judged by its own controller state, not by heartbeats.
  h.self_state(false);
  EXPECT_EQ(node_in_charge(h.healthy_all(600'000'001)), 4);
  EXPECT_EQ(node_in_charge({}), 0);
}

TEST(SupervisorRule, ObstacleSensorAndGuidanceChoice) {
  EXPECT_EQ(choose_obstacle_sensor(true, true), ObstacleSource::laser);
  EXPECT_EQ(choose_obstacle_sensor(false, true), ObstacleSource::ultrasonic);
  EXPECT_EQ(choose_obstacle_sensor(true, false), ObstacleSource::laser);
  EXPECT_EQ(choose_obstacle_sensor(false, false), ObstacleSource::none);
  EXPECT_EQ(choose_guidance(true, true), Guidance::inertial);
  EXPECT_EQ(choose_guidance(false, true), Guidance::rf_wire);
  EXPECT_EQ(choose_guidance(false, false), Guidance::none);
}

TEST(SupervisorKinematics, CleanDirectionsOfTheThreeKindsOfPairs) {
  // Rows of J (times r): FL (1,-1,-k), FR (1,1,k), RL (1,1,-k), RR (1,-1,k).
  // Healthy {1,3}: the null vector is row1 x row3 = (2k, 0, 2), so a rotation-free
  // translation (tx, ty) must satisfy 2k tx = 0: lateral (0, 1).
  auto c = wheel_capability(J(), wheels_except({2, 4}));
  EXPECT_EQ(c.rank, 2);
  ASSERT_TRUE(c.clean_direction);
  EXPECT_NEAR(std::abs(c.clean_direction->y()), 1.0, 1e-12);
  EXPECT_NEAR(c.clean_direction->x(), 0.0, 1e-12);
  // Healthy {1,4}: row1 x row4 = (-2k, -2k, 0): tx + ty = 0, the diagonal (1,-1)/sqrt2.
  c = wheel_capability(J(), wheels_except({2, 3}));
  ASSERT_TRUE(c.clean_direction);
  EXPECT_NEAR(c.clean_direction->x() + c.clean_direction->y(), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(c.clean_direction->x()), std::sqrt(0.5), 1e-12);
  // Healthy {1,2}: row1 x row2 = (0, -2k, 2): ty = 0, forward.
  c = wheel_capability(J(), wheels_except({3, 4}));
  ASSERT_TRUE(c.clean_direction);
  EXPECT_NEAR(std::abs(c.clean_direction->x()), 1.0, 1e-12);
  // Four and three wheels: full rank, no restriction.
  EXPECT_EQ(wheel_capability(J(), wheels_except({})).rank, 3);
  EXPECT_EQ(wheel_capability(J(), wheels_except({2})).rank, 3);
  EXPECT_EQ(wheel_capability(J(), wheels_except({1, 2, 3})).healthy, 1);
}

TEST(SupervisorKinematics, Figure8RotateThenDrive) {
  // Wheels 2 and 4 down, the goal to the front-left (45 deg). The clean direction is
  // lateral, 45 deg clockwise of the goal's bearing from +y: the plan rotates clockwise,
  // and only wheels 1 and 3 are commanded.
  const Eigen::Vector2d front_left(0.3 * std::sqrt(0.5), 0.3 * std::sqrt(0.5));
  WheelPlan p = plan_wheels(J(), wheels_except({2, 4}), front_left, 0.0);
  EXPECT_EQ(p.phase, MotionPhase::rotate);
  EXPECT_LT(p.twist.z(), 0.0);  // clockwise
  EXPECT_FALSE(p.command[1]);
  EXPECT_FALSE(p.command[3]);
  EXPECT_EQ(p.rate_rad_s[1], 0.0);
  EXPECT_TRUE(p.command[0] && p.command[2]);
  // Once turned 45 deg clockwise the goal lies along +y of the body: drive laterally with
  // wheels 1 and 3: rate1 = (0 - 0.3 + 0) / 0.1 = -3 rad/s, rate3 = +3 rad/s.
  p = plan_wheels(J(), wheels_except({2, 4}), Eigen::Vector2d(0.0, 0.3), 0.0);
  EXPECT_EQ(p.phase, MotionPhase::drive);
  EXPECT_NEAR(p.rate_rad_s[0], -3.0, 1e-9);
  EXPECT_NEAR(p.rate_rad_s[2], 3.0, 1e-9);
  // All four wheels: drive directly, rates = J * (0.3/sqrt2, 0.3/sqrt2, 0):
  // FL = (a - a)/r = 0, FR = 2a/r = 4.243 rad/s.
  p = plan_wheels(J(), wheels_except({}), front_left, 0.0);
  EXPECT_EQ(p.phase, MotionPhase::drive);
  EXPECT_NEAR(p.rate_rad_s[0], 0.0, 1e-9);
  EXPECT_NEAR(p.rate_rad_s[1], 2 * 0.3 * std::sqrt(0.5) / 0.1, 1e-9);
  // One wheel left: no useful motion.
  EXPECT_EQ(plan_wheels(J(), wheels_except({1, 2, 3}), front_left, 0.0).phase,
            MotionPhase::stopped);
}

Observations healthy_obs(double x, double y, double yaw) {
  Observations o;
  o.healthy.fill(true);
  o.pose = Pose2{x, y, yaw};
  std::array<double, 8> clear{};
  clear.fill(std::numeric_limits<double>::infinity());
  o.laser_sectors_m = clear;
  o.ultrasonic_sectors_m = clear;
  o.battery_v = 25.0;
  return o;
}

World wire_world() {
  World w;
  w.rf_wire = {{2, 1}, {18, 1}, {18, 10}};
  w.charger = {18, 10};
  return w;
}

Supervisor make(int self) {
  Task t;
  t.target = {9, 3};
  t.speed_m_s = 0.5;
  return Supervisor(self, {t}, wire_world(), 22.0, J());
}

TEST(SupervisorStrategy, OnlyTheNodeInChargeIsInCharge) {
  Supervisor s1 = make(1), s3 = make(3);
  Observations o = healthy_obs(2, 3, 0);
  EXPECT_TRUE(s1.step(o).in_charge);
  EXPECT_FALSE(s3.step(o).in_charge);
  o.healthy[0] = o.healthy[1] = false;
  EXPECT_TRUE(s3.step(o).in_charge);
  EXPECT_EQ(s3.step(o).leader, 3);
}

TEST(SupervisorStrategy, GoesToTargetAndAdvances) {
  Supervisor s = make(1);
  Decision d = s.step(healthy_obs(2, 3, 0));
  EXPECT_EQ(d.task, TaskCode::go_to);
  EXPECT_EQ(d.guidance, Guidance::inertial);
  EXPECT_EQ(d.obstacle, ObstacleSource::laser);
  // Target straight ahead (+x) at 7 m: all wheels forward at 0.5 / 0.1 = 5 rad/s.
  for (double r : d.wheels.rate_rad_s) EXPECT_NEAR(r, 5.0, 1e-9);
  d = s.step(healthy_obs(8.95, 3, 0));  // within the 0.1 m tolerance
  EXPECT_EQ(s.mission_step(), 1);
  EXPECT_EQ(s.step(healthy_obs(8.95, 3, 0)).task, TaskCode::done);
}

TEST(SupervisorStrategy, BlindStopsUntilOneSensorRecovers) {
  Supervisor s = make(1);
  Observations o = healthy_obs(2, 3, 0);
  o.healthy[5] = false;  // laser node
  Decision d = s.step(o);
  EXPECT_EQ(d.obstacle, ObstacleSource::ultrasonic);
  EXPECT_EQ(d.task, TaskCode::go_to);
  o.healthy[7] = false;  // and ultrasonic
  d = s.step(o);
  EXPECT_EQ(d.task, TaskCode::stop_blind);
  EXPECT_EQ(d.wheels.phase, MotionPhase::stopped);
  for (double r : d.wheels.rate_rad_s) EXPECT_EQ(r, 0.0);
  o.healthy[7] = true;
  EXPECT_EQ(s.step(o).task, TaskCode::go_to);
}

TEST(SupervisorStrategy, ObstacleAheadStops) {
  Supervisor s = make(1);
  Observations o = healthy_obs(2, 3, 0);
  (*o.laser_sectors_m)[0] = 0.4;  // closer than kStopDistanceM, straight ahead
  const Decision d = s.step(o);
  EXPECT_EQ(d.wheels.phase, MotionPhase::stopped);
}

TEST(SupervisorStrategy, InertialDownFollowsTheWire) {
  Supervisor s = make(1);
  Observations o = healthy_obs(5, 1, 0);
  o.healthy[4] = false;
  o.pose.reset();
  o.rf_detected = true;
  o.rf_heading_rad = 0.0;  // wire runs along body +x towards the charger
  o.rf_offset_m = 0.1;     // 0.1 m to the left
  const Decision d = s.step(o);
  EXPECT_EQ(d.guidance, Guidance::rf_wire);
  EXPECT_EQ(d.task, TaskCode::follow_wire);
  // Forward at cruise 0.5 m/s and pulled left at 1.5 x 0.1 = 0.15 m/s.
  EXPECT_NEAR(d.wheels.twist.x(), 0.5, 1e-9);
  EXPECT_NEAR(d.wheels.twist.y(), 0.15, 1e-9);
  o.rf_detected = false;  // outside the wire's area: no guidance, stop
  EXPECT_EQ(s.step(o).task, TaskCode::stop_blind);
  o.rf_detected = true;
  o.at_charger = true;
  EXPECT_EQ(s.step(o).task, TaskCode::done);
}

TEST(SupervisorStrategy, LowBatteryHomesAlongTheWire) {
  Supervisor s = make(1);
  Observations o = healthy_obs(6, 3, 0);
  o.battery_v = 21.9;  // below 22 V
  Decision d = s.step(o);
  EXPECT_TRUE(d.homing);
  EXPECT_EQ(d.task, TaskCode::home);
  // Off the wire: head for its nearest point (6, 1), straight to the right (-y body).
  EXPECT_LT(d.wheels.twist.y(), 0.0);
  EXPECT_NEAR(d.wheels.twist.x(), 0.0, 1e-9);
  // Homing stays latched when the voltage recovers under no load.
  o.battery_v = 23.0;
  o.rf_detected = true;
  o.rf_heading_rad = 0.0;
  EXPECT_EQ(s.step(o).task, TaskCode::home);
}

TEST(SupervisorStrategy, SlipSlowsDownRoughFloorLowersNormalWheels) {
  Supervisor a = make(1), b = make(1);
  Observations o = healthy_obs(2, 3, 0);
  const double v0 = a.step(o).wheels.twist.x();
  o.slip = true;
  const Decision d = b.step(o);
  EXPECT_NEAR(d.wheels.twist.x(), v0 * kSlipSpeedFactor, 1e-9);
  o.slip = false;
  o.rough_floor = true;
  EXPECT_TRUE(a.step(o).switching_wheels);  // standing while the cylinders move
  o.now_ns += kWheelSwitchNs;
  const Decision r = a.step(o);
  EXPECT_TRUE(r.normal_wheels);
  // Straight ahead on normal wheels: all four equal, 5 rad/s.
  for (double w : r.wheels.rate_rad_s) EXPECT_NEAR(w, 5.0, 1e-9);
}

TEST(SupervisorStrategy, SuccessorResumesTheMissionStep) {
  Supervisor s = make(2);
  s.adopt(1, false);
  EXPECT_EQ(s.mission_step(), 1);
  EXPECT_EQ(s.step(healthy_obs(2, 3, 0)).task, TaskCode::done);
}

}  // namespace

namespace {

// The body twist a set of commanded wheel rates produces on Mecanum kinematics (least
// squares): its y is the lateral motion the command asks for.
Eigen::Vector3d commanded_twist(const WheelPlan& p) {
  Eigen::Vector4d rates;
  for (int i = 0; i < 4; ++i) rates(i) = p.rate_rad_s[static_cast<std::size_t>(i)];
  return J().colPivHouseholderQr().solve(rates);
}

Supervisor lateral_mission() {
  Task t;
  t.target = {2, 6};  // 3 m to the left of the start (2, 3) facing +x
  t.speed_m_s = 0.4;
  return Supervisor(1, {t}, wire_world(), 22.0, J());
}

constexpr TimeNs kS = 1'000'000'000;

}  // namespace

TEST(SupervisorStrategy, NormalWheelsReplanALateralMoveAsTurnThenForward) {
  // Mecanum wheels on smooth floor: the move is lateral, straight to the left.
  Supervisor mec = lateral_mission();
  Observations o = healthy_obs(2, 3, 0);
  const Decision m = mec.step(o);
  EXPECT_FALSE(m.normal_wheels);
  EXPECT_GT(commanded_twist(m.wheels).y(), 0.3);
  // Normal wheels: the same move is a turn to the left on the spot (target 90 degrees
  // off the nose: no forward speed) ...
  Supervisor s = lateral_mission();
  o.rough_floor = true;
  o.now_ns = 1 * kS;
  EXPECT_TRUE(s.step(o).switching_wheels);
  o.now_ns = 1 * kS + kWheelSwitchNs;
  const Decision turn = s.step(o);
  EXPECT_TRUE(turn.normal_wheels);
  EXPECT_FALSE(turn.switching_wheels);
  EXPECT_NEAR(commanded_twist(turn.wheels).y(), 0.0, 1e-9);
  EXPECT_NEAR(commanded_twist(turn.wheels).x(), 0.0, 1e-9);
  EXPECT_GT(commanded_twist(turn.wheels).z(), 0.4);
  // ... and forward once the nose points at it (80 degrees turned: 10 off).
  o = healthy_obs(2, 3, 80 * kPi / 180);
  o.rough_floor = true;
  o.now_ns = 3 * kS;
  const Decision fwd = s.step(o);
  const Eigen::Vector3d t = commanded_twist(fwd.wheels);
  EXPECT_NEAR(t.y(), 0.0, 1e-9);
  EXPECT_GT(t.x(), 0.3);
  EXPECT_GT(t.z(), 0.0);  // still turning the last 10 degrees
}

TEST(SupervisorStrategy, WheelSetChangeStandsStillThenHoldsTheNewHeading) {
  Supervisor s = make(1);
  Observations o = healthy_obs(2, 3, 0);
  o.now_ns = 2 * kS;
  EXPECT_GT(s.step(o).wheels.twist.x(), 0.0);  // driving on Mecanum wheels
  o.rough_floor = true;
  o.now_ns = 3 * kS;
  Decision d = s.step(o);
  EXPECT_TRUE(d.switching_wheels);
  EXPECT_EQ(d.wheels.phase, MotionPhase::stopped);
  for (double r : d.wheels.rate_rad_s) EXPECT_EQ(r, 0.0);
  o.now_ns = 3 * kS + kWheelSwitchNs - 1;
  EXPECT_TRUE(s.step(o).switching_wheels);
  o.now_ns = 3 * kS + kWheelSwitchNs;
  EXPECT_FALSE(s.step(o).switching_wheels);
  // Off the rough floor with the heading the crossing left (0.5 rad): stand, then drive
  // on Mecanum wheels without turning back to the heading held before.
  o = healthy_obs(4, 3, 0.5);
  o.now_ns = 6 * kS;
  d = s.step(o);
  EXPECT_FALSE(d.normal_wheels);
  EXPECT_TRUE(d.switching_wheels);
  o.now_ns = 6 * kS + kWheelSwitchNs;
  d = s.step(o);
  EXPECT_FALSE(d.switching_wheels);
  EXPECT_NEAR(d.wheels.twist.z(), 0.0, 1e-9);
  EXPECT_GT(std::hypot(d.wheels.twist.x(), d.wheels.twist.y()), 0.1);
}

TEST(SupervisorStrategy, InertialDownKeepsTheNormalWheelsDownWhereTheWorldHasRoughFloor) {
  Observations o = healthy_obs(5, 1, 0);
  o.healthy[4] = false;
  o.pose.reset();
  o.rf_detected = true;
  // No rough areas in the world: the Mecanum wheels stay (the paper's RF-wire guidance).
  Supervisor plain = make(1);
  EXPECT_FALSE(plain.step(o).normal_wheels);
  World w = wire_world();
  w.rough.push_back(RoughPatch{Rect{8, 0, 3, 3}});
  Task t;
  t.target = {9, 3};
  Supervisor rough(1, {t}, w, 22.0, J());
  const Decision d = rough.step(o);
  EXPECT_TRUE(d.normal_wheels);
  o.healthy[4] = true;  // recovered (and no rough floor reported): Mecanum again
  o.pose = Pose2{5, 1, 0};
  EXPECT_FALSE(rough.step(o).normal_wheels);
}

namespace {

using hil::bench::acts_in_charge;
using hil::bench::HealthTracker;
using hil::bench::kBootCandidateNs;
using hil::bench::kHeartbeatTimeoutNs;
using hil::bench::node_in_charge;

// The booting rule: a node whose heartbeat says Boot is no candidate for kBootCandidateNs
// from its first Boot heartbeat, then it leads again if it is the lowest healthy node.
TEST(SupervisorRule, ABootingNodeIsNoCandidateUntilItHasListened) {
  HealthTracker h(3);
  for (int n = 1; n <= 8; ++n) h.heard(n, 0, true);
  // Node 1 rebooted: its heartbeats at 1 s and 1.2 s say Boot.
  h.heard(1, 1'000'000'000, true, true);
  h.heard(1, 1'200'000'000, true, true);
  for (int n = 2; n <= 8; ++n) h.heard(n, 1'000'000'000, true);
  const std::int64_t during = 1'000'000'000 + kBootCandidateNs - 1;
  EXPECT_TRUE(h.booting_all(during)[0]);
  EXPECT_EQ(node_in_charge(h.healthy_all(during), h.booting_all(during)), 2);
  // Ignoring the Boot state would put node 1 back in charge at once: the rule must not.
  EXPECT_EQ(node_in_charge(h.healthy_all(during)), 1);
  // From its first Boot heartbeat plus kBootCandidateNs it is a candidate again.
  const std::int64_t after = 1'000'000'000 + kBootCandidateNs;
  h.heard(1, after, true, true);
  for (int n = 2; n <= 8; ++n) h.heard(n, after, true);
  EXPECT_FALSE(h.booting_all(after)[0]);
  EXPECT_EQ(node_in_charge(h.healthy_all(after), h.booting_all(after)), 1);
}

TEST(SupervisorRule, AnOrdinaryHeartbeatEndsTheBootAndANodeNeverSeesItselfBooting) {
  HealthTracker h(2);
  h.heard(1, 0, true, true);
  EXPECT_TRUE(h.booting_all(100)[0]);
  h.heard(1, 200, true, false);  // NodeState Run: booted
  EXPECT_FALSE(h.booting_all(300)[0]);
  h.heard(2, 0, true, true);  // its own Boot heartbeat does not count
  EXPECT_FALSE(h.booting_all(100)[1]);
}

// The yield rule: in charge by the rule, a node acts only after its listening time and
// while no lower-numbered node issued TASK within the heartbeat timeout.
TEST(SupervisorRule, ANodeInChargeActsWhenNothingSaysOtherwise) {
  EXPECT_TRUE(acts_in_charge(true, 5'000'000'000, 600'000'000, -1));
  // The lower node's last TASK is older than the heartbeat timeout: it is gone.
  EXPECT_TRUE(acts_in_charge(true, 5'000'000'000, 0, 5'000'000'000 - kHeartbeatTimeoutNs - 1));
}

TEST(SupervisorRule, ANodeYieldsToALowerNodesTaskAndWaitsOutItsBoot) {
  // A lower-numbered node issued TASK 100 ms ago: yield, whatever the heartbeats say.
  EXPECT_FALSE(acts_in_charge(true, 5'000'000'000, 0, 4'900'000'000));
  EXPECT_FALSE(acts_in_charge(true, 5'000'000'000, 0, 5'000'000'000 - kHeartbeatTimeoutNs));
  // Still listening after its own boot.
  EXPECT_FALSE(acts_in_charge(true, 500'000'000, 600'000'000, -1));
  // Not in charge by the rule.
  EXPECT_FALSE(acts_in_charge(false, 5'000'000'000, 0, -1));
}

}  // namespace
