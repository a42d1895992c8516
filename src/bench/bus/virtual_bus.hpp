#pragma once
// The virtual CAN bus: a discrete-event model on the bench Scheduler, one event per frame.
//
// Time is int64 ns of bus time; one bit lasts bit_ns() = 1e9 / bitrate (8000 ns at the
// default 125 kbit/s). When the bus goes idle every controller offers one frame (see
// mcp2515.hpp for which); the lowest arbitration field wins (arbitration_key). The winner
// holds the bus for its exact stuffed length (can/frame_length.hpp), SOF through the
// 3-bit intermission; losers contend again at the next idle. At the end of the 7 EOF
// bits every other controller on the bus (not bus-off) receives and acknowledges it and
// the sender gets its TX confirmation; the next frame's SOF is 3 bits later.
//
// Timeline of one frame (S = stuffed bits SOF..CRC, L = S + 13 bits):
//   SOF at t;  EOF end (event, delivery) at t + (L - 3)·bit;  next SOF >= t + L·bit.
// An error replaces the rest of the frame by an error signal (error_model.hpp): the
// event is at the end of the error delimiter, the next SOF 3 bits later. An error-passive
// transmitter then waits 8 more bits (suspend transmission) unless another node starts.
//
// Fault injection by rule (FaultRule), and node faults: disconnect (the node alone on its
// wire: ACK errors until error-passive, then no TEC change), babbling, silent firmware,
// clock drift. Randomness comes only from the run's generator passed in.
//
// Requests for transmission made at time t join an arbitration whose SOF is >= t; a
// request made after a SOF waits for the next idle. Two controllers offering the same
// arbitration field would collide on the wire; the model lets the lower index win.
//
// Cost: a frame does not look at every controller. The controllers of the bus whose
// offer may start now are kept in a tournament tree (contenders.hpp), updated when an
// offer, a state or a segment changes; the few whose offer waits (an error-passive
// transmitter's suspend time) or that are in one-shot mode are looked at one by one.
// Arbitration losses (MLOA, the trace's `lost`) are counted lazily for the controllers
// of the tree: a request that contends since round r has lost every round from r on that
// it did not win, and the count is settled when its contention ends.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "bench/bus/contenders.hpp"
#include "bench/bus/error_model.hpp"
#include "bench/bus/mcp2515.hpp"
#include "bench/scheduler.hpp"
#include "can/bench_trace.hpp"

namespace hil::bench {

struct BusConfig {
  int bitrate_bps = 125000;
};

/// Receives every trace event of the bus, in time order.
class BusTraceSink {
 public:
  virtual ~BusTraceSink() = default;
  virtual void on_event(const can::BenchEvent& event) = 0;
};

/// Corrupts transmissions that match. All conditions given must hold.
struct FaultRule {
  ErrorKind kind = ErrorKind::bit;
  int bit = -1;                    // bit index from SOF; -1: the kind's default (error_model.hpp)
  std::int64_t frame_index = -1;   // only the k-th transmission on the bus (0-based), -1 any
  std::optional<std::uint32_t> id; // only frames with this identifier
  int node = -1;                   // only frames sent by this node, -1 any
  double probability = 1.0;        // chance per matching transmission (run's generator)
  TimeNs from_ns = 0;              // SOF in [from_ns, until_ns)
  TimeNs until_ns = INT64_MAX;
  std::int64_t max_hits = -1;      // stop after this many, -1 unlimited
};

struct BusStats {
  std::uint64_t frames = 0;        // sent successfully
  std::uint64_t errors = 0;        // error signals
  std::uint64_t arbitrations = 0;  // transmissions started
  TimeNs busy_ns = 0;              // bus time spent in frames and error signals (segment 0)
};

class VirtualBus {
 public:
  /// `rng` is the run's one seeded generator; it must outlive the bus.
  VirtualBus(Scheduler& scheduler, std::mt19937_64& rng, BusConfig config = {});
  VirtualBus(const VirtualBus&) = delete;
  VirtualBus& operator=(const VirtualBus&) = delete;
  ~VirtualBus();

  /// Adds a controller (node index = order of addition, from 0).
  Mcp2515& add_controller(ControllerConfig config = {});
  Mcp2515& controller(int index) { return *controllers_.at(static_cast<std::size_t>(index)); }
  int size() const { return static_cast<int>(controllers_.size()); }

  Scheduler& scheduler() { return scheduler_; }
  TimeNs now() const { return scheduler_.now(); }
  TimeNs bit_ns() const { return bit_ns_; }
  const BusStats& stats() const { return stats_; }

  /// Trace sinks get every event; the bus does not own them.
  void add_sink(BusTraceSink* sink) { sinks_.push_back(sink); }

