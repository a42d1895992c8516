#pragma once
// Emulated node firmware: the common part every node of the paper carries (heartbeat with
// its error registers, the supervisory competency, a software transmit queue in front of
// the controller's three TX buffers) and the node's own I/O, which the bench connects to
// the plant (sensor emulation) or a test connects to fakes.
//
// A node talks to the bus only through NodePort, the subset of the controller port
// (bench/bus/can_port.hpp) the firmware uses; CanPortLink adapts the MCP2515 model to it.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <queue>
#include <string>
#include <vector>

#include "bench/nodes/messages.hpp"
#include "bench/scheduler.hpp"
#include "bench/nodes/supervisor.hpp"
#include "can/error_frame.hpp"
#include "can/frame.hpp"

namespace hil::bench {

struct PortStatus {
  int tec = 0;
  int rec = 0;
  std::uint8_t eflg = 0;
  can::ControllerState state = can::ControllerState::error_active;
};

/// What firmware needs of its CAN controller.
class NodePort {
 public:
  virtual ~NodePort() = default;
  virtual TimeNs now() const = 0;
  /// Loads a free TX buffer; false when all three are busy, or bus-off, or silent.
  virtual bool try_send(const can::Frame& frame) = 0;
  /// Called for every received frame, at its end-of-frame time.
  virtual void on_receive(std::function<void(const can::Frame&, TimeNs)> callback) = 0;
  /// Called when a TX buffer becomes free (sent, aborted, dropped at bus-off).
  virtual void on_tx_free(std::function<void()> callback) = 0;
  virtual PortStatus status() const = 0;
  /// Node crash: the firmware stops driving the controller (no TX, no RX handling).
  virtual void set_silent(bool silent) = 0;
  /// Called when the controller enters bus-off.
  virtual void on_bus_off(std::function<void()> callback) = 0;
};

// ---- the node's local hardware, as its firmware sees it ----

struct WheelHw {
  std::function<void(double)> set_voltage;      // V across the motor
  std::function<void(bool)> set_powered;        // false: driver off, wheel coasts
  std::function<std::int64_t()> encoder_counts; // quadrature edges, motor shaft
  std::function<double()> current_a;
  std::function<void(bool)> set_normal_wheel;   // true: lower the normal wheel
  std::function<int()> wheel_mode;              // 0 Mecanum, 1 normal, 2 switching
};

struct ImuReading {
  bool ok = false;
  double accel_x_m_s2 = 0, accel_y_m_s2 = 0;  // body x forward, y left (specific force)
  double accel_z_m_s2 = 0;                     // body z up (about +9.81 at rest)
  double gyro_x_rad_s = 0, gyro_y_rad_s = 0;   // roll and pitch rates
  double gyro_z_rad_s = 0;
};
struct ImuHw {
  std::function<ImuReading()> read;
};

/// The laser node's serial line to the scanner.
struct LaserHw {
  std::function<void(TimeNs, const std::vector<std::uint8_t>&)> write;  // host -> scanner
  /// The bytes arrived by t, into the buffer (cleared first; the node reuses it).
  std::function<void(TimeNs, std::vector<std::uint8_t>&)> read;
};

struct UltrasonicReadingHw {
  bool ok = false;
  std::array<double, 4> range_m{};  // front, left, right, rear; +inf: no echo
};
struct UltrasonicHw {
  std::function<UltrasonicReadingHw()> read;
};

struct RfReadingHw {
  bool ok = false;
  bool on_wire = false;
  double offset_left_m = 0;   // wire to the left of the sensor, m
  double heading_rad = 0;     // wire direction towards the charger, from body x, CCW
  double strength_pct = 0;
  bool at_charger = false;
};
struct RfBatteryHw {
  std::function<RfReadingHw()> read_rf;
  std::function<std::optional<double>()> battery_no_load_v;  // nullopt: sensor failed
  std::function<double()> battery_soc;
};

/// Vehicle geometry the firmware is built with (the plant's defaults).
struct VehicleConstants {
  double half_wheelbase_m = 0.30;
  double half_track_m = 0.25;
  double wheel_radius_m = 0.10;
  double counts_per_motor_rad = 500.0 * 4 / (2 * 3.14159265358979323846);
  double gear_ratio = 20.0;
  double motor_ke_v_s_rad = 0.06;  // back-EMF constant at the motor shaft
  double max_voltage_v = 24.0;
  /// Odometry calibration: measured travel / encoder travel along body x and y. Mecanum
  /// rollers creep sideways, so lateral encoder odometry over-reads; the factors come from
  /// a calibration drive on the bench plant (docs/bench.md, "Odometry calibration").
  double odometry_gain_x = 1.0;
  double odometry_gain_y = 0.955;
  double counts_per_wheel_rad() const { return counts_per_motor_rad * gear_ratio; }
};

/// Two rules of node 5's firmware that earlier versions lacked (docs/bench.md, "The paper
/// campaign across seeds"); each can be switched off so that a test shows what it failed.
struct InertialRules {
  /// The wheel speed commands heard on the bus restart the rough detector's steady test.
  bool steady_restart_on_commands = true;
  /// On the normal wheels: their own kinematics (no sideways rolling, no Mecanum gains)
  /// and the encoders as the velocity even while slip is flagged. Off: the Mecanum
  /// kinematics whatever the set, and the inertial velocity while slip is flagged.
  bool wheel_set_odometry = true;
  /// On the normal wheels: the position corrected from LASER_OBSTACLES' sector minima
  /// against the map's obstacles (the encoders do not see the skid of the turns).
  bool laser_map_fix = true;
};

/// What every node knows at start-up (its configuration).
struct NodeConfig {
  int node = 1;  // 1..8
  std::vector<Task> mission;
  World world;
  Pose2 home;             // start pose: the inertial node's initial pose
  double low_battery_v = 22.0;
  VehicleConstants vehicle;
  std::uint32_t laser_baud = 38400;
  int laser_angle_deg = 180;
  int laser_resolution_cdeg = 100;
  InertialRules inertial;  // node 5 only
};

/// Counts a node keeps about itself (for tests and evidence).
struct NodeCounters {
  std::uint64_t tx_queued = 0, tx_dropped = 0, rx_frames = 0;
  std::uint64_t commands_sent = 0;
};

class NodeFirmware {
 public:
  NodeFirmware(NodeConfig config, Scheduler& scheduler, NodePort& port, const Catalogue& cat);
  virtual ~NodeFirmware();
  NodeFirmware(const NodeFirmware&) = delete;
  NodeFirmware& operator=(const NodeFirmware&) = delete;

