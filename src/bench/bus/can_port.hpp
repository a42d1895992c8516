#pragma once
// The port through which a node's firmware talks to its CAN controller.
//
// It is shaped after the MCP2515 as the firmware sees it over SPI: three transmit buffers
// with priority bits (TXP), abort (ABAT / per-buffer abort) and one-shot mode (OSM); two
// receive buffers behind masks and filters, read by the firmware; the interrupt flags
// (CANINTF) and error registers (TEC, REC, EFLG). The virtual bus's Mcp2515 model
// implements it; a SocketCAN interface or a network bridge can implement it too, so a
// node's firmware does not know which bus it runs on.
//
// Time: every time is bus (virtual) time in int64 ns. A node's own clock may drift; the
// port converts the firmware's local durations to bus time (local_to_bus_ns), so periodic
// tasks scheduled through it run fast or slow by the node's drift.
//
// Callbacks run inside scheduler events, at the bus time given in their argument; they may
// call back into the port (submit, read, abort).

#include <array>
#include <cstdint>
#include <functional>
#include <optional>

#include "can/error_frame.hpp"
#include "can/frame.hpp"

namespace hil::bench {

using can::TimeNs;

inline constexpr int kTxBufferCount = 3;  // TXB0..TXB2
inline constexpr int kRxBufferCount = 2;  // RXB0, RXB1
inline constexpr int kRxFilterCount = 6;  // RXF0..RXF5 (RXF0-1 for RXB0, RXF2-5 for RXB1)

// CANINTF bits (MCP2515 register 7-2).
inline constexpr std::uint8_t kIntRx0 = 0x01;   // RX0IF: RXB0 holds a frame
inline constexpr std::uint8_t kIntRx1 = 0x02;   // RX1IF
inline constexpr std::uint8_t kIntTx0 = 0x04;   // TX0IF: TXB0 sent
inline constexpr std::uint8_t kIntTx1 = 0x08;
inline constexpr std::uint8_t kIntTx2 = 0x10;
inline constexpr std::uint8_t kIntErr = 0x20;   // ERRIF: an EFLG condition changed
inline constexpr std::uint8_t kIntMerr = 0x80;  // MERRF: error during a transmission/reception

// EFLG bits (MCP2515 register 6-6).
inline constexpr std::uint8_t kEflgEwarn = 0x01;   // TEC or REC >= 96
inline constexpr std::uint8_t kEflgRxwar = 0x02;   // REC >= 96
inline constexpr std::uint8_t kEflgTxwar = 0x04;   // TEC >= 96
inline constexpr std::uint8_t kEflgRxep = 0x08;    // REC >= 128
inline constexpr std::uint8_t kEflgTxep = 0x10;    // TEC >= 128
inline constexpr std::uint8_t kEflgTxbo = 0x20;    // bus-off (TEC > 255)
inline constexpr std::uint8_t kEflgRx0ovr = 0x40;  // a frame was lost: RXB0 full
inline constexpr std::uint8_t kEflgRx1ovr = 0x80;  // a frame was lost: RXB1 full

/// The error registers and the state they imply.
struct ErrorStatus {
  int tec = 0;  // transmit error counter, 0..256 (256 stands for "above 255": bus-off)
  int rec = 0;  // receive error counter, 0..255
  std::uint8_t eflg = 0;
  can::ControllerState state = can::ControllerState::error_active;
};

/// Why a transmit buffer became free.
enum class TxOutcome : std::uint8_t {
  sent,       // transmitted and acknowledged (TXnIF)
  aborted,    // abort() / abort_all() before it started (ABTF)
  one_shot_failed,  // one-shot mode: lost arbitration or hit an error (ABTF, MLOA or TXERR)
  bus_off,    // dropped at bus-off (ports that flush on bus-off; the MCP2515 model keeps
              // its requests and sends them after recovery)
};
const char* to_string(TxOutcome outcome);

/// A frame read out of a receive buffer.
struct RxMessage {
  can::Frame frame;
  TimeNs eof_ns = 0;   // end of frame on the bus: when the frame entered the buffer
  int rx_buffer = 0;   // 0 = RXB0, 1 = RXB1
  int filter_hit = 0;  // FILHIT: 0..5 = RXFn; -1 when the buffer's filters were off (RXM=11)
};

/// Tells the firmware how a transmit request ended.
struct TxResult {
  int buffer = 0;
  TxOutcome outcome = TxOutcome::sent;
  can::Frame frame;
  TimeNs queued_ns = 0;  // when submit() loaded it
  TimeNs time_ns = 0;    // end of frame (sent), or when it was dropped
};

/// Acceptance masks and filters (RXMn, RXFn) in the MCP2515's 29-bit layout: bits 28..18
/// hold the standard identifier (SIDn), bits 17..0 the extension (EIDn). For a standard
/// frame only bits 28..18 are compared (data-byte filtering of the chip is not modelled).
struct RxFilter {
  std::uint32_t id = 0;   // in the 29-bit layout; use std_filter()/ext_filter()
  bool extended = false;  // EXIDE: the filter applies to extended frames only (else standard only)
};
struct RxConfig {
  /// RXM bits per buffer: true = filters off, accept any frame (RXM=11); false = filters on.
  std::array<bool, kRxBufferCount> accept_all{true, true};
  std::array<std::uint32_t, kRxBufferCount> masks{0, 0};  // RXM0, RXM1 (29-bit layout)
  std::array<RxFilter, kRxFilterCount> filters{};
  bool rollover = true;  // BUKT: a frame for a full RXB0 goes to RXB1
};
/// Mask/filter helpers in the 29-bit layout.
constexpr std::uint32_t std_mask(std::uint32_t sid_bits) { return (sid_bits & 0x7FFU) << 18; }
constexpr RxFilter std_filter(std::uint32_t sid) { return {(sid & 0x7FFU) << 18, false}; }
constexpr RxFilter ext_filter(std::uint32_t eid) { return {eid & 0x1FFFFFFFU, true}; }

class CanPort {
 public:
  virtual ~CanPort() = default;

