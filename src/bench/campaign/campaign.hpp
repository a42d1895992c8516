#pragma once
// Campaign files: scripted missions with faults on a timeline and the criteria each
// scenario's verdict is judged by. Format: docs/bench.md ("Campaign files").
//
// A campaign is read whole and checked before anything runs: an unknown key, a missing
// required key, a value of the wrong type or out of range is reported as
// "FILE:LINE:COLUMN: KEY: what was expected", every error in the file at once, and
// load_campaign() throws CampaignError without returning a campaign.

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "analyzer/rta.hpp"
#include "bench/bus/tx_driver.hpp"
#include "bench/io/socketcan_node.hpp"
#include "bench/nodes/mission.hpp"
#include "can/dbc.hpp"
#include "can/frame.hpp"

namespace hil::bench {

enum class NodeMode : std::uint8_t { emulated, external, absent };
const char* to_string(NodeMode mode);

enum class Sensor : std::uint8_t { laser, ultrasonic, imu, rf_wire, battery };
const char* to_string(Sensor sensor);

struct Fault {
  enum class Kind : std::uint8_t {
    node_crash,        // the node's firmware stops (silent on the bus) until `until`
    bus_off,           // bit errors injected into the node's frames until it goes bus-off
    sensor_failure,    // a sensor returns nothing until `until`
    frame_corruption,  // each frame on the bus is corrupted with probability `rate`
    low_friction,      // a patch of floor becomes slippery
    battery_drain,     // the battery loses charge at `drain_v_per_s`
  };
  Kind kind = Kind::node_crash;
  TimeNs at_ns = 0;
  std::optional<TimeNs> until_ns;  // recovery time; absent = for the rest of the run
  int node = 0;                    // node_crash, bus_off; frame_corruption: 0 = any node
  Sensor sensor = Sensor::laser;   // sensor_failure
  double rate = 0.0;               // frame_corruption: probability per frame, 0..1
  FrictionPatch patch;             // low_friction
  double drain_v_per_s = 0.0;      // battery_drain
  int line = 0;                    // where it was written, for evidence
};
const char* to_string(Fault::Kind kind);

struct Criteria {
  struct Goal {
    std::optional<Vec2> at;   // absent: the last go_to target (or the charger for home)
    double within_m = 0.3;
    double within_s = 60.0;
  };
  std::optional<Goal> goal_reached;
  bool no_collision = false;
  std::optional<double> bus_load_max_pct;
  std::map<std::string, double> jitter_max_ms;   // message name -> limit ("*" for all)
  std::map<std::string, double> latency_max_ms;  // message name -> limit ("*" for all)
  std::optional<double> slip_detected_within_s;  // after entering a low-friction patch
  bool no_error_passive = false;                 // unless injected on that node
  std::vector<int> no_commands_to;               // wheel nodes that must get no command
  struct Stop {
    double max_speed_m_s = 0.02;
  };
  std::optional<Stop> stopped_while_blind;       // both obstacle sensors down -> stop
  std::optional<bool> rf_guidance;               // navigation used the RF wire only
  std::optional<double> min_obstacle_clearance_m;
  std::optional<bool> normal_wheels_on_rough;
  std::optional<double> rough_switch_within_s;   // from entering rough floor to WHEEL_MODE_CMD normal
  bool no_lateral_on_normal_wheels = false;      // no WHEELn_CMD set asks for sideways motion
  bool switch_back_on_smooth = false;            // the Mecanum wheels return off the rough floor
  /// Every periodic message an external node sends: |mean period / GenMsgCycleTime - 1|
  /// in percent must stay within this.
  std::optional<double> cycle_time_tolerance_pct;
  /// Every present node's heartbeat is heard, never more than kHeartbeatTimeoutNs apart
  /// (from the start of the run to its end).
  bool heartbeats_present = false;
  /// At most one node issues TASK at a time (criteria/single_supervisor.hpp); on unless
  /// a scenario says `single_supervisor: false`.
  bool single_supervisor = true;
};

/// An external node played by a firmware process (bench/firmware_process.hpp) joined
/// through the bridge. In argv, {bus}, {io} and {node} are replaced by the bridge specs
/// ("socketcand:127.0.0.1:PORT:can0", "...:io0") and the node number.
struct ExternalProcess {
  std::vector<std::string> argv;
  bool restart = false;  // restart it when it ends; otherwise the node is failed
};

struct ScanSettings {
  std::uint32_t baud = 38400;
  int angle_deg = 180;
  int resolution_cdeg = 100;
};

struct Scenario {
  std::string name;
  std::string description;
  World world;
  Pose2 start;
  std::vector<Task> mission;
  std::array<NodeMode, kNodeCount> nodes{};  // all emulated by default
  /// For external nodes played by a process (nodes.external as a map); runs in real time.
  std::array<std::optional<ExternalProcess>, kNodeCount> processes{};
  /// For external nodes on a real interface ("socketcan:IFACE"); runs in real time.
  std::array<std::optional<ExternalInterface>, kNodeCount> interfaces{};
  /// Node i is played outside the bench (a process or a real node), so its traffic is its own.
  bool played_outside(std::size_t i) const { return processes[i].has_value() || interfaces[i].has_value(); }
  std::vector<Fault> faults;
  std::uint64_t seed = 1;
  TimeNs duration_ns = 60'000'000'000;
  double battery_v = 25.2;   // no-load voltage at the start
  double low_battery_v = 22.0;
  ScanSettings laser;
  /// How the emulated firmware drives its MCP2515's TX buffers (bench/bus/tx_driver.hpp):
  /// careful (the default: the best pending frame is always offered) or buffer-order (the
  /// firmware of earlier versions, which inverts priorities inside a node).
  TxPolicy tx_policy = TxPolicy::careful;
  Criteria criteria;
  /// DBC signals report.html plots over time (`plot_signals: [MESSAGE.Signal, ...]`, in
  /// the scenario or in defaults); empty: kDefaultPlotSignals.
  struct PlotSignal {
    std::string message, signal;
    int line = 0, column = 0;  // where the file names it (0: a default)
  };
  std::vector<PlotSignal> plot_signals;
  int line = 0;
};

/// The signals plotted when a scenario names none: the four wheel speeds (encoder pulse
/// rates), the battery's no-load voltage, the supervisor's task and the slip flag.
inline constexpr const char* kDefaultPlotSignals[] = {
    "WHEEL1_STATUS.EncoderPulseRate", "WHEEL2_STATUS.EncoderPulseRate", "WHEEL3_STATUS.EncoderPulseRate",
    "WHEEL4_STATUS.EncoderPulseRate", "BATTERY_STATUS.NoLoadVoltage",   "TASK.Task",
    "IMU_MOTION.SlipDetected"};
/// The signals a scenario's report plots (its own or the defaults).
std::vector<Scenario::PlotSignal> plot_signals_of(const Scenario& scenario);

/// The scenario's injected bus errors as Tindell and Burns' error model (docs/rta.md):
/// each bus_off fault hits every frame of its node until bus-off, 32 errors (TEC +8 each,
/// error passive at 128, bus-off above 255), a burst. Empty when the scenario injects
/// errors no such model bounds (frame_corruption: random, unbounded in count); a scenario
/// without injected errors gives a model with no errors.
std::optional<analyzer::ErrorModel> injected_error_model(const Scenario& scenario);

/// The longest scenario name: it names a folder (scenarios/NAME) and files beside it.
inline constexpr std::size_t kMaxScenarioNameChars = 64;

/// Why `name` cannot be a scenario's name, or empty if it can: 1 to kMaxScenarioNameChars
/// characters of A-Z a-z 0-9 . _ -, starting with a letter or digit (so never "", ".",
/// "..", a hidden file or an option). A scenario's folder is built from its name only
/// after this check (the campaign reader, and merge for names read from summary.json).
std::string scenario_name_problem(std::string_view name);

struct Campaign {
  std::string name;
  std::string path;
  std::vector<Scenario> scenarios;
};

/// Every error found in a campaign file, one per line, each "FILE:LINE:COL: KEY: ...".
class CampaignError : public std::runtime_error {
 public:
  CampaignError(std::vector<std::string> errors);
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::vector<std::string> errors_;
};

/// Every plot_signals entry the catalogue lacks, as located errors ("FILE:LINE:COL: error:
/// ..."); empty when all are there. The runner refuses a campaign with any.
std::vector<std::string> check_plot_signals(const Campaign& campaign, const can::Database& catalogue);

/// Reads and checks `path`; throws CampaignError (or std::runtime_error if unreadable).
Campaign load_campaign(const std::string& path);
/// Same from text; `filename` is used in messages.
Campaign parse_campaign(const std::string& text, const std::string& filename);

}  // namespace hil::bench
