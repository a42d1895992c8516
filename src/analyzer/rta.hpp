#pragma once
// Worst-case response-time analysis for CAN with fixed priorities (priority = identifier).
// docs/rta.md has the equations, the assumptions and the sources; in short:
//
//   * the revised analysis of R. I. Davis, A. Burns, R. J. Bril, J. J. Lukkien, "Controller
//     Area Network (CAN) schedulability analysis: Refuted, revisited and revised",
//     Real-Time Systems 35 (2007) 239-272, section 3, for messages whose node offers its
//     highest-priority ready message to every arbitration (a priority-ordered queue whose
//     driver keeps the TX buffers' priorities in identifier order and aborts a lower one
//     for a higher one, or a node with no more messages than TX buffers);
//   * for every other node (FIFO queue, buffer-order refill, no abort) the bound for
//     work-conserving queues of R. I. Davis, N. Navet, WFCS 2012 (after Davis, Kollmann,
//     Pollex, Slomka, ECRTS 2011): a message of such a node is analysed at the priority of
//     the node's lowest-priority message, every other message of the node interfering;
//   * the error term E(t) of K. Tindell, A. Burns, "Guaranteeing message latencies on
//     Controller Area Network" (1994): a burst of n errors, then one every T_err, each
//     costing an error signal plus the retransmission of the longest frame that can be hit.
//
// Per message m (equations as in docs/rta.md):
//   C_m  worst-case transmission time, 55 + 10 n bits (80 + 10 n extended) incl. the 3-bit
//        intermission (can/frame_length.hpp), or the exact length of a known payload;
//   B_m  the longest frame of lower priority than the level of m (any frame that can be on
//        the bus: periodic, sporadic, event without a bound, frames only a trace shows);
//   t_m  the busy period, t = B_m + sum_{k in I(m) + m} ceil((t + J_k) / T_k) C_k + E(t);
//   w_m(q) = B_m + q C_m + sum_{k in I(m)} ceil((w + J_k + tau) / T_k) C_k + E(w + C_m);
//   R_m  max over q < ceil((t_m + J_m) / T_m) of J_m + w_m(q) - q T_m + C_m.
// Times are real numbers on input (ns as double); the analysis works in integer
// picoseconds, every duration that enters a bound rounded up (C, J, E, the bit time) and
// every period and deadline rounded down, so the bound is never on the unsafe side. The
// results are in ns, rounded up.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "can/fd_bitstream.hpp"
#include "can/frame.hpp"