  /// Current bus time.
  virtual TimeNs now() const = 0;

  // ---- transmit ----
  /// Loads `frame` into TX buffer `buffer` (0..2) with priority `txp` (0..3, 3 highest) and
  /// requests transmission (TXREQ). Returns false, changing nothing, if that buffer still
  /// holds a pending request, the controller is bus-off, or the node's firmware is silent.
  /// Throws std::invalid_argument for a buffer or priority out of range or an error frame.
  virtual bool submit(int buffer, const can::Frame& frame, int txp = 0) = 0;
  /// Loads into the lowest-numbered free buffer; returns it, or -1 when all three are busy.
  virtual int submit_any(const can::Frame& frame, int txp = 0) = 0;
  /// True while `buffer` holds a request not yet sent (TXREQ set).
  virtual bool tx_pending(int buffer) const = 0;
  /// Aborts one buffer's pending request (a frame already on the wire completes).
  virtual void abort(int buffer) = 0;
  /// ABAT: aborts every pending request.
  virtual void abort_all() = 0;
  /// OSM: each request gets one attempt only (no retransmission after an error or a
  /// lost arbitration).
  virtual void set_one_shot(bool on) = 0;
  /// Called when a transmit request ends (sent, aborted, failed one-shot, bus-off). The
  /// result is valid during the call, also when the callback loads that buffer again;
  /// copy it to keep it.
  virtual void on_tx(std::function<void(const TxResult&)> callback) = 0;

  // ---- receive ----
  virtual void configure_rx(const RxConfig& config) = 0;
  /// Interrupt (INT pin, RXnIF): called at end of frame when a frame entered an RX buffer.
  /// The firmware reads it with read(); the buffer stays occupied for the host read
  /// latency (SPI transfer) after read() is called.
  virtual void on_rx_interrupt(std::function<void()> callback) = 0;
  /// Alternative to polling: an interrupt service routine that reads the frame. Called
  /// with the frame at end of frame + host read latency; the buffer is occupied until then
  /// (a frame arriving for a full buffer is lost: RXnOVR).
  virtual void on_rx(std::function<void(const RxMessage&)> callback) = 0;
  /// Reads the oldest occupied RX buffer (RXB0 before RXB1 at equal age) and frees it
  /// host-read-latency later; nullopt when both are empty.
  virtual std::optional<RxMessage> read() = 0;
  /// Number of RX buffers holding a frame not yet read (0..2).
  virtual int rx_pending() const = 0;

  // ---- status ----
  virtual ErrorStatus error_status() const = 0;
  /// Called when the error state changes (warning, passive, bus-off, back to active).
  virtual void on_state_change(std::function<void(const ErrorStatus&)> callback) = 0;
  /// CANINTF; clear_interrupt_flags() clears the given bits (and RXnOVR in EFLG with them
  /// when the mask has kIntErr).
  virtual std::uint8_t interrupt_flags() const = 0;
  virtual void clear_interrupt_flags(std::uint8_t mask) = 0;

  // ---- the node's clock ----
  /// Drift of the node's oscillator in parts per million; positive runs fast.
  virtual double clock_drift_ppm() const = 0;
  /// A duration measured by the node's clock, in bus time: local / (1 + ppm·1e-6), rounded.
  TimeNs local_to_bus_ns(TimeNs local_ns) const {
    const double ppm = clock_drift_ppm();
    if (ppm == 0.0) return local_ns;
    return static_cast<TimeNs>(static_cast<double>(local_ns) * 1e6 / (1e6 + ppm) + 0.5);
  }
};

}  // namespace hil::bench