  // ---- fault injection ----
  /// Returns an id for remove_fault().
  int add_fault(const FaultRule& rule);
  void remove_fault(int id);
  /// The node loses its connection: it goes on transmitting alone on its own wire (ACK
  /// errors), receives nothing, and nobody on the bus sees its frames.
  void disconnect(int node);
  void reconnect(int node);
  bool connected(int node) const;
  /// The node transmits `frame` again and again, back to back, ahead of its own buffers.
  void set_babbling(int node, const can::Frame& frame);
  void stop_babbling(int node);
  /// The node's firmware stops (Mcp2515::set_firmware_silent).
  void set_silent(int node, bool silent) { controller(node).set_firmware_silent(silent); }
  /// The node's oscillator drifts by `ppm` (CanPort::local_to_bus_ns).
  void set_clock_drift_ppm(int node, double ppm) { controller(node).set_clock_drift_ppm(ppm); }

 private:
  friend class Mcp2515;

  struct Loser {
    int node;
    int slot;
    std::uint64_t serial;
  };
  struct Segment {
    bool active = false;  // a transmission is chosen (SOF may still be ahead)
    int node = -1;
    int slot = -1;
    std::uint64_t serial = 0;
    std::uint64_t key = 0;
    TimeNs sof_ns = 0;
    TimeNs event_ns = 0;
    bool has_error = false;
    int rule = -1;  // the fault rule that planned the error
    ErrorPlan plan;
    Scheduler::EventId event = 0;
    TimeNs idle_at_ns = 0;    // earliest next SOF
    TimeNs run_start_ns = 0;  // start of the current run of recessive bits
    std::int64_t started = 0; // transmissions started on this segment
    // The coming transmission's losers whose loss finish() counts one by one: on the bus
    // the scanned controllers and those that left the tree while the frame was on the
    // wire (the tree's own count the rest); on a node's own wire everybody.
    std::vector<Loser> losers;
    std::vector<Mcp2515*> members;  // controllers on this wire, in index order
    std::vector<int> ids;           // their indices
  };
  // A copy of the fields arbitration and reception read for every controller, kept in one
  // array so that a frame's pass over 64 controllers stays in a few cache lines. The
  // controller's own fields are the truth; sync_hot() copies them after every change.
  struct Hot {
    std::uint64_t offer_key = 0;
    std::uint64_t offer_serial = 0;
    TimeNs earliest_sof_ns = 0;
    std::int32_t offered = -1;
    std::int32_t seg = 0;
    bool bus_off = false;
    bool rec_nonzero = false;
    bool one_shot = false;
    // Per TX slot (3 buffers + the babble slot): the pending request's serial (0 = none)
    // and the arbitration rounds it lost. slot_lost is the count itself, not a copy,
    // except for the rounds of the open contention below (lost_rounds()).
    std::uint64_t slot_serial[kTxBufferCount + 1] = {};
    std::int32_t slot_lost[kTxBufferCount + 1] = {};
    // Where the bus's arbitration finds this controller (the bus, segment 0, only).
    enum class Place : std::uint8_t { none, tree, scanned };
    Place place = Place::none;
    // In the tree: the request in contention (slot, serial) since round `since` of the
    // bus (Segment::started); since > started when it joined while a frame was on the
    // wire. open_slot = -1: that request is gone and its count settled.
    // settled: that request is gone (request_gone()) and its count is in slot_lost.
    std::int32_t open_slot = -1;
    std::uint64_t open_serial = 0;
    std::int64_t since = 0;
    bool settled = false;
    // Acceptance of standard frames, from the controller's RxConfig (compile_rx()).
    bool accept_all[2] = {true, true};
    std::uint8_t std_filters = 0;  // bit f: RXFf is a standard-frame filter
    std::uint32_t masks[2] = {0, 0};
    std::uint32_t filters[kRxFilterCount] = {};
    /// The filter of RX buffer `b` that takes standard identifier `id`, as
    /// Mcp2515::matching_filter() finds it: -1 with RXM=11, -2 none.
    int std_hit(int b, std::uint32_t id) const {
      if (accept_all[b]) return -1;
      const std::uint32_t key = id << 18;
      for (int f = b == 0 ? 0 : 2; f < (b == 0 ? 2 : kRxFilterCount); ++f) {
        if (((std_filters >> f) & 1U) && ((key ^ filters[f]) & masks[b] & 0x1FFC0000U) == 0) return f;
      }
      return -2;
    }
    /// False only if the controller's filters certainly reject `frame`.
    bool may_accept(const can::Frame& frame) const {
      if (accept_all[0] || accept_all[1] || frame.extended) return true;
      const std::uint32_t id = frame.id << 18;
      for (int f = 0; f < kRxFilterCount; ++f) {
        if ((std_filters >> f) & 1U) {
          if (((id ^ filters[f]) & masks[f < 2 ? 0 : 1] & 0x1FFC0000U) == 0) return true;
        }
      }
      return false;
    }
  };
  void sync_hot(const Mcp2515& c);
  // Arbitration bookkeeping for the bus (segment 0), called by sync_hot().
  void place(int node);
  void leave_tree(int node);
  /// The open contention of a tree member ends now: its lost rounds into slot_lost, and
  /// the round on the wire, if it was in it, to the frame's losers.
  void settle_open(int node);
  void join_tree(int node);
  /// A request leaves its slot (sent, aborted, replaced): settle its lost rounds. Here, so
  /// that the controller's confirmation of every frame inlines it.
  void request_gone(const Mcp2515& c, int slot) {
    Hot& h = hot(c.index_);
    if (h.place != Hot::Place::tree || h.settled || h.open_slot != slot || h.open_serial != h.slot_serial[slot]) return;
    const std::int64_t k = segments_[0].started;
    if (k > h.since) h.slot_lost[slot] += static_cast<std::int32_t>(k - h.since);
    h.settled = true;
  }
  /// Lost rounds of the request in `slot`, the open contention included.
  int lost_rounds(int node, int slot) const;
  bool bus_on_wire() const {
    const Segment& s = segments_[0];
    return s.active && scheduler_.now() > s.sof_ns;
  }
  /// choose() for the bus: the winner at `sof` (or later) from the tree and the scanned
  /// controllers; fills losers with the scanned ones. Returns false if nobody offers.
  bool choose_bus(Segment& s, TimeNs& sof, int& alive, Loser& winner);
  /// The winner when every offer is in the tree (nobody scanned): the tree's best, whose
  /// loss nobody else counts one by one. Returns false if nobody offers.
  bool tree_winner(Loser& winner) const {
    const std::uint64_t best = tree_.best();
    if (best == ContenderTree::kNone) return false;
    const int w = ContenderTree::index_of(best);
    const Hot& wh = hot(w);
    winner = Loser{w, wh.offered, wh.offer_serial};
    return true;
  }
  void compile_rx(const Mcp2515& c);
  Hot& hot(int node) { return hot_[static_cast<std::size_t>(node)]; }
  const Hot& hot(int node) const { return hot_[static_cast<std::size_t>(node)]; }
  // For standard identifiers: the controllers whose filters take each one, in index order,
  // with the filter that matched in each RX buffer (Mcp2515::receive_filtered), so delivery
  // visits only the takers and filters nothing again. A list is built when its identifier
  // is first delivered after filters or controllers changed (accept_gen_ counts changes).
  struct Taker {
    Mcp2515* c;
    std::int32_t node;
    std::int8_t hit0;  // RXB0's filter, -1 RXM=11, -2 none
    std::int8_t hit1;  // RXB1's (looked at only when RXB0's is -2)
  };
  const std::vector<Taker>& takers(std::uint32_t id) {
    if (takers_gen_[id] != accept_gen_) build_takers(id);
    return takers_[id];
  }
  void build_takers(std::uint32_t id);
  std::vector<std::vector<Taker>> takers_;  // [standard identifier]
  std::vector<std::uint64_t> takers_gen_;   // accept_gen_ when each list was built
  std::uint64_t accept_gen_ = 1;
  int rec_nonzero_nodes_ = 0;  // controllers with REC > 0 (they count successes down)

