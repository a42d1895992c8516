#include "bench/nodes/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Dense>

namespace hil::bench {

namespace {
constexpr double kPi = std::numbers::pi;
double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}
Eigen::Vector2d rot(double yaw, const Eigen::Vector2d& v) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}
}  // namespace

// ------------------------------------------------------------------ health and rules

void HealthTracker::heard(int node, TimeNs t_ns, bool error_active, bool booting) {
  if (node < 1 || node > kNodeCount) return;
  last_[static_cast<std::size_t>(node - 1)] = t_ns;
  active_[static_cast<std::size_t>(node - 1)] = error_active;
  auto& since = boot_since_[static_cast<std::size_t>(node - 1)];
  if (!booting || node == self_) {
    since.reset();
  } else if (!since) {
    since = t_ns;
  }
}

std::array<bool, kNodeCount> HealthTracker::booting_all(TimeNs now_ns) const {
  std::array<bool, kNodeCount> b{};
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = boot_since_[i] && now_ns - *boot_since_[i] < kBootCandidateNs;
  return b;
}

bool HealthTracker::healthy(int node, TimeNs now_ns) const {
  if (node == self_) return self_active_;
  const auto i = static_cast<std::size_t>(node - 1);
  return last_[i] && now_ns - *last_[i] <= kHeartbeatTimeoutNs && active_[i];
}

std::array<bool, kNodeCount> HealthTracker::healthy_all(TimeNs now_ns) const {
  std::array<bool, kNodeCount> h{};
  for (int n = 1; n <= kNodeCount; ++n) h[static_cast<std::size_t>(n - 1)] = healthy(n, now_ns);
  return h;
}

int node_in_charge(const std::array<bool, kNodeCount>& healthy,
                   const std::array<bool, kNodeCount>& booting) {
  for (int n = 1; n <= kNodeCount; ++n) {
    const auto i = static_cast<std::size_t>(n - 1);
    if (healthy[i] && !booting[i]) return n;
  }
  return 0;
}

bool acts_in_charge(bool in_charge, TimeNs now_ns, TimeNs listen_until_ns, TimeNs lower_task_ns) {
  if (!in_charge || now_ns < listen_until_ns) return false;
  return lower_task_ns < 0 || now_ns - lower_task_ns > kHeartbeatTimeoutNs;
}

ObstacleSource choose_obstacle_sensor(bool laser_ok, bool ultrasonic_ok) {
  if (laser_ok) return ObstacleSource::laser;  // the default obstacle sensor
  if (ultrasonic_ok) return ObstacleSource::ultrasonic;
  return ObstacleSource::none;
}

const char* to_string(ObstacleSource s) {
  switch (s) {
    case ObstacleSource::laser: return "laser";
    case ObstacleSource::ultrasonic: return "ultrasonic";
    case ObstacleSource::none: return "none";
  }
  return "?";
}

Guidance choose_guidance(bool inertial_ok, bool rf_ok) {
  if (inertial_ok) return Guidance::inertial;
  if (rf_ok) return Guidance::rf_wire;
  return Guidance::none;
}

const char* to_string(Guidance g) {
  switch (g) {
    case Guidance::inertial: return "inertial";
    case Guidance::rf_wire: return "rf_wire";
    case Guidance::none: return "none";
  }
  return "?";
}

const char* to_string(MotionPhase p) {
  switch (p) {
    case MotionPhase::drive: return "drive";
    case MotionPhase::rotate: return "rotate";
    case MotionPhase::stopped: return "stopped";
  }
  return "?";
}

const char* to_string(TaskCode t) {
  switch (t) {
    case TaskCode::idle: return "idle";
    case TaskCode::go_to: return "go_to";
    case TaskCode::home: return "home";
    case TaskCode::wait: return "wait";
    case TaskCode::stop_blind: return "stop_blind";
    case TaskCode::done: return "done";
    case TaskCode::follow_wire: return "follow_wire";
  }
  return "?";
}

// ------------------------------------------------------------------ kinematics

WheelJacobian mecanum_jacobian(double l, double w, double r) {
  // Row n: r * rate_n = vx + sigma_n vy + (sigma_n px_n - py_n) wz, sigma = -1, +1, +1, -1
  // and contact points FL (l, w), FR (l, -w), RL (-l, w), RR (-l, -w).
  WheelJacobian j;
  const double k = l + w;
  j << 1, -1, -k,  //
      1, 1, k,     //
      1, 1, -k,    //
      1, -1, k;
  return j / r;
}