  /// Power-up at `t_ns`: schedules the node's tasks.
  void start(TimeNs t_ns);
  /// Crash (true) or reboot (false) at now().
  void set_crashed(bool crashed);
  bool crashed() const { return crashed_; }
  /// The node went bus-off and keeps off the bus until it is reset (set_crashed).
  bool bus_off_latched() const { return bus_off_latched_; }

  int node() const { return cfg_.node; }
  const Decision& last_decision() const { return decision_; }
  const NodeCounters& counters() const { return counters_; }

 protected:
  /// Node-specific start-up and periodic tasks (the base has scheduled heartbeat and
  /// supervisor already).
  virtual void start_tasks() {}
  /// Node-specific reception (after the base's).
  virtual void received(const Decoded&, TimeNs) {}
  /// Node-specific state to drop on a crash.
  virtual void crashed_hook() {}
  /// Application state for the heartbeat (1 operational, 2 degraded, 3 fault).
  virtual int app_state() const { return 1; }
  virtual bool local_io_ok() const { return true; }

  /// Runs `task` every `period_ns` from `first_ns`, while the node is not crashed.
  void every(TimeNs period_ns, TimeNs first_ns, std::function<void()> task);
  /// Queues a frame for transmission (priority by identifier, as the MCP2515's TXP
  /// would be set from it); sent as TX buffers free.
  void send(const can::Frame& frame);
  TimeNs now() const { return scheduler_.now(); }

  NodeConfig cfg_;
  Scheduler& scheduler_;
  NodePort& port_;
  const Catalogue& cat_;
  NodeCounters counters_;

