#include "bench/bus/virtual_bus.hpp"

#include <algorithm>
#include <climits>
#include <stdexcept>

#include <fmt/format.h>

#include "can/bitstuff.hpp"
#include "can/frame_length.hpp"

namespace hil::bench {
namespace {

constexpr int kSuspendBits = 8;
constexpr int kRecoveryRuns = 128;
constexpr int kRecoveryRunBits = 11;
constexpr int kMaxRec = 255;

std::uint8_t location_of(can::FrameField field, int bit_in_field, bool extended) {
  using can::FrameField;
  switch (field) {
    case FrameField::sof: return CAN_ERR_PROT_LOC_SOF;
    case FrameField::identifier: return bit_in_field < 8 ? CAN_ERR_PROT_LOC_ID28_21 : CAN_ERR_PROT_LOC_ID20_18;
    case FrameField::srr: return CAN_ERR_PROT_LOC_SRTR;
    case FrameField::ide: return CAN_ERR_PROT_LOC_IDE;
    case FrameField::identifier_ext:
      return bit_in_field < 5 ? CAN_ERR_PROT_LOC_ID17_13
             : bit_in_field < 13 ? CAN_ERR_PROT_LOC_ID12_05 : CAN_ERR_PROT_LOC_ID04_00;
    case FrameField::rtr: return extended ? CAN_ERR_PROT_LOC_RTR : CAN_ERR_PROT_LOC_SRTR;
    case FrameField::reserved: return bit_in_field == 0 && extended ? CAN_ERR_PROT_LOC_RES1 : CAN_ERR_PROT_LOC_RES0;
    case FrameField::dlc: return CAN_ERR_PROT_LOC_DLC;
    case FrameField::data: return CAN_ERR_PROT_LOC_DATA;
    case FrameField::crc: return CAN_ERR_PROT_LOC_CRC_SEQ;
    case FrameField::crc_delimiter: return CAN_ERR_PROT_LOC_CRC_DEL;
    case FrameField::ack_slot: return CAN_ERR_PROT_LOC_ACK;
    case FrameField::ack_delimiter: return CAN_ERR_PROT_LOC_ACK_DEL;
    case FrameField::eof: return CAN_ERR_PROT_LOC_EOF;
    case FrameField::intermission: return CAN_ERR_PROT_LOC_INTERM;
  }
  return CAN_ERR_PROT_LOC_UNSPEC;
}

std::uint8_t clamp_counter(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

// The SocketCAN error frame a transmitter's interface reports for `plan`.
can::Frame transmitter_error_frame(const ErrorPlan& plan, const can::EncodedFrame& enc,
                                   bool extended, int tec, int rec) {
  can::ErrorInfo info;
  info.error_class = CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT;
  const int b = plan.tx_detect_bit;
  const int ss = enc.stuffed_size;
  can::FrameField field = can::FrameField::ack_slot;
  int in_field = 0;
  if (b >= 0 && b < ss) {
    field = enc.fields[b];
    for (int i = b - 1; i >= 0 && enc.fields[i] == field; --i) {
      if (!enc.is_stuff_bit[i]) ++in_field;
    }
  } else if (b == ss) {
    field = can::FrameField::crc_delimiter;
  } else if (b == ss + 1) {
    field = can::FrameField::ack_slot;
  } else if (b == ss + 2) {
    field = can::FrameField::ack_delimiter;
  } else if (b > ss + 2) {
    field = can::FrameField::eof;
  }
  info.protocol_location = location_of(field, in_field, extended);
  switch (plan.tx_sees) {
    case ErrorKind::ack:
      info.error_class |= CAN_ERR_ACK;
      info.protocol_type = CAN_ERR_PROT_UNSPEC;
      break;
    case ErrorKind::bit:
      // The transmitter sent recessive and saw dominant, or the reverse.
      info.protocol_type = (b >= ss || enc.bits[b] == 1) ? CAN_ERR_PROT_BIT1 : CAN_ERR_PROT_BIT0;
      break;
    case ErrorKind::stuff: info.protocol_type = CAN_ERR_PROT_STUFF; break;
    case ErrorKind::form: info.protocol_type = CAN_ERR_PROT_FORM; break;
    case ErrorKind::crc: info.protocol_type = CAN_ERR_PROT_UNSPEC; break;
  }
  info.protocol_type |= CAN_ERR_PROT_TX;
  info.tx_error_count = clamp_counter(tec);
  info.rx_error_count = clamp_counter(rec);
  return info.to_frame();
}

can::Frame state_error_frame(can::ControllerState from, can::ControllerState to, int tec, int rec) {
  using can::ControllerState;
  can::ErrorInfo info;
  info.error_class = CAN_ERR_CNT;
  if (to == ControllerState::bus_off) {
    info.error_class |= CAN_ERR_BUSOFF;
  } else if (from == ControllerState::bus_off) {
    info.error_class |= CAN_ERR_RESTARTED;
  } else {
    info.error_class |= CAN_ERR_CRTL;
    if (to == ControllerState::error_active) {
      info.controller = CAN_ERR_CRTL_ACTIVE;
    } else if (to == ControllerState::error_warning) {
      info.controller = static_cast<std::uint8_t>((tec >= 96 ? CAN_ERR_CRTL_TX_WARNING : 0) |
                                                  (rec >= 96 ? CAN_ERR_CRTL_RX_WARNING : 0));
    } else {
      info.controller = static_cast<std::uint8_t>((tec >= 128 ? CAN_ERR_CRTL_TX_PASSIVE : 0) |
                                                  (rec >= 128 ? CAN_ERR_CRTL_RX_PASSIVE : 0));
    }
  }
  info.tx_error_count = clamp_counter(tec);
  info.rx_error_count = clamp_counter(rec);
  return info.to_frame();
}

}  // namespace

VirtualBus::VirtualBus(Scheduler& scheduler, std::mt19937_64& rng, BusConfig config)
    : scheduler_(scheduler), rng_(rng), config_(config) {
  if (config_.bitrate_bps <= 0 || config_.bitrate_bps > 1000000) {
    throw std::invalid_argument(
        fmt::format("bitrate {} bit/s out of range 1..1000000", config_.bitrate_bps));
  }
  // Rounded to whole ns: exact for 1 M, 500 k, 250 k, 125 k, 100 k, 50 k, 20 k, 10 k.
  bit_ns_ = (1000000000LL + config_.bitrate_bps / 2) / config_.bitrate_bps;
  segments_.emplace_back();
  segments_[0].losers.reserve(64);
  takers_.resize(can::kMaxStandardId + 1);
  takers_gen_.assign(can::kMaxStandardId + 1, 0);
}

VirtualBus::~VirtualBus() {
  for (Segment& s : segments_) {
    if (s.active) scheduler_.cancel(s.event);
  }
}

Mcp2515& VirtualBus::add_controller(ControllerConfig config) {
  const int index = size();
  controllers_.push_back(std::make_unique<Mcp2515>(*this, index, std::move(config)));
  segments_.emplace_back();  // the node's own wire, used while disconnected
  segments_[0].members.push_back(controllers_.back().get());
  segments_[0].ids.push_back(index);
  hot_.emplace_back();
  listening_.push_back(0);
  tree_.resize(size());
  sync_hot(*controllers_.back());
  ++accept_gen_;
  segments_[0].losers.reserve(controllers_.size());
  return *controllers_.back();
}

bool VirtualBus::on_wire(const Mcp2515& c, int slot) const {
  const Segment& s = segments_[static_cast<std::size_t>(c.segment_)];
  return s.active && s.node == c.index_ && s.slot == slot && s.sof_ns < scheduler_.now();
}

void VirtualBus::offer_changed(Mcp2515& c) {
  const int seg = c.segment_;
  Segment& s = segments_[static_cast<std::size_t>(seg)];
  if (seg == finishing_seg_) return;  // finish() arbitrates once at its end
  const TimeNs now = scheduler_.now();
  if (s.active && now > s.sof_ns) return;  // on the wire: contends at the next idle
  if (s.active && s.node != c.index_ && c.offered_ >= 0 &&
      c.state_ != can::ControllerState::bus_off && c.earliest_sof_ns_ <= s.sof_ns &&
      c.offer_key_ > s.key) {
    // Cheap path: it joins the coming arbitration and loses; the tree counts its own.
    if (seg == 0 && hot(c.index_).place == Hot::Place::tree) return;
    const auto& slot = c.tx_[static_cast<std::size_t>(c.offered_)];
    for (Loser& l : s.losers) {
      if (l.node == c.index_) {
        l.slot = c.offered_;
        l.serial = slot.serial;
        return;
      }
    }
    s.losers.push_back(Loser{c.index_, c.offered_, slot.serial});
    return;
  }
  if (s.active && s.node != c.index_ && c.offered_ < 0) return;
  choose(seg);
}

void VirtualBus::choose(int seg) {
  Segment& s = segments_[static_cast<std::size_t>(seg)];
  if (s.active) {
    scheduler_.cancel(s.event);
    s.active = false;
  }
  const TimeNs now = scheduler_.now();
  TimeNs sof = std::max(now, s.idle_at_ns);

  int alive = 0;  // controllers not bus-off: they acknowledge
  Loser w{-1, -1, 0};
  if (seg == 0 && busoff_nodes_ == 0 && scanned_.empty()) {
    // The common case, choose_bus()'s first without its count of the live nodes: every
    // offer is in the tree, whose root (or few offers) names the winner.
    s.losers.clear();
    alive = static_cast<int>(s.ids.size());
    if (!tree_winner(w)) return;
  } else if (seg == 0) {
    const bool any = choose_bus(s, sof, alive, w);
    if (busoff_nodes_ > 0) schedule_recoveries(seg, any ? sof : INT64_MAX);
    if (!any) return;
  } else {
    // A node's own wire: one member at most, scanned. Every controller with an offer that
    // may start at `sof` goes into losers, the lowest key is taken out again as the winner.
    auto collect = [&](TimeNs t, TimeNs& later) -> int {
      s.losers.clear();
      alive = 0;
      later = INT64_MAX;
      int best = -1;
      std::uint64_t best_key = 0;
      for (const int id : s.ids) {
        const Hot& h = hot_[static_cast<std::size_t>(id)];
        if (h.bus_off) continue;
        ++alive;
        if (h.offered < 0) continue;
        if (h.earliest_sof_ns > t) {
          later = std::min(later, h.earliest_sof_ns);
          continue;
        }
        if (best < 0 || h.offer_key < best_key) {
          best = static_cast<int>(s.losers.size());
          best_key = h.offer_key;
        }
        s.losers.push_back(Loser{id, h.offered, h.offer_serial});
      }
      return best;
    };
    TimeNs later = INT64_MAX;
    int best = collect(sof, later);
    if (best < 0 && later != INT64_MAX) {
      sof = later;
      best = collect(sof, later);
    }
    if (busoff_nodes_ > 0) schedule_recoveries(seg, best < 0 ? INT64_MAX : sof);
    if (best < 0) return;
    w = s.losers[static_cast<std::size_t>(best)];
    s.losers[static_cast<std::size_t>(best)] = s.losers.back();
    s.losers.pop_back();
  }
  Mcp2515* winner = controllers_[static_cast<std::size_t>(w.node)].get();
  const Mcp2515::TxSlot& slot = winner->tx_[static_cast<std::size_t>(w.slot)];
  s.active = true;
  s.node = w.node;
  s.slot = w.slot;
  s.serial = w.serial;
  s.key = slot.arb_key;
  s.sof_ns = sof;
  s.has_error = false;
  s.rule = -1;
  if (!rules_.empty()) plan_faults(seg, *winner);
  // No other controller able to acknowledge: an ACK error, always.
  if (!s.has_error && alive <= 1) {
    const can::EncodedFrame enc = can::encode_frame(slot.rec().frame);
    s.plan = plan_error(ErrorKind::ack, -1, enc,
                        winner->state_ == can::ControllerState::error_passive, false, false);
    s.has_error = true;
  }
  const int bits = s.has_error && !s.plan.tx_success ? s.plan.end_bits : slot.bits - can::kIntermissionBits;
  s.event_ns = sof + static_cast<TimeNs>(bits) * bit_ns_;
  s.event = scheduler_.schedule_at(s.event_ns, [this, seg] { finish(seg); });
}

bool VirtualBus::choose_bus(Segment& s, TimeNs& sof, int& alive, Loser& winner) {
  const TimeNs now = scheduler_.now();
  s.losers.clear();
  if (busoff_nodes_ == 0) {
    alive = static_cast<int>(s.ids.size());
  } else {
    alive = 0;
    for (const int id : s.ids) alive += hot(id).bus_off ? 0 : 1;
  }
  if (scanned_.empty()) return tree_winner(winner);  // every offer in the tree
  std::uint64_t best = tree_.best();
  // The scanned controllers: an offer whose wait is over moves into the tree; the others
  // contend if they may start at `sof`.
  candidates_.clear();
  TimeNs later = INT64_MAX;
  for (std::size_t i = 0; i < scanned_.size();) {
    const int id = scanned_[i];
    Hot& h = hot(id);
    if (!h.one_shot && h.earliest_sof_ns <= now) {
      scanned_.erase(scanned_.begin() + static_cast<std::ptrdiff_t>(i));
      join_tree(id);
      best = std::min(best, ContenderTree::pack(h.offer_key, id));
      continue;
    }
    ++i;
    if (h.earliest_sof_ns > sof) {
      later = std::min(later, h.earliest_sof_ns);
      continue;
    }
    candidates_.push_back(Loser{id, h.offered, h.offer_serial});
    best = std::min(best, ContenderTree::pack(h.offer_key, id));
  }
  if (best == ContenderTree::kNone) {
    // Nobody may start now (the tree is empty): the first whose wait ends.
    if (later == INT64_MAX) return false;
    sof = later;
    for (const int id : scanned_) {
      const Hot& h = hot(id);
      if (h.earliest_sof_ns > sof) continue;
      candidates_.push_back(Loser{id, h.offered, h.offer_serial});
      best = std::min(best, ContenderTree::pack(h.offer_key, id));
    }
  }
  const int w = ContenderTree::index_of(best);
  const Hot& wh = hot(w);
  winner = Loser{w, wh.offered, wh.offer_serial};
  if (!candidates_.empty()) {
    const auto it = std::find_if(candidates_.begin(), candidates_.end(),
                                 [w](const Loser& l) { return l.node == w; });
    if (it != candidates_.end()) candidates_.erase(it);
  }
  if (!candidates_.empty()) {
    // The order in which finish() visits losers (one-shot failures report in it): every
    // contender by index, the winner's place taken by the highest index.
    const int last = candidates_.back().node;
    if (last > w && last > tree_.highest()) {
      const Loser moved = candidates_.back();
      candidates_.pop_back();
      const auto at = std::lower_bound(candidates_.begin(), candidates_.end(), w,
                                       [](const Loser& l, int id) { return l.node < id; });
      candidates_.insert(at, moved);
    }
    s.losers.assign(candidates_.begin(), candidates_.end());
  }
  return true;
}

// Inlined into sync_hot(), its one caller, which runs twice per frame.
[[gnu::always_inline]] inline void VirtualBus::place(int node) {
  using Place = Hot::Place;
  Hot& h = hot(node);
  Place want = Place::none;
  if (h.seg == 0 && !h.bus_off && h.offered >= 0) {
    want = h.one_shot || h.earliest_sof_ns > scheduler_.now() ? Place::scanned : Place::tree;
  }
  if (want == h.place && (want != Place::tree || h.open_serial == h.offer_serial)) return;
  if (h.place == Place::tree && want == Place::tree) {
    // Another request of the same controller (the common case: the next frame after a
    // confirmation): its leaf is overwritten, one pass up the tree.
    settle_open(node);
    join_tree(node);
    return;
  }
  if (h.place == Place::tree) leave_tree(node);
  if (h.place == Place::scanned) {
    scanned_.erase(std::find(scanned_.begin(), scanned_.end(), node));
    h.place = Place::none;
  }
  if (want == Place::tree) {
    join_tree(node);
  } else if (want == Place::scanned) {
    scanned_.insert(std::upper_bound(scanned_.begin(), scanned_.end(), node), node);
    h.place = Place::scanned;
    // Scanned now, in the tree before: it is in the coming arbitration (not on the wire
    // yet) as the tree's member was.
    Segment& s = segments_[0];
    if (s.active && !bus_on_wire() && s.node != node && h.earliest_sof_ns <= s.sof_ns &&
        std::none_of(s.losers.begin(), s.losers.end(), [node](const Loser& l) { return l.node == node; })) {
      s.losers.push_back(Loser{node, h.offered, h.offer_serial});
    }
  }
}

void VirtualBus::leave_tree(int node) {
  tree_.clear(node);
  hot(node).place = Hot::Place::none;
  settle_open(node);
}

void VirtualBus::settle_open(int node) {
  Hot& h = hot(node);
  if (h.settled || h.slot_serial[h.open_slot] != h.open_serial) return;
  Segment& s = segments_[0];
  if (s.started > h.since) h.slot_lost[h.open_slot] += static_cast<std::int32_t>(s.started - h.since);
  // It was in the arbitration of the frame on the wire: finish() counts that round.
  if (bus_on_wire() && h.since <= s.started && s.node != node) {
    s.losers.push_back(Loser{node, h.open_slot, h.open_serial});
  }
}

void VirtualBus::join_tree(int node) {
  Hot& h = hot(node);
  Segment& s = segments_[0];
  const bool wire = bus_on_wire();
  h.place = Hot::Place::tree;
  h.open_slot = h.offered;
  h.open_serial = h.offer_serial;
  h.settled = false;
  h.since = s.started + (wire ? 1 : 0);
  tree_.set(node, h.offer_key);
  if (s.active && !wire) {
    // Before the SOF: the tree counts this round; no loser entry of its own.
    const auto it = std::find_if(s.losers.begin(), s.losers.end(), [node](const Loser& l) { return l.node == node; });
    if (it != s.losers.end()) s.losers.erase(it);
  }
}

int VirtualBus::lost_rounds(int node, int slot) const {
  const Hot& h = hot(node);
  int n = h.slot_lost[slot];
  if (h.place == Hot::Place::tree && !h.settled && h.open_slot == slot && h.open_serial == h.slot_serial[slot]) {
    const std::int64_t k = segments_[0].started;
    if (k > h.since) n += static_cast<int>(k - h.since);
  }
  return n;
}

void VirtualBus::plan_faults(int seg, Mcp2515& tx) {
  Segment& s = segments_[static_cast<std::size_t>(seg)];
  const Mcp2515::TxSlot& slot = tx.tx_[static_cast<std::size_t>(s.slot)];
  for (Rule& r : rules_) {
    if (!r.live) continue;
    const FaultRule& f = r.rule;
    if (f.max_hits >= 0 && r.hits >= f.max_hits) continue;
    if (f.frame_index >= 0 && (seg != 0 || f.frame_index != s.started)) continue;
    if (f.id && *f.id != slot.rec().frame.id) continue;
    if (f.node >= 0 && f.node != tx.index_) continue;
    if (s.sof_ns < f.from_ns || s.sof_ns >= f.until_ns) continue;
    if (f.probability < 1.0) {
      const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng_);
      if (!(u < f.probability)) continue;
    }
    bool receivers = false;
    bool active_receiver = false;
    for (Mcp2515* cp : s.members) {
      if (cp == &tx || cp->state_ == can::ControllerState::bus_off) continue;
      receivers = true;
      active_receiver = active_receiver || cp->state_ != can::ControllerState::error_passive;
    }
    const can::EncodedFrame enc = can::encode_frame(slot.rec().frame);
    s.plan = plan_error(f.kind, f.bit, enc, tx.state_ == can::ControllerState::error_passive,
                        receivers, active_receiver);
    s.has_error = true;
    s.rule = static_cast<int>(&r - rules_.data());  // counted when the frame really ends
    return;  // one error per transmission
  }
}

void VirtualBus::count_recessive_runs(int seg, TimeNs until_ns) {
  const TimeNs run_ns = kRecoveryRunBits * bit_ns_;
  for (Mcp2515* cp : segments_[static_cast<std::size_t>(seg)].members) {
    Mcp2515& c = *cp;
    if (c.state_ != can::ControllerState::bus_off) continue;
    if (until_ns > c.busoff_run_start_ns_) {
      c.busoff_count_ += static_cast<int>((until_ns - c.busoff_run_start_ns_) / run_ns);
    }
  }
}

void VirtualBus::schedule_recoveries(int seg, TimeNs sof_ns) {
  const TimeNs run_ns = kRecoveryRunBits * bit_ns_;
  for (Mcp2515* cp : segments_[static_cast<std::size_t>(seg)].members) {
    Mcp2515& c = *cp;
    if (c.state_ != can::ControllerState::bus_off) continue;
    // The run that started at busoff_run_start_ns_ completes the 128th sequence at t.
    const TimeNs t = c.busoff_run_start_ns_ + (kRecoveryRuns - c.busoff_count_) * run_ns;
    const bool due = t <= sof_ns;
    if (c.recovery_event_ != 0 && (!due || c.recovery_at_ns_ != t)) {
      scheduler_.cancel(c.recovery_event_);
      c.recovery_event_ = 0;
    }
    if (due && c.recovery_event_ == 0) {
      c.recovery_at_ns_ = t;
      const int node = c.index_;
      c.recovery_event_ = scheduler_.schedule_at(std::max(t, scheduler_.now()), [this, node] { recover(node); });
    }
  }
}

void VirtualBus::recover(int node) {
  Mcp2515& c = controller(node);
  c.recovery_event_ = 0;
  if (c.state_ != can::ControllerState::bus_off) return;
  c.tec_ = 0;
  c.rec_ = 0;
  c.busoff_count_ = 0;
  c.earliest_sof_ns_ = scheduler_.now();
  sync_hot(c);
  update_state(c, scheduler_.now());
  c.update_offer();
  // A recovered controller with nothing to send still changes who acknowledges.
  Segment& s = segments_[static_cast<std::size_t>(c.segment_)];
  if (c.offered_ < 0 && s.active && scheduler_.now() <= s.sof_ns) choose(c.segment_);
}

void VirtualBus::update_state_slow(Mcp2515& c, TimeNs t) {
  const can::ControllerState next = can::state_for_counters(c.tec_, c.rec_);
  if (next == c.state_) return;
  const can::ControllerState prev = c.state_;
  c.state_ = next;
  if (next == can::ControllerState::bus_off) ++busoff_nodes_;
  if (prev == can::ControllerState::bus_off) --busoff_nodes_;
  sync_hot(c);
  if (tracing()) {
    emit(can::BenchStateEvent{t, c.index_, prev, next, c.tec_, c.rec_,
                              state_error_frame(prev, next, c.tec_, c.rec_)});
  }
  if (c.on_state_ && !c.silent_) c.on_state_(c.error_status());
}

void VirtualBus::emit(const can::BenchEvent& event) {
  for (BusTraceSink* sink : sinks_) sink->on_event(event);
}

void VirtualBus::finish(int seg) {
  Segment& s = segments_[static_cast<std::size_t>(seg)];
  s.active = false;
  finishing_seg_ = seg;
  const TimeNs now = scheduler_.now();
  Mcp2515& tx = controller(s.node);
  Mcp2515::TxSlot& slot = tx.tx_[static_cast<std::size_t>(s.slot)];
  ++s.started;
  ++stats_.arbitrations;
  if (seg == 0) {
    // The winner lost every round of its contention before this one.
    Hot& th = hot(tx.index_);
    const std::int64_t round = s.started - 1;
    if (th.place == Hot::Place::tree && !th.settled && th.since <= round &&
        th.slot_serial[th.open_slot] == th.open_serial) {
      th.slot_lost[th.open_slot] += static_cast<std::int32_t>(round - th.since);
      th.since = round + 1;
    }
  }
  if (s.rule >= 0) ++rules_[static_cast<std::size_t>(s.rule)].hits;

  // Bus-off controllers counted recessive runs up to this SOF.
  if (busoff_nodes_ > 0) count_recessive_runs(seg, s.sof_ns);

  // Arbitration losses.
  for (const Loser& l : s.losers) {
    Hot& h = hot(l.node);
    if (h.slot_serial[l.slot] != l.serial) continue;  // aborted or replaced meanwhile
    ++h.slot_lost[l.slot];
    if (h.one_shot && l.slot < kTxBufferCount) {
      Mcp2515& c = controller(l.node);
      c.tx_flags_[l.slot] |= kTxCtrlMloa;
      c.finish_slot(l.slot, TxOutcome::one_shot_failed, now);
      c.update_offer();
    }
  }

  const int ss = slot.bits - can::kFixedTailBits - can::kIntermissionBits;
  const bool error = s.has_error && !s.plan.tx_success;
  auto for_receivers = [&](auto&& fn) {
    for (const int id : s.ids) {
      const Hot& h = hot_[static_cast<std::size_t>(id)];
      if (id == tx.index_ || h.bus_off) continue;
      Mcp2515& c = *controllers_[static_cast<std::size_t>(id)];
      fn(c);
      sync_hot(c);
    }
  };
  // The common case, kept lean: a frame received without error by every controller
  // (inlined: a call would build its captures for every frame).
  auto deliver_all = [&]() __attribute__((always_inline)) {
    if (rec_nonzero_nodes_ > 0) {
      for (const int id : s.ids) {
        const Hot& h = hot(id);
        if (id == tx.index_ || h.bus_off || !h.rec_nonzero) continue;
        Mcp2515& c = controller(id);
        c.rec_ = c.rec_ > 127 ? 127 : c.rec_ - 1;  // ISO: 119..127 from above 127
        update_state(c, now);
        sync_hot(c);
      }
    }
    if (slot.rec().frame.extended) {
      for (const int id : s.ids) {
        const Hot& h = hot(id);
        if (id == tx.index_ || h.bus_off || !h.may_accept(slot.rec().frame)) continue;
        controller(id).receive(slot.rec().frame, now);
      }
      return;
    }
    // Standard frames: only the controllers whose filters take this identifier. A node's
    // own wire (seg > 0) has no other controller on it.
    if (seg != 0) return;
    const can::Frame& frame = slot.rec().frame;
    for (const Taker& t : takers(frame.id)) {
      if (t.node == tx.index_ || !listening_[static_cast<std::size_t>(t.node)]) continue;
      t.c->receive_filtered(frame, now, t.hit0, t.hit1);
    }
  };

  if (!error) {
    // Success (possibly with receivers that saw a late form error and dropped it).
    if (s.has_error && s.plan.rx_detect_bit >= 0) {
      for_receivers([&](Mcp2515& c) {
        c.rec_ = std::min(kMaxRec, c.rec_ + s.plan.rec_delta);
        update_state(c, now);
      });
    } else {
      deliver_all();
    }
    if (tx.tec_ > 0) --tx.tec_;
    ++tx.frames_sent_;
    ++stats_.frames;
    if (seg == 0) stats_.busy_ns += static_cast<TimeNs>(slot.bits) * bit_ns_;
    if (tracing() && seg == 0) {
      emit(can::BenchFrameEvent{now, tx.index_, s.slot, slot.rec().queued_ns, s.sof_ns, slot.bits,
                                hot(tx.index_).slot_lost[s.slot], slot.attempts, slot.rec().frame});
    }
    update_state(tx, now);
    s.run_start_ns = s.sof_ns + static_cast<TimeNs>(ss + 2) * bit_ns_;  // ACK delimiter on
    s.idle_at_ns = now + can::kIntermissionBits * bit_ns_;
    const TxOutcome outcome = TxOutcome::sent;
    if (s.slot == Mcp2515::kBabbleSlot) {
      request_gone(tx, s.slot);
      slot.rec().queued_ns = s.idle_at_ns;  // the babbler has its next copy ready at once
      slot.attempts = 0;
      slot.serial = tx.next_serial_++;
      hot(tx.index_).slot_serial[s.slot] = slot.serial;
      hot(tx.index_).slot_lost[s.slot] = 0;
    }
    tx.finish_slot(s.slot, outcome, now);
    tx.pick_offer();  // told to the bus by sync_hot(tx) below; choose(seg) arbitrates
  } else {
    const ErrorPlan& plan = s.plan;
    ++stats_.errors;
    if (seg == 0) stats_.busy_ns += now + can::kIntermissionBits * bit_ns_ - s.sof_ns;
    if (plan.rx_delivered) {
      deliver_all();
    } else if (plan.rx_detect_bit >= 0) {
      for_receivers([&](Mcp2515& c) {
        c.rec_ = std::min(kMaxRec, c.rec_ + plan.rec_delta);
        update_state(c, now);
      });
    }
    tx.tec_ += plan.tec_delta;
    ++slot.attempts;
    if (s.slot < kTxBufferCount) tx.tx_flags_[s.slot] |= kTxCtrlTxerr;
    tx.intf_ |= kIntMerr | kIntErr;
    if (tracing()) {
      const can::EncodedFrame enc = can::encode_frame(slot.rec().frame);
      emit(can::BenchErrorEvent{now, seg, tx.index_, s.slot, s.sof_ns,
                                s.sof_ns + static_cast<TimeNs>(plan.flag_bit) * bit_ns_,
                                to_string(plan.kind), plan.bit, plan.field, tx.tec_, tx.rec_,
                                transmitter_error_frame(plan, enc, slot.rec().frame.extended, tx.tec_, tx.rec_)});
    }
    const bool was_bus_off = tx.state_ == can::ControllerState::bus_off;
    update_state(tx, now);
    s.run_start_ns = now - can::kErrorDelimiterBits * bit_ns_;  // the error delimiter on
    s.idle_at_ns = now + can::kIntermissionBits * bit_ns_;
    if (!was_bus_off && tx.state_ == can::ControllerState::bus_off) {
      // Bus-off: the requests stay loaded and go out after recovery (the chip recovers
      // by itself after 128 x 11 recessive bits).
      tx.busoff_count_ = 0;
    } else if (tx.one_shot_ && s.slot < kTxBufferCount) {
      tx.finish_slot(s.slot, TxOutcome::one_shot_failed, now);
      tx.update_offer();
    }
  }
  // Bus-off controllers start a new run of recessive bits.
  if (busoff_nodes_ > 0) {
    for (Mcp2515* cp : s.members) {
      if (cp->state_ == can::ControllerState::bus_off) cp->busoff_run_start_ns_ = s.run_start_ns;
    }
  }
  if (tx.state_ == can::ControllerState::error_passive) {
    tx.earliest_sof_ns_ = s.idle_at_ns + kSuspendBits * bit_ns_;
  }
  sync_hot(tx);
  finishing_seg_ = -1;
  // Node faults asked for while this frame was on the wire take effect now.
  if (tx.next_segment_ >= 0) move_to_segment(tx, tx.next_segment_);
  choose(seg);
}

void VirtualBus::move_to_segment(Mcp2515& c, int seg) {
  c.next_segment_ = -1;
  const int old = c.segment_;
  if (old == seg) return;
  Segment& o = segments_[static_cast<std::size_t>(old)];
  if (o.active && o.node == c.index_ && scheduler_.now() > o.sof_ns) {
    c.next_segment_ = seg;  // on the wire: moves when this frame ends
    return;
  }
  auto& from = o.members;
  from.erase(std::find(from.begin(), from.end(), &c));
  o.ids.erase(std::find(o.ids.begin(), o.ids.end(), c.index_));
  Segment& n0 = segments_[static_cast<std::size_t>(seg)];
  auto& to = n0.members;
  // Kept in index order: at equal arbitration fields the lower index wins.
  to.insert(std::upper_bound(to.begin(), to.end(), &c,
                             [](const Mcp2515* a, const Mcp2515* b) { return a->index_ < b->index_; }),
            &c);
  n0.ids.insert(std::upper_bound(n0.ids.begin(), n0.ids.end(), c.index_), c.index_);
  c.segment_ = seg;
  c.earliest_sof_ns_ = std::max(c.earliest_sof_ns_, scheduler_.now());
  sync_hot(c);
  c.busoff_run_start_ns_ = scheduler_.now();
  if (o.active && scheduler_.now() <= o.sof_ns) choose(old);
  Segment& n = segments_[static_cast<std::size_t>(seg)];
  if (!n.active || scheduler_.now() <= n.sof_ns) choose(seg);
}

void VirtualBus::sync_hot(const Mcp2515& c) {
  Hot& h = hot_[static_cast<std::size_t>(c.index_)];
  h.offered = c.offered_;
  h.offer_key = c.offer_key_;
  h.offer_serial = c.offer_serial_;
  h.earliest_sof_ns = c.earliest_sof_ns_;
  h.bus_off = c.state_ == can::ControllerState::bus_off;
  if (h.rec_nonzero != (c.rec_ > 0)) rec_nonzero_nodes_ += c.rec_ > 0 ? 1 : -1;
  h.rec_nonzero = c.rec_ > 0;
  h.one_shot = c.one_shot_;
  h.seg = c.segment_;
  listening_[static_cast<std::size_t>(c.index_)] = h.seg == 0 && !h.bus_off;
  place(c.index_);
}

void VirtualBus::build_takers(std::uint32_t id) {
  std::vector<Taker>& list = takers_[id];
  list.clear();
  for (const auto& c : controllers_) {
    const Hot& h = hot(c->index_);
    const int hit0 = h.std_hit(0, id);
    const int hit1 = hit0 != -2 ? -2 : h.std_hit(1, id);
    if (hit0 == -2 && hit1 == -2) continue;
    list.push_back(Taker{c.get(), c->index_, static_cast<std::int8_t>(hit0), static_cast<std::int8_t>(hit1)});
  }
  takers_gen_[id] = accept_gen_;
}

void VirtualBus::compile_rx(const Mcp2515& c) {
  Hot& h = hot_[static_cast<std::size_t>(c.index_)];
  const RxConfig& rx = c.rx_config_;
  h.accept_all[0] = rx.accept_all[0];
  h.accept_all[1] = rx.accept_all[1];
  h.masks[0] = rx.masks[0];
  h.masks[1] = rx.masks[1];
  h.std_filters = 0;
  for (int f = 0; f < kRxFilterCount; ++f) {
    h.filters[f] = rx.filters[static_cast<std::size_t>(f)].id;
    if (!rx.filters[static_cast<std::size_t>(f)].extended) h.std_filters |= static_cast<std::uint8_t>(1U << f);
  }
  ++accept_gen_;  // every list is built again when next used
}

void VirtualBus::disconnect(int node) { move_to_segment(controller(node), node + 1); }
void VirtualBus::reconnect(int node) { move_to_segment(controller(node), 0); }
bool VirtualBus::connected(int node) const {
  const Mcp2515& c = *controllers_.at(static_cast<std::size_t>(node));
  return (c.next_segment_ >= 0 ? c.next_segment_ : c.segment_) == 0;
}

void VirtualBus::set_babbling(int node, const can::Frame& frame) {
  Mcp2515& c = controller(node);
  if (frame.is_error()) throw std::invalid_argument("a babbling node sends data or remote frames");
  c.load(Mcp2515::kBabbleSlot, frame, 3, now());
  c.update_offer();
}

void VirtualBus::stop_babbling(int node) {
  Mcp2515& c = controller(node);
  request_gone(c, Mcp2515::kBabbleSlot);
  c.tx_pending_ &= static_cast<std::uint8_t>(~(1U << Mcp2515::kBabbleSlot));
  hot(node).slot_serial[Mcp2515::kBabbleSlot] = 0;
  c.update_offer();
}

int VirtualBus::add_fault(const FaultRule& rule) {
  if (!(rule.probability >= 0.0 && rule.probability <= 1.0)) {
    throw std::invalid_argument(fmt::format("fault probability {} outside 0..1", rule.probability));
  }
  rules_.push_back(Rule{rule, 0, true});
  // A rule can change the coming transmission if its SOF is still ahead.
  Segment& s = segments_[0];
  if (s.active && scheduler_.now() <= s.sof_ns) choose(0);
  return static_cast<int>(rules_.size()) - 1;
}

void VirtualBus::remove_fault(int id) {
  if (id < 0 || id >= static_cast<int>(rules_.size())) {
    throw std::invalid_argument(fmt::format("no fault rule {}", id));
  }
  rules_[static_cast<std::size_t>(id)].live = false;
}

}  // namespace hil::bench