namespace hil::analyzer {

using can::TimeNs;

/// How instances of a message arrive.
enum class Arrival : std::uint8_t {
  periodic,   // every T (GenMsgCycleTime)
  sporadic,   // at least T apart (a minimum inter-arrival time)
  unbounded,  // an event message (or a frame only a trace shows) with no known minimum
              // inter-arrival time: it blocks, and whatever it can interfere with has no bound
};
const char* to_string(Arrival arrival);

/// One message of the set.
struct RtaMessage {
  std::string name;            // for reports; may be empty
  std::uint32_t id = 0;        // identifier = priority (lower wins)
  bool extended = false;       // 29-bit identifier
  int data_bytes = 8;          // n, 0..8 (0 for remote frames); CAN FD: one of the FD lengths 0..64
  bool fd = false;             // a CAN FD frame (C from its worst-case FD length, per phase)
  bool brs = false;            // CAN FD with bit rate switch: the data phase at the data bitrate
  Arrival arrival = Arrival::periodic;
  double period_ns = 0;        // T_m: the cycle, or the minimum inter-arrival; > 0 unless unbounded
  double jitter_ns = 0;        // J_m, queuing jitter, >= 0
  std::optional<double> deadline_ns;  // D_m; T_m when unset
  std::string sender;          // transmitting node: picks its TransmitPath
  /// The exact on-wire length in bits (SOF through the 3-bit intermission) when the payload
  /// is known, e.g. in a simulation; unset: the worst case for data_bytes. Classical
  /// frames only.
  std::optional<int> frame_bits;
  /// A frame the analysis must count (blocking, interference) but whose own bound nobody
  /// asked for (a frame only the trace shows): reported all the same.
  bool from_trace = false;
};

/// The firmware's queue in front of the controller's TX buffers.
enum class QueuePolicy : std::uint8_t {
  priority,      // a priority-ordered software queue
  fifo,          // first in, first out
  buffer_order,  // buffers refilled as they free; the controller picks by TXP, then buffer number
};
const char* to_string(QueuePolicy policy);

/// A node's transmit path (a DBC cannot hold it).
struct TransmitPath {
  std::string node;            // the DBC's transmitter name
  int tx_buffers = 3;          // MCP2515: TXB0..2
  QueuePolicy policy = QueuePolicy::priority;
  bool abort = true;           // the driver aborts a lower-priority buffered frame for a higher one
  bool txp_by_id = true;       // buffer priorities (TXP) always follow the identifiers
  /// True when the node offers its highest-priority ready message to every arbitration, the
  /// assumption of Davis et al. 2007, given `messages` messages of this node.
  bool offers_highest(int messages) const;
};

/// Tindell and Burns' error model: at most `burst` errors at once, then one every
/// interval_ns (0: no sporadic errors). Each costs error_frame_bits bit times plus the
/// retransmission of the longest frame of the level that can be hit.
struct ErrorModel {
  int burst = 0;
  double interval_ns = 0;
  int error_frame_bits = 31;   // docs/rta.md: 6 + 6 superposed flag bits, 8 delimiter, 3 intermission, 8 suspend
  bool any() const { return burst > 0 || interval_ns > 0; }
};

struct RtaOptions {
  std::int64_t bitrate_bps = 125'000;
  /// CAN FD: the data phase's bitrate for frames with BRS; 0: the bitrate.
  std::int64_t data_bitrate_bps = 0;
  can::FdFormat fd_format = can::FdFormat::iso;
  /// Iteration guard: a busy period longer than this is treated as not converging.
  TimeNs horizon_ns = 3'600'000'000'000;  // one hour
  ErrorModel errors;
  std::vector<TransmitPath> transmit;  // nodes not listed: priority queue, careful driver
};

struct RtaResult {
  RtaMessage message;
  TimeNs transmission_ns = 0;   // C_m, rounded up
  TimeNs blocking_ns = 0;       // B_m, rounded up
  TimeNs deadline_ns = 0;       // D_m as used, rounded down (0 for an unbounded arrival)
  /// The analysis used: "davis2007" or "work-conserving" (at the node's lowest priority).
  std::string method;
  std::optional<std::uint32_t> level_id;  // work-conserving: the node's lowest-priority identifier
  bool converged = false;       // the busy period converged within the horizon
  TimeNs busy_period_ns = 0;    // t_m (valid when converged)
  std::int64_t instances = 0;   // Q_m (valid when converged)
  std::int64_t worst_instance = 0;  // the q giving R_m
  TimeNs error_ns = 0;          // E(w + C_m) at the worst instance
  std::optional<TimeNs> response_ns;  // R_m, rounded up; empty when there is no bound
  std::string unbounded_reason;       // why response_ns is empty
  bool schedulable = false;     // a bound exists and R_m <= D_m
};

struct RtaReport {
  std::int64_t bitrate_bps = 0;
  TimeNs bit_time_ns = 0;       // tau_bit, 1e9 / bitrate rounded to the nearest ns (display)
  double bit_time_exact_ns = 0; // 1e9 / bitrate
  double utilisation = 0.0;     // sum C_m / T_m over messages with a known rate
  bool schedulable = false;     // every message schedulable
  ErrorModel errors;            // as used
  std::vector<RtaResult> results;  // in priority order, highest first

  /// The result for an identifier, or nullptr.
  const RtaResult* find(std::uint32_t id, bool extended = false) const;
};

/// Orders two identifiers as arbitration does: true if (a, a_ext) wins against (b, b_ext).
/// The 11-bit base identifier decides first; with equal bases a standard frame wins.
bool higher_priority(std::uint32_t a, bool a_ext, std::uint32_t b, bool b_ext);

/// Worst-case transmission time C_m of a message in ns at `bitrate_bps`, rounded up. A CAN
/// FD message: its worst-case length (can/fd_length.hpp, the kernel's formula) split into
/// the nominal phase (SOF..BRS worst-case stuffed, plus CRC delimiter to intermission) at
/// `bitrate_bps` and the rest at `data_bitrate_bps` (0: `bitrate_bps`) when it has BRS;
/// each phase rounded up.
TimeNs worst_case_transmission_ns(const RtaMessage& message, std::int64_t bitrate_bps,
                                  std::int64_t data_bitrate_bps = 0, can::FdFormat format = can::FdFormat::iso);

/// Runs the analysis. Throws std::invalid_argument for a bad message set (period <= 0 for
/// a periodic or sporadic message, a negative or non-finite time, data bytes outside 0..8,
/// identifier out of range, the same identifier twice, bitrate <= 0, a bad transmit path
/// or error model).
RtaReport analyse(const std::vector<RtaMessage>& messages, const RtaOptions& options = {});

}  // namespace hil::analyzer
