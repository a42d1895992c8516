#pragma once
// Campaign files: scripted missions with faults on a timeline and the criteria each
// scenario's verdict is judged by. Format: docs/bench.md ("Campaign files").
//
// A campaign is read whole and checked before anything runs: an unknown key, a missing
// required key, a value of the wrong type or out of range is reported as
// "FILE:LINE:COLUMN: KEY: what was expected", every error in the file at once, and
// load_campaign() throws CampaignError without returning a campaign.

#include <any>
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
#include "bench/nodes/node.hpp"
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

/// A scenario's criteria: per campaign key, the setting its criterion's unit read
/// (bench/campaign/criteria/criterion.hpp); only the unit knows the setting's type. A key
/// the scenario (or its defaults) does not mention takes the unit's default (on or off);
/// a key turned off (`single_supervisor: false`) is mentioned with no setting.
class Criteria {
 public:
  /// The setting of `key`, or nullptr when not set or not a T.
  template <class T>
  const T* find(std::string_view key) const {
    const auto it = settings_.find(key);
    return it == settings_.end() ? nullptr : std::any_cast<T>(&it->second);
  }
  /// The scenario mentions `key` (set or turned off).
  bool mentions(std::string_view key) const { return settings_.find(key) != settings_.end(); }
  template <class T>
  void set(std::string key, T setting) {
    settings_[std::move(key)] = std::any(std::move(setting));
  }
  void turn_off(std::string key) { settings_[std::move(key)].reset(); }

 private:
  std::map<std::string, std::any, std::less<>> settings_;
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
  /// Node 5's rules (nodes/node.hpp); not in campaign files: tests switch one off to run
  /// the earlier firmware and show what it failed.
  InertialRules inertial;
  Criteria criteria;
  /// DBC signals report.html plots over time (`plot_signals: [MESSAGE.Signal, ...]`, in
  /// the scenario or in defaults); empty: the defaults (plot_signals_of).
  struct PlotSignal {
    std::string message, signal;
    int line = 0, column = 0;  // where the file names it (0: a default)
  };
  std::vector<PlotSignal> plot_signals;
  int line = 0;
};

/// The signals a scenario's report plots: its own, or the defaults cananalyze plots too
/// (analyzer::kDefaultPlotSignals, analyzer/signals.hpp: the four wheel speeds, the
/// battery's no-load voltage, the supervisor's task and the slip flag).
std::vector<Scenario::PlotSignal> plot_signals_of(const Scenario& scenario);

/// How a frame_corruption fault (each frame hit independently with probability `rate`)
/// becomes a bound on the errors in a window (docs/rta.md, "Injected errors"): in any
/// window of `window_ns` at most M = floor(window / C_min) + 1 frames start (C_min the
/// shortest frame, 47 bit times: a frame with no data, unstuffed, with its intermission);
/// the number hit is at most k, the smallest k with P(Binomial(M, rate) > k) <= exceedance.
/// The bound holds with probability at least 1 - exceedance per window, not always: random
/// errors have no deterministic bound.
struct CorruptionBound {
  double exceedance = 1e-9;
  double window_ns = 1e9;
  std::int64_t bitrate_bps = 125'000;
};

/// The smallest k with P(Binomial(frames, p) > k) <= exceedance (frames when p is 1).
/// Throws std::invalid_argument for p outside [0, 1], exceedance outside (0, 1) or
/// frames outside 0..10^7.
std::int64_t corrupted_frames_bound(std::int64_t frames, double p, double exceedance);

/// The scenario's injected bus errors as Tindell and Burns' error model (docs/rta.md):
/// each bus_off fault hits every frame of its node until bus-off, 32 errors (TEC +8 each,
/// error passive at 128, bus-off above 255), a burst; the frame_corruption faults together
/// (their rates summed, a union bound) at most k errors in any window (CorruptionBound),
/// modelled as a burst of k and then one every window / k, which covers k in every window
/// and more in every longer one. A scenario without injected errors gives a model with no
/// errors.
analyzer::ErrorModel injected_error_model(const Scenario& scenario, const CorruptionBound& corruption = {});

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

class Catalogue;

/// Reads and checks `path`; throws CampaignError (or std::runtime_error if unreadable).
/// With a catalogue, every message, signal and node name of the criteria is resolved
/// against it ("unknown message 'WHEEL1_CDM' (did you mean WHEEL1_CMD?)"); without one
/// (fuzzing, tests of the format) names are taken as written.
Campaign load_campaign(const std::string& path, const Catalogue* catalogue = nullptr);
/// Same from text; `filename` is used in messages.
Campaign parse_campaign(const std::string& text, const std::string& filename, const Catalogue* catalogue = nullptr);

}  // namespace hil::bench
