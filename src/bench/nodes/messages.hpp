#pragma once
// The one place where node firmware turns values into frames and back: every message goes
// through the DBC catalogue (fixtures/agv.dbc) and the signal codec of src/can, by message
// and signal name. No payload byte is packed by hand anywhere in the firmware.
//
// Body frame in the catalogue is the paper's: x' to the right, y' forward. The firmware
// and the supervisor use the plant's (x forward, y left); the conversions live in the
// node code next to each message and are named there.

#include <array>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bench/nodes/mission.hpp"
#include "can/dbc.hpp"
#include "can/signal_codec.hpp"

namespace hil::bench {

/// One frame of a catalogue message. Its signals are decoded when asked for (a node
/// reads a few signals of the frames it hears, and ignores most of them).
class Decoded {
 public:
  const can::Message* message = nullptr;
  /// Physical value of `signal`; throws std::out_of_range if the message has none, or has
  /// it in a multiplexer group the frame does not select.
  double get(std::string_view signal) const;
  bool flag(std::string_view signal) const { return get(signal) > 0.5; }
  /// get(signal.name), without the search by name: `signal` is a signal of this frame's
  /// message that Catalogue::resolve gave (a name unique in the message).
  double get(const can::Signal& signal) const;
  /// get(*resolved), or get(name) where Catalogue::resolve gave null.
  double get(const can::Signal* resolved, std::string_view name) const {
    return resolved != nullptr ? get(*resolved) : get(name);
  }
  /// Every signal the frame holds, in the message's order (can::decode_message).
  std::vector<can::DecodedSignal> signals() const;

 private:
  friend class Catalogue;
  std::array<std::uint8_t, 8> payload_{};
  std::uint8_t size_ = 0;
  std::uint64_t word_ = 0;  // can::payload_word of the payload, read by every get()
  // Readers ask for a message's signals mostly in its order: with names unique in the
  // message (as the DBC reader ensures), the search for a name starts after the last one
  // found. Otherwise (a Database built by hand) the first match from the start counts.
  // (So a Decoded is read by one thread at a time, as each node and recorder reads its own.)
  bool unique_names_ = false;
  mutable std::size_t next_ = 0;
  std::span<const std::uint8_t> payload() const { return {payload_.data(), size_}; }
};

/// What a call site of Catalogue::encode keeps between calls: the message's encoder
/// (can::MessageEncoder), built at the first call from the names it gives and built again
/// only when a call names another message or other signals.
class EncoderCache {
 private:
  friend class Catalogue;
  can::MessageEncoder encoder_;
  std::vector<std::string> names_;
};

class Catalogue {
 public:
  /// Loads a DBC file; throws can::DbcError.
  explicit Catalogue(const std::string& dbc_path);
  explicit Catalogue(can::Database db);

  const can::Database& db() const { return db_; }
  /// The message named `name`; throws std::out_of_range if the catalogue has none.
  const can::Message& message(std::string_view name) const;
  /// The position of `m`, a message of db(), in db().messages (for tables per message).
  std::size_t index_of(const can::Message& m) const { return static_cast<std::size_t>(&m - db_.messages.data()); }

  using Values = std::initializer_list<std::pair<std::string_view, double>>;
  /// A frame of `message` with the given physical values; other signals take their
  /// start values. Out-of-range values are clamped to the signal's range (a sensor
  /// beyond its scale reports full scale, as the catalogue's comments say).
  can::Frame encode(const can::Message& message, Values values) const;
  can::Frame encode(std::string_view name, Values values) const {
    return encode(message(name), values);
  }
  /// The same frame, with the signal layout kept in `cache` from one call to the next:
  /// for the periodic frames of the firmware, no lookup by name and no allocation per frame.
  can::Frame encode(EncoderCache& cache, std::string_view name, Values values) const;
  /// The message's encoder for these signals (values by position), with encode()'s options.
  can::MessageEncoder encoder(const can::Message& message, std::span<const std::string_view> signals) const;
  /// Reads `frame` into `out`; false (and out.message null) if the catalogue does not
  /// know the identifier. Throws std::invalid_argument, as can::decode_message does, for a
  /// payload too short for the message's signals.
  bool decode(const can::Frame& frame, Decoded& out) const;
  /// The signal `name` of `message` (a message of db()) for Decoded::get(const Signal&),
  /// resolved once for the frames of the message a reader will hear; null when the
  /// message has no such signal or does not name its signals uniquely (read by name then).
  const can::Signal* resolve(const can::Message& message, std::string_view name) const;

  /// The node number of a transmitter named in the catalogue. The rule: node N is the
  /// N-th node of the DBC's `BU_` list, for N = 1..kNodeCount (agv.dbc: WHEEL1 WHEEL2
  /// WHEEL3 WHEEL4 IMU LASER RFWIRE ULTRASONIC); 0 for any other name (BENCH, unknown).
  int node_number(std::string_view transmitter) const;
  /// The name the signal's value table (`VAL_`) gives `raw`, or "?" when it gives none.
  std::string value_name(std::string_view message, std::string_view signal, std::int64_t raw) const;
  /// The raw value the signal's value table names `name`; throws std::out_of_range if none.
  std::int64_t value_of(std::string_view message, std::string_view signal, std::string_view name) const;

 private:
  void index_messages();

  can::Database db_;
  /// Per message of db_: every signal lies within its first min(DLC, 8) bytes, so a
  /// payload of DLC bytes holds them all and a signal can be decoded when asked for.
  std::vector<bool> decodable_;
  /// Per message of db_: no two of its signals share a name.
  std::vector<bool> unique_names_;
};

/// Names of the catalogue's messages and signals the bench itself watches (the firmware
/// names its own next to each message it packs).
namespace agv_names {
inline constexpr std::string_view kTask = "TASK";                // the supervisor's task
inline constexpr std::string_view kTaskSignal = "Task";          // its value table names the tasks
inline constexpr std::string_view kHomeToCharger = "HomeToCharger";  // the Task value of homing
inline constexpr std::string_view kIssuingNode = "IssuingNode";  // who supervises
inline constexpr std::string_view kImuMotion = "IMU_MOTION";
inline constexpr std::string_view kSlipDetected = "SlipDetected";
inline constexpr std::string_view kRoughFloor = "RoughFloor";
inline constexpr std::string_view kWheelModeCmd = "WHEEL_MODE_CMD";
inline constexpr std::string_view kRequestedWheelSet = "RequestedWheelSet";
inline constexpr std::string_view kTargetSpeed = "TargetSpeed";
/// WHEELw_CMD, the command to wheel node w (1..4).
std::string wheel_command(int wheel);
/// HEARTBEAT_Nn, node n's heartbeat (1..8).
std::string heartbeat(int node);
/// The messages the emulated nodes send and the bench watches: a catalogue without one of
/// them cannot fly the vehicle (hilbench refuses it before any scenario runs).
std::vector<std::string> required_messages();
}  // namespace agv_names

/// Default location of the catalogue in the source tree.
std::string default_dbc_path();

}  // namespace hil::bench