namespace {
Eigen::MatrixXd healthy_rows(const WheelJacobian& j, const std::array<bool, 4>& healthy) {
  const auto n = static_cast<Eigen::Index>(std::count(healthy.begin(), healthy.end(), true));
  Eigen::MatrixXd rows(n, 3);
  Eigen::Index k = 0;
  for (int i = 0; i < 4; ++i) {
    if (healthy[static_cast<std::size_t>(i)]) rows.row(k++) = j.row(i);
  }
  return rows;
}
}  // namespace

WheelCapability wheel_capability(const WheelJacobian& j, const std::array<bool, 4>& healthy) {
  WheelCapability c;
  c.healthy = static_cast<int>(std::count(healthy.begin(), healthy.end(), true));
  if (c.healthy == 0) return c;
  const Eigen::MatrixXd rows = healthy_rows(j, healthy);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(rows);
  c.rank = static_cast<int>(lu.rank());
  if (c.rank == 2) {
    // The healthy wheels constrain only their own rolling; a twist moves them cleanly when
    // it lies in the row space. The rotation-free direction of that plane: the row space
    // is orthogonal to the null vector z of the rows, so a translation (tx, ty, 0) lies in
    // it when tx z0 + ty z1 = 0.
    const Eigen::MatrixXd kernel = lu.kernel();
    const Eigen::Vector3d z = kernel.col(0);
    Eigen::Vector2d d(-z(1), z(0));
    if (d.norm() > 1e-9) c.clean_direction = d.normalized();
  }
  return c;
}

WheelPlan plan_wheels(const WheelJacobian& j, const std::array<bool, 4>& healthy,
                      const Eigen::Vector2d& v_body, double wz, double max_rotate_rad_s,
                      double align_tolerance_rad) {
  return plan_wheels(j, wheel_capability(j, healthy), healthy, v_body, wz, max_rotate_rad_s, align_tolerance_rad);
}

WheelPlan plan_wheels(const WheelJacobian& j, const WheelCapability& cap, const std::array<bool, 4>& healthy,
                      const Eigen::Vector2d& v_body, double wz, double max_rotate_rad_s,
                      double align_tolerance_rad) {
  WheelPlan p;
  if (cap.healthy < 2 || (v_body.norm() < 1e-6 && std::abs(wz) < 1e-6)) return p;
  Eigen::Vector3d twist(v_body.x(), v_body.y(), wz);
  p.phase = MotionPhase::drive;
  if (cap.rank == 2 && cap.clean_direction) {
    const Eigen::Vector2d d = *cap.clean_direction;
    const double speed = v_body.norm();
    if (speed > 1e-6) {
      // Angle from +d and from -d to the wanted direction; drive along the nearer.
      const double want = std::atan2(v_body.y(), v_body.x());
      const double a_plus = wrap(want - std::atan2(d.y(), d.x()));
      const double a_minus = wrap(want - std::atan2(-d.y(), -d.x()));
      const double a = std::abs(a_plus) <= std::abs(a_minus) ? a_plus : a_minus;
      const Eigen::Vector2d dir = std::abs(a_plus) <= std::abs(a_minus) ? d : Eigen::Vector2d(-d);
      if (std::abs(a) <= align_tolerance_rad) {
        // Drive along the clean direction and keep turning it onto the goal's bearing.
        const double s = speed * std::cos(a);
        twist = Eigen::Vector3d(dir.x() * s, dir.y() * s,
                                std::clamp(1.5 * a, -max_rotate_rad_s, max_rotate_rad_s));
      } else {
        // Figure 8: turn on the spot (as far as the wheels allow) until aligned. A
        // positive angle means the goal is counter-clockwise of the clean direction.
        const double mag = std::clamp(1.5 * std::abs(a), std::min(kMinRotateRadS, max_rotate_rad_s),
                                      max_rotate_rad_s);
        const double rate = a > 0 ? mag : -mag;
        twist = Eigen::Vector3d(0, 0, rate);
        p.phase = MotionPhase::rotate;
      }
    } else {
      twist = Eigen::Vector3d(0, 0, wz);
      p.phase = MotionPhase::rotate;
    }
  }
  p.twist = twist;
  const Eigen::Vector4d rates = j * twist;
  for (std::size_t i = 0; i < 4; ++i) {
    p.command[i] = healthy[i];
    p.rate_rad_s[i] = healthy[i] ? rates(static_cast<Eigen::Index>(i)) : 0.0;
  }
  return p;
}

WirePoint nearest_on_wire(const std::vector<Vec2>& wire, Vec2 p) {
  WirePoint best;
  best.distance_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < wire.size(); ++i) {
    const Eigen::Vector2d a(wire[i].x_m, wire[i].y_m), b(wire[i + 1].x_m, wire[i + 1].y_m);
    const Eigen::Vector2d q(p.x_m, p.y_m);
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d c = a + t * ab;
    const double d = (q - c).norm();
    if (d < best.distance_m) best = {{c.x(), c.y()}, i, d};
  }
  return best;
}

