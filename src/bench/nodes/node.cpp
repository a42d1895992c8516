#include "bench/nodes/node.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

#include <fmt/format.h>

namespace hil::bench {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr TimeNs kMs = 1'000'000;

double wrap_2pi(double a) {
  a = std::fmod(a, 2 * std::numbers::pi);
  return a < 0 ? a + 2 * std::numbers::pi : a;
}

// The catalogue's task codes (VAL_ 32 Task).
int dbc_task_code(const Decision& d) {
  if (d.switching_wheels) return 7;                    // SwitchWheelSet
  switch (d.task) {
    case TaskCode::idle: return 0;
    case TaskCode::go_to:
      if (d.speed_factor < 1.0) return 8;              // LeaveSlipArea
      return d.wheels.phase == MotionPhase::rotate ? 2 : 1;  // Rotate / Drive
    case TaskCode::home: return 4;                     // HomeToCharger
    case TaskCode::wait: return 3;                     // Stop
    case TaskCode::stop_blind: return 9;               // WaitForRecovery
    case TaskCode::done: return 0;                     // Idle
    case TaskCode::follow_wire: return 6;              // FollowWire
  }
  return 0;
}

// The signals on_frame reads of a message of each kind (NodeFirmware::HeardKind's order),
// by position.
constexpr std::array<std::array<std::string_view, 6>, 10> kHeardSignalNames = {{
    {},                                                                          // other
    {"NodeNumber", "ErrorState", "NodeState"},                                   // heartbeat
    {"IssuingNode", "TaskSequence", "Task"},                                     // task
    {"PoseX", "PoseY", "PoseHeading", "PoseValid"},                              // pose
    {"Heading", "YawRate", "SlipDetected", "RoughFloor", "ImuValid"},            // motion
    {"VelocityY", "VelocityX"},                                                  // velocity
    {"LaserValid", "Sector1Distance", "Sector2Distance", "Sector3Distance", "Sector4Distance",
     "Sector5Distance"},                                                         // laser
    {"UltrasonicValid", "RangeFront", "RangeLeft", "RangeRear", "RangeRight"},   // ultrasonic
    {"OnWire", "LateralOffset", "WireHeadingError", "AtCharger"},                // rf
    {"NoLoadVoltage"},                                                           // battery
}};

int error_state_code(can::ControllerState s) {
  switch (s) {
    case can::ControllerState::error_active:
    case can::ControllerState::error_warning: return 0;
    case can::ControllerState::error_passive: return 1;
    case can::ControllerState::bus_off: return 2;
  }
  return 0;
}
}  // namespace

NodeFirmware::NodeFirmware(NodeConfig config, Scheduler& scheduler, NodePort& port,
                           const Catalogue& cat)
    : cfg_(std::move(config)), scheduler_(scheduler), port_(port), cat_(cat),
      heartbeat_name_(agv_names::heartbeat(cfg_.node)),
      health_(cfg_.node),
      supervisor_(cfg_.node, cfg_.mission, cfg_.world, cfg_.low_battery_v,
                  mecanum_jacobian(cfg_.vehicle.half_wheelbase_m, cfg_.vehicle.half_track_m,
                                   cfg_.vehicle.wheel_radius_m)) {
  heard_.laser.fill(kInf);
  heard_.ultra.fill(kInf);
  for (int w = 0; w < 4; ++w) command_names_[static_cast<std::size_t>(w)] = agv_names::wheel_command(w + 1);
  heard_kind_.reserve(cat_.db().messages.size());
  for (const can::Message& m : cat_.db().messages) {
    const std::string& n = m.name;
    heard_kind_.push_back(n.starts_with("HEARTBEAT_N") ? HeardKind::heartbeat
                          : n == "TASK"                ? HeardKind::task
                          : n == "MAP_POSE"            ? HeardKind::pose
                          : n == "IMU_MOTION"          ? HeardKind::motion
                          : n == "IMU_VELOCITY"        ? HeardKind::velocity
                          : n == "LASER_OBSTACLES"     ? HeardKind::laser
                          : n == "ULTRASONIC_RANGE"    ? HeardKind::ultrasonic
                          : n == "RFWIRE_GUIDE"        ? HeardKind::rf
                          : n == "BATTERY_STATUS"      ? HeardKind::battery
                                                       : HeardKind::other);
    auto& resolved = heard_signals_.emplace_back();
    resolved.fill(nullptr);
    const auto& names = kHeardSignalNames[static_cast<std::size_t>(heard_kind_.back())];
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (!names[k].empty()) resolved[k] = cat_.resolve(m, names[k]);
    }
  }
}