  struct Rule {
    FaultRule rule;
    std::int64_t hits = 0;
    bool live = true;
  };

  // Called by a controller whose offered frame changed.
  void offer_changed(Mcp2515& c);
  /// True if `slot` of `c` is on the wire now (after its SOF): it cannot be aborted.
  bool on_wire(const Mcp2515& c, int slot) const;
  void choose(int seg);
  void finish(int seg);
  void plan_faults(int seg, Mcp2515& tx);
  void schedule_recoveries(int seg, TimeNs sof_ns);
  void count_recessive_runs(int seg, TimeNs until_ns);
  void recover(int node);
  void move_to_segment(Mcp2515& c, int seg);
  /// The controller's state from its counters, told to sinks and firmware if it changed.
  /// Every frame calls this for its sender: error-active with both counters below the
  /// warning level stays so (can::state_for_counters), decided here without a call.
  void update_state(Mcp2515& c, TimeNs t) {
    if (c.state_ == can::ControllerState::error_active && c.tec_ < CAN_ERROR_WARNING_THRESHOLD &&
        c.rec_ < CAN_ERROR_WARNING_THRESHOLD) {
      return;
    }
    update_state_slow(c, t);
  }
  void update_state_slow(Mcp2515& c, TimeNs t);
  void emit(const can::BenchEvent& event);
  bool tracing() const { return !sinks_.empty(); }

  Scheduler& scheduler_;
  std::mt19937_64& rng_;
  BusConfig config_;
  TimeNs bit_ns_;
  std::vector<std::unique_ptr<Mcp2515>> controllers_;
  std::vector<Hot> hot_;  // by node index
  // By node index: 1 while the controller is on the bus (segment 0) and not bus-off, so
  // that it receives the bus's frames; one byte each, read for every taker of a frame.
  std::vector<std::uint8_t> listening_;
  ContenderTree tree_;    // the bus's controllers whose offer may start now
  std::vector<int> scanned_;  // the bus's other controllers with an offer, by index
  std::vector<Loser> candidates_;  // choose_bus(): scanned offers that may start at SOF
  std::vector<Segment> segments_;  // [0] the bus, [n+1] node n's own wire when disconnected
  std::vector<Rule> rules_;
  std::vector<BusTraceSink*> sinks_;
  BusStats stats_;
  int finishing_seg_ = -1;
  int busoff_nodes_ = 0;  // controllers in bus-off, anywhere  // the segment whose finish() is running
};

}  // namespace hil::bench