// ------------------------------------------------------------------ the supervisor

Supervisor::Supervisor(int self, std::vector<Task> mission, World world, double low_battery_v,
                       WheelJacobian j)
    : self_(self), mission_(std::move(mission)), world_(std::move(world)),
      low_battery_v_(low_battery_v), j_(j) {}

void Supervisor::adopt(int mission_step, bool homing) {
  step_ = std::max(step_, mission_step);
  homing_ = homing_ || homing;
}

double Supervisor::obstacle_speed_factor(const std::array<double, 8>& sectors,
                                         const Eigen::Vector2d& v_body) const {
  if (v_body.norm() < 1e-6) return 1.0;
  const double a = std::atan2(v_body.y(), v_body.x());
  const int centre = static_cast<int>(std::lround(a / (kPi / 4))) & 7;
  double nearest = std::numeric_limits<double>::infinity();
  for (int k = -1; k <= 1; ++k) nearest = std::min(nearest, sectors[static_cast<std::size_t>((centre + k) & 7)]);
  if (nearest <= kStopDistanceM) return 0.0;
  if (nearest >= kSlowDistanceM) return 1.0;
  return 0.3 + 0.7 * (nearest - kStopDistanceM) / (kSlowDistanceM - kStopDistanceM);
}

Eigen::Vector2d Supervisor::wire_follow_velocity(const Observations& obs, double speed) const {
  // Along the wire towards the charger, pulled onto it in proportion to the offset.
  const Eigen::Vector2d t(std::cos(obs.rf_heading_rad), std::sin(obs.rf_heading_rad));
  const Eigen::Vector2d n(-t.y(), t.x());
  const double pull = std::clamp(1.5 * obs.rf_offset_m, -0.3, 0.3);
  return speed * t + pull * n;
}