 private:
  void on_frame(const can::Frame& frame, TimeNs t);
  void pump();
  void heartbeat();
  void supervise();
  Observations observations() const;

  struct Periodic {
    TimeNs period_ns;
    std::function<void()> task;
    TimeNs next_ns;  // the grid time of the task's pending run in the current epoch
  };
  void schedule_periodic(std::size_t index, TimeNs at);
  void run_periodic(std::uint32_t index, std::uint32_t epoch);

  bool crashed_ = false;
  bool bus_off_latched_ = false;
  TimeNs listen_until_ns_ = 0;  // after boot: hear a heartbeat round before taking charge
  TimeNs lower_task_ns_ = -1;   // last TASK heard from a lower-numbered node
  std::uint32_t epoch_ = 0;  // bumps on every crash, so old task chains stop
  TimeNs started_ns_ = 0;
  std::vector<Periodic> periodic_;
  std::vector<TimeNs> first_;
  struct ByPriority {
    bool operator()(const std::pair<std::uint64_t, can::Frame>& a,
                    const std::pair<std::uint64_t, can::Frame>& b) const {
      return a.second.id != b.second.id ? a.second.id > b.second.id : a.first > b.first;
    }
  };
  std::priority_queue<std::pair<std::uint64_t, can::Frame>,
                      std::vector<std::pair<std::uint64_t, can::Frame>>, ByPriority>
      txq_;
  std::uint64_t tx_serial_ = 0;
  Decoded decoded_;
  // What the common part does with each catalogue message (by Catalogue::index_of),
  // classified once by name instead of comparing names for every frame heard.
  enum class HeardKind : std::uint8_t { other, heartbeat, task, pose, motion, velocity, laser, ultrasonic, rf, battery };
  std::vector<HeardKind> heard_kind_;
  // The signals the common part reads of each message (by Catalogue::index_of), in the
  // order of kHeardSignalNames (node.cpp), resolved once: null where read by name.
  static constexpr std::size_t kMaxHeardSignals = 6;
  std::vector<std::array<const can::Signal*, kMaxHeardSignals>> heard_signals_;
  // The names and encoders of the frames the common part sends.
  std::string heartbeat_name_;
  std::array<std::string, 4> command_names_;
  EncoderCache heartbeat_enc_, mode_enc_, task_enc_;
  std::array<EncoderCache, 4> command_enc_;

  // The supervisory competency.
  HealthTracker health_;
  Supervisor supervisor_;
  Decision decision_;
  std::uint8_t heartbeat_counter_ = 0;
  std::uint8_t cmd_counter_ = 0;
  int bus_off_count_ = 0;
  bool was_bus_off_ = false;
  TimeNs last_task_sent_ns_ = -1;
  bool normal_requested_ = false;
  std::uint8_t mode_sequence_ = 0;

  // What the node has heard (time of reception; -1 = never).
  struct Heard {
    TimeNs pose_ns = -1, motion_ns = -1, velocity_ns = -1, laser_ns = -1, ultra_ns = -1,
           rf_ns = -1, battery_ns = -1;
    Pose2 pose;
    bool pose_valid = false;
    double heading = 0, yaw_rate = 0;
    bool imu_valid = false, slip = false, rough = false;
    double vx = 0, vy = 0;  // body, plant convention
    std::array<double, 8> laser{};
    bool laser_valid = false;
    std::array<double, 8> ultra{};
    bool ultra_valid = false;
    RfReadingHw rf;
    double battery_v = 0;
  } heard_;
};

/// The firmware of node `config.node` (1-4 wheel, 5 inertial, 6 laser, 7 RF/battery,
/// 8 ultrasonic) with its hardware; only the matching hardware member is used.
struct NodeHardware {
  WheelHw wheel;
  ImuHw imu;
  LaserHw laser;
  RfBatteryHw rf;
  UltrasonicHw ultrasonic;
};
std::unique_ptr<NodeFirmware> make_firmware(NodeConfig config, Scheduler& scheduler,
                                            NodePort& port, const Catalogue& cat,
                                            NodeHardware hardware);

}  // namespace hil::bench
