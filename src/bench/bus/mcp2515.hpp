#pragma once
// A model of the Microchip MCP2515 stand-alone CAN controller on the virtual bus.
//
// Transmit: three buffers TXB0..2, each with TXP priority bits 0..3. At every arbitration
// the chip offers one pending buffer: the highest TXP, and among equal TXP the highest
// buffer number (MCP2515 datasheet, 3.2 "Transmit priority"). The identifier plays no part
// in that choice, so a node with more ready messages than buffers, or with TXP not
// following the identifiers, shows priority inversion exactly as the chip does.
// Receive: RXB0 (mask RXM0, filters RXF0-1) and RXB1 (RXM1, RXF2-5); BUKT rolls a frame
// for a full RXB0 over into RXB1; a frame for a full buffer is lost (RX0OVR/RX1OVR).
// A buffer is freed when the firmware's read completes: host_read_latency_ns after the
// read starts (the SPI transfer of READ RX BUFFER).
// Errors: TEC/REC per ISO 11898-1 fault confinement, kept by the bus (virtual_bus.hpp).
//
// Everything here is driven by VirtualBus; firmware uses the CanPort interface.

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "bench/bus/can_port.hpp"
#include "can/exact_bits_memo.hpp"

namespace hil::bench {

class VirtualBus;

struct ControllerConfig {
  std::string name;                   // for traces; defaults to "n<index>"
  TimeNs host_read_latency_ns = 0;    // SPI read time of one RX buffer (0 = instant)
  double clock_drift_ppm = 0.0;       // the node's oscillator; positive runs fast
  bool one_shot = false;              // OSM at start
};

class Mcp2515 final : public CanPort {
 public:
  Mcp2515(VirtualBus& bus, int index, ControllerConfig config);
  Mcp2515(const Mcp2515&) = delete;
  Mcp2515& operator=(const Mcp2515&) = delete;

  // ---- CanPort ----
  TimeNs now() const override;
  bool submit(int buffer, const can::Frame& frame, int txp = 0) override;
  int submit_any(const can::Frame& frame, int txp = 0) override;
  bool tx_pending(int buffer) const override;
  void abort(int buffer) override;
  void abort_all() override;
  void set_one_shot(bool on) override;
  void on_tx(std::function<void(const TxResult&)> callback) override { on_tx_ = std::move(callback); }
  void configure_rx(const RxConfig& config) override;
  void on_rx_interrupt(std::function<void()> callback) override {
    on_rx_irq_ = std::move(callback);
    update_rx_direct();
  }
  void on_rx(std::function<void(const RxMessage&)> callback) override {
    on_rx_ = std::move(callback);
    update_rx_direct();
  }
  std::optional<RxMessage> read() override;
  int rx_pending() const override;
  ErrorStatus error_status() const override;
  void on_state_change(std::function<void(const ErrorStatus&)> callback) override {
    on_state_ = std::move(callback);
  }
  std::uint8_t interrupt_flags() const override;
  void clear_interrupt_flags(std::uint8_t mask) override;
  double clock_drift_ppm() const override { return config_.clock_drift_ppm; }

  // ---- bench side ----
  /// submit() for a frame the firmware queued earlier (at `queued_ns` <= now): a driver
  /// that aborts and re-loads a request keeps its queue time, so the bench trace measures
  /// the response from when the firmware queued it.
  bool submit_queued(int buffer, const can::Frame& frame, int txp, TimeNs queued_ns);
  int index() const { return index_; }
  const std::string& name() const { return config_.name; }
  void set_clock_drift_ppm(double ppm) { config_.clock_drift_ppm = ppm; }
  void set_host_read_latency_ns(TimeNs ns) {
    config_.host_read_latency_ns = ns;
    rx_latency_ns_ = ns;
    update_rx_direct();
  }
  /// Arbitration rounds lost so far by the request in `buffer` (MLOA count).
  int lost_rounds(int buffer) const;
  /// Frames lost to full RX buffers since the start.
  std::uint64_t rx_overflows() const { return rx_overflows_; }
  std::uint64_t frames_sent() const { return frames_sent_; }
  std::uint64_t frames_received() const { return frames_received_; }

