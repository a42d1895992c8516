#include "bench/bus/mcp2515.hpp"

#include <bit>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "bench/bus/virtual_bus.hpp"
#include "can/frame_length.hpp"

namespace hil::bench {

const char* to_string(TxOutcome outcome) {
  switch (outcome) {
    case TxOutcome::sent: return "sent";
    case TxOutcome::aborted: return "aborted";
    case TxOutcome::one_shot_failed: return "one-shot-failed";
    case TxOutcome::bus_off: return "bus-off";
  }
  return "unknown";
}

Mcp2515::Mcp2515(VirtualBus& bus, int index, ControllerConfig config)
    : index_(index), one_shot_(config.one_shot), bus_(bus), config_(std::move(config)) {
  if (config_.name.empty()) config_.name = fmt::format("n{}", index);
  if (config_.host_read_latency_ns < 0) {
    throw std::invalid_argument("host read latency must not be negative");
  }
  rx_latency_ns_ = config_.host_read_latency_ns;
  rollover_ = rx_config_.rollover;
  update_rx_direct();
}

TimeNs Mcp2515::now() const { return bus_.now(); }

void Mcp2515::throw_bad_buffer(int buffer) {
  throw std::invalid_argument(fmt::format("TX buffer {} out of range 0..2", buffer));
}

void Mcp2515::load(int slot, const can::Frame& frame, int txp, TimeNs queued_ns) {
  // The babble slot is loaded over its request; a buffer's last request is gone already
  // (submit() loads only a buffer with nothing pending, and finish_slot() settled it).
  if (slot == kBabbleSlot) bus_.request_gone(*this, slot);
  TxSlot& s = tx_[static_cast<std::size_t>(slot)];
  if (s.pinned == s.cur) s.cur ^= 1;  // loaded from the callback that reports the record
  // Named once: each store through s.rec() could change s.cur as far as the compiler knows.
  TxResult& r = s.rec();
  r.buffer = slot;
  r.frame = frame;
  r.queued_ns = queued_ns;
  const std::uint64_t serial = next_serial_++;
  s.arb_key = arbitration_key(frame);
  s.serial = serial;
  s.bits = s.length.bits(frame);
  txp_[slot] = static_cast<std::uint8_t>(txp);
  s.attempts = 0;
  tx_pending_ |= static_cast<std::uint8_t>(1U << slot);
  auto& h = bus_.hot(index_);
  h.slot_serial[slot] = serial;
  h.slot_lost[slot] = 0;
}

bool Mcp2515::submit(int buffer, const can::Frame& frame, int txp) { return submit_queued(buffer, frame, txp, now()); }

bool Mcp2515::submit_queued(int buffer, const can::Frame& frame, int txp, TimeNs queued_ns) {
  check_tx(buffer);
  if (queued_ns > now()) throw std::invalid_argument("a frame cannot be queued in the future");
  if (txp < 0 || txp > 3) throw std::invalid_argument(fmt::format("TXP {} out of range 0..3", txp));
  if (frame.is_error()) throw std::invalid_argument("an error frame cannot be transmitted");
  if (!can::id_in_range(frame.id, frame.extended) || frame.dlc > can::kMaxDlc) {
    throw std::invalid_argument("frame identifier or DLC out of range");
  }
  if (silent_ || state_ == can::ControllerState::bus_off || pending(buffer)) return false;
  load(buffer, frame, txp, queued_ns);
  tx_flags_[buffer] = 0;
  update_offer();
  return true;
}

int Mcp2515::submit_any(const can::Frame& frame, int txp) {
  for (int b = 0; b < kTxBufferCount; ++b) {
    if (!pending(b)) return submit(b, frame, txp) ? b : -1;
  }
  return -1;
}

bool Mcp2515::tx_pending(int buffer) const { return pending(check_tx(buffer)); }

bool Mcp2515::pick_offer() {
  int best = -1;
  const unsigned p = tx_pending_;
  if ((p >> kBabbleSlot) & 1U) {
    best = kBabbleSlot;
  } else if ((p & (p - 1)) == 0) {
    best = p == 0 ? -1 : std::countr_zero(p);  // one request (or none): no choice to make
  } else {
    // Highest TXP first; at equal TXP the highest buffer number (datasheet 3.2).
    for (int b = kTxBufferCount - 1; b >= 0; --b) {
      if (((p >> b) & 1U) && (best < 0 || txp_[b] > txp_[best])) best = b;
    }
  }
  if (best == offered_ && best < 0) return false;
  offered_ = best;
  if (best >= 0) {
    offer_key_ = tx_[static_cast<std::size_t>(best)].arb_key;
    offer_serial_ = tx_[static_cast<std::size_t>(best)].serial;
  }
  return true;
}

void Mcp2515::update_offer() {
  if (pick_offer()) {
    bus_.sync_hot(*this);
    bus_.offer_changed(*this);
  }
}

void Mcp2515::finish_slot(int slot, TxOutcome outcome, TimeNs time_ns) {
  if (!pending(slot)) return;
  if (slot == kBabbleSlot && outcome == TxOutcome::sent) return;  // babbles on
  TxSlot& s = tx_[static_cast<std::size_t>(slot)];
  bus_.request_gone(*this, slot);
  tx_pending_ &= static_cast<std::uint8_t>(~(1U << slot));
  bus_.hot(index_).slot_serial[slot] = 0;
  if (slot < kTxBufferCount) {
    if (outcome == TxOutcome::sent) {
      intf_ |= static_cast<std::uint8_t>(kIntTx0 << slot);
    } else {
      tx_flags_[slot] |= kTxCtrlAbtf;
    }
  }
  if (outcome != TxOutcome::sent && bus_.tracing()) {
    bus_.emit(can::BenchDropEvent{time_ns, index_, slot, s.rec().queued_ns, to_string(outcome), s.rec().frame});
  }
  if (on_tx_ && slot < kTxBufferCount && !silent_) {
    TxResult& r = s.rec();
    r.outcome = outcome;
    r.time_ns = time_ns;
    if (s.pinned >= 0) {
      const TxResult copy = r;  // a report inside the callback of another
      on_tx_(copy);
    } else {
      s.pinned = s.cur;
      struct Unpin {
        TxSlot& slot;
        ~Unpin() { slot.pinned = -1; }
      } unpin{s};
      on_tx_(r);
    }
  }
}

void Mcp2515::abort(int buffer) {
  check_tx(buffer);
  if (!pending(buffer) || bus_.on_wire(*this, buffer)) return;
  finish_slot(buffer, TxOutcome::aborted, bus_.now());
  update_offer();
}

void Mcp2515::abort_all() {
  for (int b = 0; b < kTxBufferCount; ++b) {
    if (pending(b) && !bus_.on_wire(*this, b)) finish_slot(b, TxOutcome::aborted, bus_.now());
  }
  update_offer();
}

void Mcp2515::set_one_shot(bool on) {
  one_shot_ = on;
  bus_.sync_hot(*this);
}

int Mcp2515::lost_rounds(int buffer) const { return bus_.lost_rounds(index_, check_tx(buffer)); }

void Mcp2515::set_firmware_silent(bool silent) {
  if (silent && !silent_) {
    // The crash takes the pending requests with it (no callbacks: nobody listens).
    silent_ = true;
    for (int b = 0; b < kTxBufferCount; ++b) {
      if (pending(b) && !bus_.on_wire(*this, b)) finish_slot(b, TxOutcome::aborted, bus_.now());
    }
    update_offer();
  }
  if (!silent && silent_) {
    // The firmware boots again: its initialisation reads out and clears what the
    // controller received while nobody listened. Without this both buffers stay full
    // and every later frame overflows, so the rebooted node hears nothing.
    for (RxSlot& r : rx_) r = RxSlot{};
    intf_ &= static_cast<std::uint8_t>(~(kIntRx0 | kIntRx1));
    eflg_ovr_ = 0;
  }
  silent_ = silent;
}

// ---- receive ----

void Mcp2515::configure_rx(const RxConfig& config) {
  rx_config_ = config;
  rollover_ = config.rollover;
  bus_.compile_rx(*this);
}

int Mcp2515::matching_filter(const can::Frame& frame, int first, int last, int mask_index) const {
  const std::uint32_t mask = rx_config_.masks[static_cast<std::size_t>(mask_index)];
  const std::uint32_t id = frame.extended ? frame.id : (frame.id << 18);
  const std::uint32_t cmp_mask = frame.extended ? mask : (mask & 0x1FFC0000U);
  for (int f = first; f <= last; ++f) {
    const RxFilter& filter = rx_config_.filters[static_cast<std::size_t>(f)];
    if (((id ^ filter.id) & cmp_mask) == 0 && filter.extended == frame.extended) return f;
  }
  return -2;
}

void Mcp2515::release_reads(TimeNs t) {
  for (RxSlot& r : rx_) {
    if (r.full && r.reading && r.free_at_ns <= t) {
      r.full = false;
      r.reading = false;
      intf_ &= static_cast<std::uint8_t>(~(&r == &rx_[0] ? kIntRx0 : kIntRx1));
    }
  }
}

void Mcp2515::receive(const can::Frame& frame, TimeNs eof_ns) {
  // RXB0: its filters (or any frame with RXM=11); RXB1's only when RXB0's do not match.
  const int hit0 = rx_config_.accept_all[0] ? -1 : matching_filter(frame, 0, 1, 0);
  const int hit1 = hit0 != -2 ? -2 : rx_config_.accept_all[1] ? -1 : matching_filter(frame, 2, 5, 1);
  receive_filtered(frame, eof_ns, hit0, hit1);
}

void Mcp2515::receive_filtered(const can::Frame& frame, TimeNs eof_ns, int hit0, int hit1) {
  if (rx_[0].reading || rx_[1].reading) release_reads(eof_ns);
  int target = -1;
  int hit = hit0;
  if (hit != -2) {
    if (!rx_[0].full) {
      target = 0;
    } else if (rollover_) {
      target = rx_[1].full ? -1 : 1;
      if (target < 0) {
        eflg_ovr_ |= kEflgRx1ovr;
      }
    } else {
      eflg_ovr_ |= kEflgRx0ovr;
    }
    if (target < 0) {
      ++rx_overflows_;
      intf_ |= kIntErr;
      if (bus_.tracing()) bus_.emit(can::BenchOverflowEvent{eof_ns, index_, rollover_ ? 1 : 0, frame});
      return;
    }
  } else {
    hit = hit1;
    if (hit == -2) return;  // rejected by every filter
    if (rx_[1].full) {
      eflg_ovr_ |= kEflgRx1ovr;
      ++rx_overflows_;
      intf_ |= kIntErr;
      if (bus_.tracing()) bus_.emit(can::BenchOverflowEvent{eof_ns, index_, 1, frame});
      return;
    }
    target = 1;
  }
  RxSlot& r = rx_[static_cast<std::size_t>(target)];
  const std::uint8_t flag = target == 0 ? kIntRx0 : kIntRx1;
  // deliver_isr() at once, with nothing run in between that could have read the buffer:
  // the buffer ends as it was (empty), its RXnIF clear.
  const bool direct = rx_direct_ && !silent_;
  r.full = !direct;
  r.reading = false;
  r.order = ++rx_order_;
  // Field by field: a whole RxMessage built on the stack and copied in stalled the copy's
  // loads on the temporary's just written fields (store forwarding).
  r.message.frame = frame;
  r.message.eof_ns = eof_ns;
  r.message.rx_buffer = target;
  r.message.filter_hit = hit;
  ++frames_received_;
  if (direct) {
    intf_ &= static_cast<std::uint8_t>(~flag);
    on_rx_(r.message);
    return;
  }
  intf_ |= flag;
  if (silent_) return;
  if (on_rx_irq_) on_rx_irq_();
  if (on_rx_) {
    // The service routine's SPI read completes host_read_latency_ns later.
    const std::uint64_t order = r.order;
    if (rx_latency_ns_ == 0) {
      deliver_isr(target, order);
    } else {
      bus_.scheduler().schedule_after(rx_latency_ns_,
                                      [this, target, order] { deliver_isr(target, order); });
    }
  }
}

void Mcp2515::deliver_isr(int rx_buffer, std::uint64_t order) {
  RxSlot& r = rx_[static_cast<std::size_t>(rx_buffer)];
  if (!r.full || r.order != order || r.reading) return;  // read by polling meanwhile
  r.full = false;
  intf_ &= static_cast<std::uint8_t>(~(rx_buffer == 0 ? kIntRx0 : kIntRx1));
  if (on_rx_ && !silent_) on_rx_(r.message);
}

std::optional<RxMessage> Mcp2515::read() {
  const TimeNs t = bus_.now();
  release_reads(t);
  RxSlot* oldest = nullptr;
  for (RxSlot& r : rx_) {
    if (r.full && !r.reading && (oldest == nullptr || r.order < oldest->order)) oldest = &r;
  }
  if (oldest == nullptr) return std::nullopt;
  oldest->reading = true;
  oldest->free_at_ns = t + config_.host_read_latency_ns;
  RxMessage m = oldest->message;
  release_reads(t);
  return m;
}

int Mcp2515::rx_pending() const {
  int n = 0;
  for (const RxSlot& r : rx_) n += (r.full && !r.reading) ? 1 : 0;
  return n;
}

// ---- status ----

ErrorStatus Mcp2515::error_status() const {
  ErrorStatus s;
  s.tec = tec_;
  s.rec = rec_;
  s.state = state_;
  std::uint8_t e = eflg_ovr_;
  if (tec_ >= 96) e |= kEflgTxwar;
  if (rec_ >= 96) e |= kEflgRxwar;
  if (tec_ >= 96 || rec_ >= 96) e |= kEflgEwarn;
  if (tec_ >= 128) e |= kEflgTxep;
  if (rec_ >= 128) e |= kEflgRxep;
  if (state_ == can::ControllerState::bus_off) e |= kEflgTxbo;
  s.eflg = e;
  return s;
}

std::uint8_t Mcp2515::interrupt_flags() const { return intf_; }

void Mcp2515::clear_interrupt_flags(std::uint8_t mask) {
  intf_ &= static_cast<std::uint8_t>(~mask);
  // Clearing RXnIF frees that buffer, as on the chip.
  if (mask & kIntRx0) rx_[0].full = false;
  if (mask & kIntRx1) rx_[1].full = false;
  if (mask & kIntErr) eflg_ovr_ = 0;
}

}  // namespace hil::bench