Decision Supervisor::step(const Observations& obs) {
  Decision d;
  d.leader = node_in_charge(obs.healthy, obs.booting);
  d.in_charge = d.leader == self_;
  std::array<bool, 4> wheels_ok{};
  for (std::size_t i = 0; i < 4; ++i) wheels_ok[i] = obs.healthy[i];
  const bool laser_ok = obs.healthy[5] && obs.laser_sectors_m.has_value();
  const bool ultra_ok = obs.healthy[7] && obs.ultrasonic_sectors_m.has_value();
  d.obstacle = choose_obstacle_sensor(laser_ok, ultra_ok);
  d.guidance = choose_guidance(obs.healthy[4] && obs.pose.has_value(),
                               obs.healthy[6] && obs.rf_detected);
  if (obs.battery_v && *obs.battery_v < low_battery_v_) homing_ = true;
  d.homing = homing_;
  d.normal_wheels = obs.rough_floor || (!obs.healthy[4] && !world_.rough.empty());
  if (d.normal_wheels != normal_down_) {
    normal_down_ = d.normal_wheels;
    switch_until_ns_ = obs.now_ns + kWheelSwitchNs;
    // Back on Mecanum wheels: hold the heading the crossing ended with.
    if (!d.normal_wheels) have_hold_yaw_ = false;
  }
  // On the normal wheels the bumps of the rough floor they are down for disturb the
  // encoder/IMU comparison: no slowing down for slip there.
  d.speed_factor = obs.slip && !d.normal_wheels ? kSlipSpeedFactor : 1.0;
  d.mission_step = step_;
  if (obs.pose && !have_hold_yaw_) {
    hold_yaw_rad_ = obs.pose->yaw_rad;
    have_hold_yaw_ = true;
  }

  // Which task, and where to.
  const bool mission_done = step_ >= static_cast<int>(mission_.size());
  Task task;
  if (homing_) {
    task.kind = Task::Kind::home;
  } else if (mission_done) {
    d.task = TaskCode::done;
    return d;
  } else {
    task = mission_[static_cast<std::size_t>(step_)];
  }
  if (task.kind == Task::Kind::wait) {
    d.task = TaskCode::wait;
    if (!wait_until_ns_) wait_until_ns_ = obs.now_ns + static_cast<TimeNs>(task.wait_s * 1e9);
    if (obs.now_ns >= *wait_until_ns_) {
      wait_until_ns_.reset();
      ++step_;
    }
    return d;
  }
  d.task = task.kind == Task::Kind::home ? TaskCode::home : TaskCode::go_to;

  if (d.obstacle == ObstacleSource::none) {
    d.task = TaskCode::stop_blind;  // both obstacle sensors down: stop until one recovers
    return d;
  }

  // Wanted velocity in the body frame.
  Eigen::Vector2d v_body = Eigen::Vector2d::Zero();
  double wz = 0.0;
  const double cruise = task.speed_m_s * d.speed_factor;
  const bool home_task = task.kind == Task::Kind::home;
  const bool on_wire = obs.healthy[6] && obs.rf_detected;
  if (home_task && obs.at_charger) {
    d.task = TaskCode::done;
    if (!homing_) ++step_;
    return d;
  }
  if (d.guidance == Guidance::rf_wire || (home_task && on_wire)) {
    // RF-wire guidance: follow the wire towards the charger; no pose needed.
    d.task = home_task ? TaskCode::home : TaskCode::follow_wire;
    if (obs.at_charger) {
      d.task = TaskCode::done;
      step_ = static_cast<int>(mission_.size());
      return d;
    }
    v_body = wire_follow_velocity(obs, cruise);
    // The coils see a wire that runs along the body's x axis: turn to keep it there.
    wz = std::clamp(1.5 * obs.rf_heading_rad, -0.5, 0.5);
  } else if (d.guidance == Guidance::inertial) {
    const Pose2& p = *obs.pose;
    Vec2 target = task.target;
    if (home_task) {
      // Off the wire: go to its nearest point first.
      target = nearest_on_wire(world_.rf_wire, {p.x_m, p.y_m}).point;
    }
    const Eigen::Vector2d e(target.x_m - p.x_m, target.y_m - p.y_m);
    const double dist = e.norm();
    if (!home_task && dist <= task.tolerance_m) {
      ++step_;
      d.mission_step = step_;
      return d;
    }
    const double speed = std::min(cruise, 0.6 * dist + 0.03);
    const Eigen::Vector2d v_world = dist > 1e-9 ? Eigen::Vector2d(e / dist * speed) : Eigen::Vector2d::Zero();
    v_body = rot(-p.yaw_rad, v_world);
    wz = std::clamp(1.5 * wrap(hold_yaw_rad_ - p.yaw_rad), -0.4, 0.4);
  } else {
    d.task = TaskCode::stop_blind;  // no guidance at all
    return d;
  }

  // Obstacles in the direction of travel.
  const auto& sectors = d.obstacle == ObstacleSource::laser ? *obs.laser_sectors_m
                                                            : *obs.ultrasonic_sectors_m;
  v_body *= obstacle_speed_factor(sectors, v_body);

  if (obs.now_ns < switch_until_ns_) {
    d.switching_wheels = true;  // stand still while the cylinders move
    d.wheels = WheelPlan{};
    return d;
  }
  if (d.normal_wheels) {
    // Normal wheels: like a differential drive, forward and turning only. A wanted
    // velocity off the nose becomes a turn towards it; forward only within 90 degrees.
    const double want = std::atan2(v_body.y(), v_body.x());
    const double speed = v_body.norm();
    const double turn = std::clamp(1.5 * want, -0.5, 0.5);
    const double fwd = speed * std::max(0.0, std::cos(want));
    WheelPlan p;
    const double r = 1.0 / j_(0, 0);
    const double w = j_(1, 2) * r;  // the Jacobian's turning lever, half track + half base
    const std::array<double, 4> rate = {(fwd - turn * w) / r, (fwd + turn * w) / r,
                                        (fwd - turn * w) / r, (fwd + turn * w) / r};
    for (std::size_t i = 0; i < 4; ++i) {
      p.command[i] = wheels_ok[i];
      p.rate_rad_s[i] = wheels_ok[i] ? rate[i] : 0.0;
    }
    p.phase = speed > 1e-6 ? MotionPhase::drive : MotionPhase::stopped;
    p.twist = Eigen::Vector3d(fwd, 0, turn);
    d.wheels = p;
    return d;
  }
  // The capability depends on the healthy set alone: computed once per set (an LU per
  // supervisor step before).
  unsigned set = 0;
  for (std::size_t i = 0; i < 4; ++i) set |= wheels_ok[i] ? 1U << i : 0U;
  std::optional<WheelCapability>& cap = capability_[set];
  if (!cap) cap = wheel_capability(j_, wheels_ok);
  d.wheels = plan_wheels(j_, *cap, wheels_ok, v_body, wz, 0.5,
                         driving_clean_ ? kDriveToleranceRad : kAlignToleranceRad);
  driving_clean_ = d.wheels.phase == MotionPhase::drive;
  return d;
}

}  // namespace hil::bench