  /// Firmware crashed: no new requests, pending ones dropped, no RX callbacks. The
  /// controller itself keeps acknowledging and receiving (buffers fill up). When the
  /// firmware comes back (`false`) its boot clears the receive buffers and overflow flags.
  void set_firmware_silent(bool silent);
  bool firmware_silent() const { return silent_; }

 private:
  friend class VirtualBus;
  static constexpr int kBabbleSlot = kTxBufferCount;  // a 4th slot for the babbling fault

  struct alignas(64) TxSlot {
    // The request's frame and queue time, kept in the form on_tx reports them: filled
    // when the frame is loaded, so the callback reads stores long done. (A TxResult built
    // at the end of the frame and read at once by a callback that copies the frame stalls
    // on store forwarding.) outcome and time_ns are set when the request ends. Two
    // records: while on_tx holds done[pinned], a frame loaded by the callback goes into
    // the other; a report nested in that callback is passed as a copy.
    // A slot starts a cache line: the length memo (one line, read only when a frame is
    // loaded) comes first, then the fields arbitration and the frame's end read, and the
    // records, so that a load touches three lines and not five or six.
    can::ExactBitsMemo length;  // measures `bits` from the buffer's last frame
    std::uint64_t arb_key = 0;  // arbitration field, bit by bit; lower wins
    std::uint64_t serial = 0;   // which request, so stale bookkeeping is ignored
    int bits = 0;               // exact stuffed length incl. intermission
    int attempts = 0;           // attempts that ended in an error
    int cur = 0;      // the request's record
    int pinned = -1;  // the record on_tx is reading, or -1
    TxResult done[2];
    TxResult& rec() { return done[cur]; }
    const TxResult& rec() const { return done[cur]; }
  };
  // Both start a cache line, so a slot's fields and message take as few lines as they can.
  struct alignas(64) RxSlot {
    bool full = false;           // RXnIF
    bool reading = false;        // read() started, frees at free_at_ns
    std::uint64_t order = 0;     // arrival order, for read()
    TimeNs free_at_ns = 0;       // when an ongoing read completes
    RxMessage message;
  };

  static int check_tx(int buffer) {
    if (buffer < 0 || buffer >= kTxBufferCount) throw_bad_buffer(buffer);
    return buffer;
  }
  [[noreturn]] static void throw_bad_buffer(int buffer);
  bool pending(int slot) const { return ((tx_pending_ >> slot) & 1U) != 0; }
  /// Chooses the offered slot (offered_, offer_key_, offer_serial_) and tells the bus.
  void update_offer();
  /// The choice alone; false if nothing is offered, as before. For finish(), which
  /// copies it to the bus once at its end and arbitrates itself.
  bool pick_offer();
  void load(int slot, const can::Frame& frame, int txp, TimeNs queued_ns);
  void finish_slot(int slot, TxOutcome outcome, TimeNs time_ns);
  /// Acceptance filtering and buffer placement at end of frame.
  void receive(const can::Frame& frame, TimeNs eof_ns);
  /// receive() with the filtering done: `hit0` is RXB0's matching filter (0..1, -1 for
  /// RXM=11, -2 none), `hit1` RXB1's (2..5, -1, -2), as matching_filter() gives them; the
  /// bus keeps them per standard identifier (VirtualBus::takers()).
  void receive_filtered(const can::Frame& frame, TimeNs eof_ns, int hit0, int hit1);
  void release_reads(TimeNs t);
  void deliver_isr(int rx_buffer, std::uint64_t order);
  int matching_filter(const can::Frame& frame, int first, int last, int mask) const;