NodeFirmware::~NodeFirmware() = default;

void NodeFirmware::start(TimeNs t_ns) {
  started_ns_ = t_ns;
  listen_until_ns_ = t_ns + kHeartbeatTimeoutNs;
  port_.on_receive([this](const can::Frame& f, TimeNs t) { on_frame(f, t); });
  port_.on_tx_free([this] { pump(); });
  // Bus-off: the firmware does not let the MCP2515 rejoin on its own after 128 x 11
  // recessive bits; it keeps the node off the bus (as a failed node) until a reset.
  port_.on_bus_off([this] {
    if (crashed_) return;
    bus_off_latched_ = true;
    set_crashed(true);
  });
  // Stagger the nodes' phases by their number so they do not all queue at once.
  const TimeNs phase = cfg_.node * 3 * kMs;
  every(200 * kMs, t_ns + phase, [this] { heartbeat(); });
  every(25 * kMs, t_ns + 2 * kMs + cfg_.node * 100'000, [this] { supervise(); });
  start_tasks();
}

void NodeFirmware::every(TimeNs period_ns, TimeNs first_ns, std::function<void()> task) {
  periodic_.push_back({period_ns, std::move(task), first_ns});
  first_.push_back(first_ns);
  schedule_periodic(periodic_.size() - 1, std::max(first_ns, scheduler_.now()));
}

void NodeFirmware::schedule_periodic(std::size_t index, TimeNs at) {
  // Two 32-bit words beside `this`: the action fits std::function's own storage, so a
  // task's tick allocates nothing. The task's grid time waits in periodic_[index].
  const auto i = static_cast<std::uint32_t>(index);
  const std::uint32_t epoch = epoch_;
  scheduler_.schedule_at(at, [this, i, epoch] { run_periodic(i, epoch); });
}

void NodeFirmware::run_periodic(std::uint32_t index, std::uint32_t epoch) {
  if (epoch != epoch_ || crashed_) return;
  Periodic& p = periodic_[index];
  p.task();
  p.next_ns += p.period_ns;
  schedule_periodic(index, p.next_ns);
}

void NodeFirmware::set_crashed(bool crashed) {
  if (crashed == crashed_) return;
  crashed_ = crashed;
  if (!crashed) bus_off_latched_ = false;
  ++epoch_;
  port_.set_silent(crashed);
  if (crashed) {
    txq_ = {};
    crashed_hook();
    return;
  }
  // Reboot: the tasks start again on their old phase grid.
  const TimeNs t = scheduler_.now();
  listen_until_ns_ = t + kHeartbeatTimeoutNs;
  for (std::size_t i = 0; i < periodic_.size(); ++i) {
    const TimeNs p = periodic_[i].period_ns;
    TimeNs next = first_[i];
    if (next < t) next += ((t - next + p - 1) / p) * p;
    periodic_[i].next_ns = next;
    schedule_periodic(i, next);
  }
}

void NodeFirmware::send(const can::Frame& frame) {
  if (crashed_) return;
  ++counters_.tx_queued;
  if (txq_.size() > 64) {  // the PIC's RAM queue is small: the oldest lowest-priority goes
    ++counters_.tx_dropped;
    return;
  }
  txq_.push({tx_serial_++, frame});
  pump();
}

void NodeFirmware::pump() {
  if (crashed_) return;
  while (!txq_.empty()) {
    if (!port_.try_send(txq_.top().second)) return;
    txq_.pop();
  }
}

void NodeFirmware::heartbeat() {
  const PortStatus s = port_.status();
  const bool bus_off = s.state == can::ControllerState::bus_off;
  if (bus_off && !was_bus_off_) ++bus_off_count_;
  was_bus_off_ = bus_off;
  send(cat_.encode(heartbeat_enc_, heartbeat_name_, {{"NodeNumber", cfg_.node},
                          {"NodeState", now() < listen_until_ns_ ? 0 : app_state()},  // 0: Boot
                          {"Supervising", decision_.in_charge ? 1 : 0},
                          {"TEC", std::min(s.tec, 255)},
                          {"REC", s.rec},
                          {"ErrorState", error_state_code(s.state)},
                          {"EFLG", s.eflg},
                          {"BusOffCount", std::min(bus_off_count_, 255)},
                          {"HeartbeatCounter", heartbeat_counter_++},
                          {"LocalIoOk", local_io_ok() ? 1 : 0}}));
}

void NodeFirmware::on_frame(const can::Frame& frame, TimeNs t) {
  if (crashed_) return;
  ++counters_.rx_frames;
  if (!cat_.decode(frame, decoded_)) return;
  const Decoded& d = decoded_;
  const std::size_t index = cat_.index_of(*d.message);
  const HeardKind kind = heard_kind_[index];
  // Signal k of kHeardSignalNames for this kind, as d.get(its name) reads it.
  const auto& resolved = heard_signals_[index];
  const auto& names = kHeardSignalNames[static_cast<std::size_t>(kind)];
  auto get = [&](std::size_t k) { return resolved[k] != nullptr ? d.get(*resolved[k]) : d.get(names[k]); };
  auto flag = [&](std::size_t k) { return get(k) > 0.5; };
  switch (kind) {
  case HeardKind::heartbeat: {
    health_.heard(static_cast<int>(get(0)), t, get(1) < 0.5, get(2) < 0.5);  // NodeNumber, ErrorState, NodeState
    break;
  }
  case HeardKind::task: {
    const int issuer = static_cast<int>(get(0));  // IssuingNode
    if (issuer >= 1 && issuer < cfg_.node) lower_task_ns_ = t;
    if (issuer != cfg_.node) {
      supervisor_.adopt(static_cast<int>(get(1)), static_cast<int>(get(2)) == 4);  // TaskSequence, Task
    }
    break;
  }
  case HeardKind::pose: {
    heard_.pose_ns = t;
    heard_.pose = {get(0), get(1), get(2)};  // PoseX, PoseY, PoseHeading
    heard_.pose_valid = flag(3);
    break;
  }
  case HeardKind::motion: {
    heard_.motion_ns = t;
    heard_.heading = get(0);
    heard_.yaw_rate = get(1);
    heard_.slip = flag(2);   // SlipDetected
    heard_.rough = flag(3);  // RoughFloor
    heard_.imu_valid = flag(4);
    break;
  }
  case HeardKind::velocity: {
    heard_.velocity_ns = t;
    heard_.vx = get(0);   // VelocityY: catalogue y' is forward
    heard_.vy = -get(1);  // VelocityX: catalogue x' is to the right
    break;
  }
  case HeardKind::laser: {
    heard_.laser_ns = t;
    heard_.laser_valid = flag(0);
    auto m = [&](std::size_t sector) {  // SectorNDistance
      const double v = get(sector);
      return v >= 20.4 ? kInf : v;
    };
    // Catalogue sectors run right to left; supervisor sectors are 45 deg, 0 ahead, CCW.
    heard_.laser = {m(3), m(4), m(5), kInf, kInf, kInf, m(1), m(2)};
    break;
  }
  case HeardKind::ultrasonic: {
    heard_.ultra_ns = t;
    heard_.ultra_valid = flag(0);
    auto m = [&](std::size_t k) {
      const double v = get(k);
      return v >= 8.18 ? kInf : v;
    };
    heard_.ultra = {m(1), kInf, m(2), kInf,  // RangeFront, RangeLeft
                    m(3), kInf, m(4), kInf};  // RangeRear, RangeRight
    break;
  }
  case HeardKind::rf: {
    heard_.rf_ns = t;
    heard_.rf.ok = true;
    heard_.rf.on_wire = flag(0);
    heard_.rf.offset_left_m = -get(1);  // LateralOffset; catalogue: + = wire to the right
    heard_.rf.heading_rad = get(2);     // WireHeadingError
    heard_.rf.at_charger = flag(3);
    break;
  }
  case HeardKind::battery: {
    heard_.battery_ns = t;
    heard_.battery_v = get(0);  // NoLoadVoltage
    break;
  }
  case HeardKind::other:
    break;
  }
  received(d, t);
}

Observations NodeFirmware::observations() const {
  Observations o;
  const TimeNs t = now();
  o.now_ns = t;
  o.healthy = health_.healthy_all(t);
  o.booting = health_.booting_all(t);
  auto fresh = [&](TimeNs at) { return at >= 0 && t - at <= kSensorTimeoutNs; };
  if (heard_.pose_valid && heard_.imu_valid && fresh(heard_.pose_ns) && fresh(heard_.motion_ns)) {
    // Between the 200 ms poses, carry the pose forward with the inertial velocity.
    const double dt = static_cast<double>(t - heard_.pose_ns) * 1e-9;
    const double c = std::cos(heard_.heading), s = std::sin(heard_.heading);
    const double vx = fresh(heard_.velocity_ns) ? heard_.vx : 0.0;
    const double vy = fresh(heard_.velocity_ns) ? heard_.vy : 0.0;
    o.pose = Pose2{heard_.pose.x_m + (c * vx - s * vy) * dt,
                   heard_.pose.y_m + (s * vx + c * vy) * dt, heard_.heading};
  }
  if (heard_.laser_valid && fresh(heard_.laser_ns)) o.laser_sectors_m = heard_.laser;
  if (heard_.ultra_valid && fresh(heard_.ultra_ns)) o.ultrasonic_sectors_m = heard_.ultra;
  if (fresh(heard_.rf_ns)) {
    o.rf_detected = heard_.rf.on_wire;
    o.rf_offset_m = heard_.rf.offset_left_m;
    o.rf_heading_rad = heard_.rf.heading_rad;
    o.at_charger = heard_.rf.at_charger;
  }
  if (fresh(heard_.battery_ns) || (heard_.battery_ns >= 0 && t - heard_.battery_ns <= 2'000'000'000)) {
    o.battery_v = heard_.battery_v;
  }
  o.slip = heard_.imu_valid && fresh(heard_.motion_ns) && heard_.slip;
  o.rough_floor = heard_.imu_valid && fresh(heard_.motion_ns) && heard_.rough;
  return o;
}

void NodeFirmware::supervise() {
  const PortStatus s = port_.status();
  health_.self_state(s.state == can::ControllerState::error_active ||
                     s.state == can::ControllerState::error_warning);
  const Observations obs = observations();
  decision_ = supervisor_.step(obs);
  // A node that has just booted has not heard the others yet: it listens for one
  // heartbeat timeout before it may take charge; and a lower-numbered node that issues
  // TASK is in charge, whatever this node has heard of it (supervisor.hpp).
  decision_.in_charge = acts_in_charge(decision_.in_charge, now(), listen_until_ns_, lower_task_ns_);
  if (!decision_.in_charge) return;

  const TimeNs t = now();
  // Speed commands to the healthy wheel nodes only: a failed node gets none.
  for (int w = 0; w < 4; ++w) {
    if (!obs.healthy[static_cast<std::size_t>(w)]) continue;
    const double rate = decision_.wheels.command[static_cast<std::size_t>(w)]
                            ? decision_.wheels.rate_rad_s[static_cast<std::size_t>(w)]
                            : 0.0;
    const can::Frame cmd = cat_.encode(command_enc_[static_cast<std::size_t>(w)],
                                       command_names_[static_cast<std::size_t>(w)], {{"TargetSpeed", rate},
                                                                            {"Enable", 1},
                                                                            {"AccelLimit", 20.0},
                                                                            {"IssuingNode", cfg_.node},
                                                                            {"CmdCounter", cmd_counter_ & 0x0F}});
    send(cmd);
    // A controller does not receive its own frames: a wheel node in charge hands its own
    // command to its wheel task directly.
    if (w + 1 == cfg_.node) {
      Decoded own;
      if (cat_.decode(cmd, own)) received(own, t);
    }
    ++counters_.commands_sent;
  }
  ++cmd_counter_;
  if (decision_.normal_wheels != normal_requested_) {
    normal_requested_ = decision_.normal_wheels;
    const can::Frame mode = cat_.encode(mode_enc_, agv_names::kWheelModeCmd, {{"RequestedWheelSet", normal_requested_ ? 1 : 0},
                                                           {"ModeReason", 1},
                                                           {"IssuingNode", cfg_.node},
                                                           {"ModeSequence", mode_sequence_++}});
    send(mode);
    // As with the wheel commands: a wheel node in charge switches its own set directly.
    if (cfg_.node <= 4) {
      Decoded own;
      if (cat_.decode(mode, own)) received(own, t);
    }
  }
  if (last_task_sent_ns_ < 0 || t - last_task_sent_ns_ >= 100 * kMs - kMs / 2) {
    last_task_sent_ns_ = t;
    Vec2 target = cfg_.world.charger;
    double speed = 0.0;
    const auto step = static_cast<std::size_t>(decision_.mission_step);
    if (!decision_.homing && step < cfg_.mission.size()) {
      target = cfg_.mission[step].target;
      speed = cfg_.mission[step].speed_m_s;
    }
    const double heading = obs.pose ? wrap_2pi(obs.pose->yaw_rad) : 0.0;
    send(cat_.encode(task_enc_, agv_names::kTask, {{"Task", dbc_task_code(decision_)},
                              {"IssuingNode", cfg_.node},
                              {"TaskSequence", decision_.mission_step & 0xFF},
                              {"TargetX", target.x_m},
                              {"TargetY", target.y_m},
                              {"TargetHeading", heading},
                              {"SpeedLimit", speed * decision_.speed_factor}}));
  }
}

}  // namespace hil::bench
