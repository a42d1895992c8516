#pragma once
// Real nodes on a SocketCAN interface, joined to the virtual bus through their controllers
// there (a campaign's `external: {N: socketcan:can0}`, docs/bench.md "Real nodes on
// SocketCAN"). One gateway per interface, for every real node on it.
//
// The bench is a gateway between the two buses. Every frame the emulated nodes send on the
// virtual bus is written to the interface (`forward`), so the real nodes hear the vehicle;
// every frame from the interface that is not our own is a real node's: `Hooks::sender`
// names which (by the catalogue's senders, bench/campaign/senders.hpp), and it is handed to
// `Hooks::to_virtual_bus` to be sent by that node's controller. A frame that matches no
// real node is counted; with one real node on the interface it is that node's all the same
// (as every frame was before several could share one). For a wheel node the plant I/O of
// fixtures/firmware/hil_io.dbc runs on its `io` (an interface of its own, or the bus
// itself): HIL_ENCODER_N out, HIL_MOTOR_N in.
//
// Writes that meet a full interface queue (ENOBUFS) wait in a queue of our own and are
// retried; any other failure of the interface fails the node, with errno and context.

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "can/frame.hpp"
#include "can/socketcan.hpp"

namespace hil::bench {

/// An external node on a real CAN interface: a node on the table, behind a SocketCAN
/// adapter (docs/bench.md "Real nodes on SocketCAN"). The bench mirrors the virtual bus's
/// traffic onto `bus` and submits the node's frames from `bus` to its controller on the
/// virtual bus. A wheel node's plant I/O (HIL_ENCODER_N out, HIL_MOTOR_N
/// in, fixtures/firmware/hil_io.dbc) travels on `io`.
struct ExternalInterface {
  std::string bus;  // SocketCAN interface name, e.g. "can0"
  std::string io;   // interface of the plant I/O; the same as bus when not given; empty for nodes 5-8
  can::TimeNs io_period_ns = 0;  // HIL_ENCODER_N period: 1 ms on an I/O interface of its own, 10 ms on the bus
  std::string where;  // "FILE:LINE:COL" of its campaign entry, for errors found later
  std::string key;    // its campaign key, e.g. "scenarios[a].nodes.external.3"
};

/// HIL I/O channel identifiers (fixtures/firmware/hil_io.dbc), plus the node number.
inline constexpr std::uint32_t kHilEncoderId = 0x500;
inline constexpr std::uint32_t kHilMotorId = 0x510;

class SocketCanNode {
 public:
  struct Hooks {
    std::function<void(int node, const can::Frame&)> to_virtual_bus;  // a frame of real node `node`
    std::function<void(int node, double volts)> motor_voltage;        // its HIL_MOTOR_N
    /// Which of the interface's real nodes sent `frame` (0: none); unset, every frame is
    /// the first node's.
    std::function<int(const can::Frame&)> sender;
  };
  struct Member {
    int node = 0;
    ExternalInterface spec;
  };
  struct Stats {
    std::uint64_t from_node = 0;      // frames of the real nodes, into the virtual bus
    std::uint64_t to_node = 0;        // frames written to the bus interface
    std::uint64_t io_out = 0, io_in = 0;
    std::uint64_t queued_max = 0;     // deepest our write queue went
    std::uint64_t dropped = 0;        // writes given up (queue of kQueueLimit full)
    std::uint64_t error_frames = 0;   // error frames the interface reported
    std::uint64_t unmatched = 0;      // frames from the interface that match no real node
    std::array<std::uint64_t, 9> from_each{};  // from_node by node number (1..8)
    std::array<std::uint64_t, 9> io_in_each{}; // io_in by node number
    std::array<std::uint64_t, 9> io_out_each{};  // io_out by node number
    can::TimestampSource stamps = can::TimestampSource::none;  // of the frames received
  };

  /// Opens the interfaces; throws can::SocketCanError naming the interface and the cause.
  /// `calls` is the system-call seam of can::SocketCan (tests replace it). Every member's
  /// `spec.bus` is the same interface.
  SocketCanNode(std::vector<Member> members, Hooks hooks,
                const can::SocketCanSyscalls& calls = can::SocketCanSyscalls::system());
  /// One real node on its interface.
  SocketCanNode(int node, ExternalInterface spec, Hooks hooks,
                const can::SocketCanSyscalls& calls = can::SocketCanSyscalls::system())
      : SocketCanNode(std::vector<Member>{{node, std::move(spec)}}, std::move(hooks), calls) {}

  /// A frame of the virtual bus: on to the real bus, unless a real node of this interface
  /// sent it (it came from here).
  void forward(const can::Frame& frame);
  /// The plant's encoder sample for wheel node `node` (HIL_ENCODER_N), on its I/O interface.
  void send_io(int node, const can::Frame& frame);
  void send_io(const can::Frame& frame) { send_io(members_.front().node, frame); }
  /// Reads everything waiting, waiting up to timeout_ms for the first; retries queued
  /// writes. Throws can::SocketCanError when an interface fails.
  void poll(int timeout_ms);
  /// Controller state and counters of the bus interface (rtnetlink), for the report.
  std::string describe_link() const;

  /// The first member (the one real node, when it is alone).
  int node() const { return members_.front().node; }
  const ExternalInterface& spec() const { return members_.front().spec; }
  /// The spec of member `node`; throws std::out_of_range when it is none.
  const ExternalInterface& spec(int node) const;
  const std::vector<Member>& members() const { return members_; }
  const Stats& stats() const { return stats_; }
  /// The first member's plant I/O travels on the bus interface (or it has none).
  bool io_shares_bus() const;

  static constexpr std::size_t kQueueLimit = 256;
  static constexpr std::size_t kNoIo = static_cast<std::size_t>(-1);

 private:
  struct Channel {
    std::string name;
    can::SocketCan socket;
    std::deque<can::Frame> queue;  // waiting for room in the interface's queue
  };
  void write(Channel& c, const can::Frame& frame);
  void flush(Channel& c);
  /// Handles one received frame on channel `c` (0: the bus); false when there was none.
  bool take(std::size_t c, int timeout_ms);
  int member_index(int node) const;

  std::vector<Member> members_;
  std::vector<std::size_t> io_of_;  // per member: the channel of its plant I/O
  Hooks hooks_;
  std::vector<Channel> channels_;   // [0] the bus, then each I/O interface of its own
  Stats stats_;
};

}  // namespace hil::bench