  // The fields are grouped by who reads them, most used first, so that a frame touches
  // few cache lines of the sender and of each receiver (64 controllers do not fit in L1).
  // Arbitration and the bus's bookkeeping of every frame:
  can::ControllerState state_ = can::ControllerState::error_active;  // maintained by the bus
  int segment_ = 0;             // 0 = the bus; >0 = a private segment (disconnected)
  int offered_ = -1;            // slot offered to arbitration, or -1
  int index_;
  int rec_ = 0;
  int tec_ = 0;
  TimeNs earliest_sof_ns_ = 0;  // suspend transmission of an error-passive transmitter
  std::uint64_t offer_key_ = 0;     // arbitration key of the offered slot
  std::uint64_t offer_serial_ = 0;  // its request serial
  bool one_shot_ = false;
  bool silent_ = false;
  std::uint8_t intf_ = 0;
  std::uint8_t eflg_ovr_ = 0;  // RX0OVR / RX1OVR latched until cleared
  // The TX slots' pending requests (bit s: slot s, the babble slot included) and their TXP,
  // here rather than in the slots so that choosing the offer reads this line alone.
  std::uint8_t tx_pending_ = 0;
  std::uint8_t tx_flags_[kTxBufferCount]{};  // ABTF/MLOA/TXERR per buffer
  std::uint8_t txp_[kTxBufferCount + 1]{};
  VirtualBus& bus_;
  std::uint64_t next_serial_ = 1;
  std::uint64_t rx_order_ = 0;
  std::uint64_t frames_sent_ = 0;
  std::uint64_t frames_received_ = 0;
  // Copies, for reception, of config_.host_read_latency_ns and rx_config_.rollover, kept by
  // the setters: a receiver reads this line and not the configuration's two.
  TimeNs rx_latency_ns_ = 0;
  bool rollover_ = false;
  // An ISR (on_rx) with no interrupt callback and no read latency: a received frame is
  // handed to it at once (update_rx_direct() keeps this with the three).
  bool rx_direct_ = false;
  void update_rx_direct() { rx_direct_ = !on_rx_irq_ && on_rx_ && rx_latency_ns_ == 0; }

  // The firmware's callbacks: the two of reception in one line, read at every reception,
  // then the confirmation's.
  alignas(64) std::function<void()> on_rx_irq_;
  std::function<void(const RxMessage&)> on_rx_;
  std::function<void(const TxResult&)> on_tx_;

  // Reception: the buffers, then the configuration (host read latency).
  std::array<RxSlot, kRxBufferCount> rx_{};
  ControllerConfig config_;
  RxConfig rx_config_{};

  std::array<TxSlot, kTxBufferCount + 1> tx_{};

  // Fault confinement, maintained by the bus.
  int next_segment_ = -1;       // a move asked for while on the wire
  int busoff_count_ = 0;        // 11-recessive-bit sequences seen while bus-off
  TimeNs busoff_run_start_ns_ = 0;
  std::uint64_t recovery_event_ = 0;
  TimeNs recovery_at_ns_ = 0;

  std::uint64_t rx_overflows_ = 0;
  std::function<void(const ErrorStatus&)> on_state_;
};

// TXBnCTRL status bits kept per buffer (MCP2515 register 3-1).
inline constexpr std::uint8_t kTxCtrlAbtf = 0x40;   // message aborted
inline constexpr std::uint8_t kTxCtrlMloa = 0x20;   // message lost arbitration
inline constexpr std::uint8_t kTxCtrlTxerr = 0x10;  // a bus error during transmission

/// The arbitration field as one number, so that a lower value wins exactly as the
/// bit-by-bit comparison on the wire: base ID (11 bits), then SRR (extended) or RTR
/// (standard), then IDE, then the 18 extension bits and the extended RTR. Hence data
/// before remote and standard before extended at equal base IDs.
inline std::uint64_t arbitration_key(const can::Frame& frame) {
  const std::uint64_t rtr = frame.kind == can::FrameKind::remote ? 1U : 0U;
  if (frame.extended) {
    const std::uint64_t base = (frame.id >> 18) & 0x7FFU;
    const std::uint64_t ext = frame.id & 0x3FFFFU;
    return (base << 21) | (1ULL << 20) | (1ULL << 19) | (ext << 1) | rtr;
  }
  return (static_cast<std::uint64_t>(frame.id & 0x7FFU) << 21) | (rtr << 20);
}

}  // namespace hil::bench
