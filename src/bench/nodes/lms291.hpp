#pragma once
// SICK LMS291-S05 serial link: the scanner's telegrams as the real device sends them, and a
// streaming parser for the laser node's firmware. Written here by hand because no Debian
// package implements the LMS2xx protocol (sicktoolbox is not packaged for this release).
//
// Frame: STX 0x02 | ADDR | LEN (u16 LE) | CMD | data | [STATUS] | CRC (u16 LE).
//   ADDR 0x00 host -> scanner, 0x80 scanner -> host. LEN counts CMD, data and STATUS;
//   the frame is LEN + 6 bytes. The CRC (crc16() below) covers STX to the last byte
//   before the CRC. Replies to requests are preceded by a lone ACK 0x06 (NAK 0x15);
//   continuous 0xB0 telegrams are not. Reply code = command + 0x80.
// Measured values (reply 0xB0): info word (u16 LE: bits 0-9 value count, 11-12 partial
//   scan number, 13 partial-scan flag, 14-15 unit: 00 cm, 01 mm), N values (u16 LE, bits
//   0-12 distance), STATUS (0x10 normally).
//
// Pacing: the link runs 8N1, so each byte takes 10 bits / baud; a 181-value telegram
// (372 bytes) takes 96.875 ms at 38400 baud. The mirror turns at 75 Hz; a 0.5 deg scan
// interleaves 2 turns, 0.25 deg 4 turns. In continuous mode the scanner sends the latest
// complete scan each time the line is free, so the serial link bounds the scan rate.

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "can/frame.hpp"

namespace hil::bench::lms {

using can::TimeNs;

inline constexpr std::uint8_t kStx = 0x02;
inline constexpr std::uint8_t kAck = 0x06;
inline constexpr std::uint8_t kNak = 0x15;
inline constexpr std::uint8_t kHostAddress = 0x00;
inline constexpr std::uint8_t kScannerAddress = 0x80;  // 0x80 + scanner address 0
inline constexpr std::uint8_t kStatusOk = 0x10;
inline constexpr std::size_t kMaxFrameBytes = 812;  // 401 values
inline constexpr std::size_t kFrameOverheadBytes = 6;  // STX, ADDR, LEN(2), CRC(2)

// Reserved distances of the 13-bit range (default measuring mode).
inline constexpr std::uint16_t kDistanceMask = 0x1FFF;
inline constexpr std::uint16_t kValueInvalid = 8191;
inline constexpr std::uint16_t kValueDazzle = 8190;
inline constexpr std::uint16_t kValueOverflow = 8189;

// Commands (host -> scanner) and their baud codes.
inline constexpr std::uint8_t kCmdMode = 0x20;
inline constexpr std::uint8_t kCmdRequestValues = 0x30;
inline constexpr std::uint8_t kCmdStatus = 0x31;
inline constexpr std::uint8_t kCmdType = 0x3A;
inline constexpr std::uint8_t kCmdVariant = 0x3B;
inline constexpr std::uint8_t kModeConfig = 0x00;       // + 8-byte password "SICK_LMS"
inline constexpr std::uint8_t kModeContinuous = 0x24;   // continuous output of all values
inline constexpr std::uint8_t kModeStop = 0x25;         // stop continuous output
inline constexpr std::uint8_t kBaud38400 = 0x40;
inline constexpr std::uint8_t kBaud19200 = 0x41;
inline constexpr std::uint8_t kBaud9600 = 0x42;  // power-up default
inline constexpr std::uint8_t kBaud500k = 0x48;

/// SICK CRC-16 over `bytes` (no reflection, no final XOR), as the telegram listing gives it.
std::uint16_t crc16(std::span<const std::uint8_t> bytes);

/// A whole frame: STX, `address`, LEN, `command`, `data`, optional `status`, CRC.
/// Throws std::invalid_argument if it would exceed kMaxFrameBytes.
std::vector<std::uint8_t> make_frame(std::uint8_t address, std::uint8_t command,
                                     std::span<const std::uint8_t> data,
                                     std::optional<std::uint8_t> status);

enum class Unit : std::uint8_t { cm = 0, mm = 1 };

/// The 0xB0 reply for `values` (raw 13-bit distances with flag bits 13-15 as given).
std::vector<std::uint8_t> measured_values_frame(std::span<const std::uint16_t> values,
                                                Unit unit, std::uint8_t status = kStatusOk);

/// Bus time of one byte at 8N1: 10 bits / baud, in ns (rounded to nearest).
TimeNs byte_time_ns(std::uint32_t baud);
/// Baud rate of a 0x20 baud code, or 0 if the code is not a baud code.
std::uint32_t baud_of_code(std::uint8_t code);

/// One telegram as the parser reassembled it.
struct Telegram {
  std::uint8_t address = 0;
  std::uint8_t command = 0;
  std::vector<std::uint8_t> data;  // bytes between CMD and STATUS
  std::uint8_t status = 0;         // the byte before the CRC (replies carry one)
};

/// Streaming parser for the host side (the laser node): feed bytes as the UART delivers
/// them; a complete, CRC-checked telegram from `address` comes out of feed(). Garbage,
/// lone ACK/NAK bytes, bad lengths and CRC failures are skipped and counted; after a CRC
/// failure it resynchronises on the next STX inside the rejected bytes.
class TelegramParser {
 public:
  /// `with_status`: the frames carry a STATUS byte before the CRC (scanner replies do,
  /// host requests do not).
  explicit TelegramParser(std::uint8_t address = kScannerAddress, bool with_status = true)
      : address_(address), with_status_(with_status) {}

  /// Consumes `bytes`; returns the telegrams they complete, in order.
  std::vector<Telegram> feed(std::span<const std::uint8_t> bytes);
  /// The same, with the telegrams appended to `out` (a buffer the caller reuses).
  void feed(std::span<const std::uint8_t> bytes, std::vector<Telegram>& out);

  std::uint64_t telegrams() const { return telegrams_; }
  std::uint64_t crc_errors() const { return crc_errors_; }
  std::uint64_t length_errors() const { return length_errors_; }
  std::uint64_t bytes_discarded() const { return discarded_; }
  std::uint64_t acks() const { return acks_; }
  std::uint64_t naks() const { return naks_; }

 private:
  void step(std::uint8_t byte, std::vector<Telegram>& out);
  void reject();

  std::uint8_t address_;
  bool with_status_;
  std::vector<std::uint8_t> buf_;      // bytes of the frame being assembled, from STX
  std::deque<std::uint8_t> pending_;   // rejected bytes to examine again, before the rest of the input
  std::uint64_t telegrams_ = 0, crc_errors_ = 0, length_errors_ = 0, discarded_ = 0;
  std::uint64_t acks_ = 0, naks_ = 0;
};

/// Values of a 0xB0 telegram.
struct MeasuredValues {
  Unit unit = Unit::cm;
  bool partial_scan = false;
  int partial_scan_number = 0;
  std::vector<std::uint16_t> values;  // raw u16, bits 0-12 distance
};
/// Decodes a 0xB0 telegram; std::nullopt if it is not one or its count disagrees with
/// its length.
std::optional<MeasuredValues> decode_measured_values(const Telegram& telegram);

/// Scanner configuration: angular field and resolution as the 0x3B command sets them.
struct ScanConfig {
  int angle_deg = 180;           // 100 or 180
  int resolution_cdeg = 100;     // 100, 50 or 25 (0.01 deg)
  Unit unit = Unit::mm;          // 8 m range in mm
  std::uint32_t baud = 9600;     // power-up default

  int value_count() const { return angle_deg * 100 / resolution_cdeg + 1; }
  /// Angle of the first value, deg, scanner frame (0 deg = right, 90 deg = straight ahead).
  double start_deg() const { return 90.0 - angle_deg / 2.0; }
  double step_deg() const { return resolution_cdeg / 100.0; }
  /// Mirror turns per complete scan (75 Hz mirror; 0.5 deg interleaves 2, 0.25 deg 4).
  int turns_per_scan() const { return 100 / resolution_cdeg; }
  bool valid() const;
};

inline constexpr TimeNs kMirrorPeriodNs = 13'333'333;  // 1 / 75 Hz

/// The emulated scanner. Host bytes go in with host_write(); scanner bytes come out
/// paced by the baud rate with read_until(). Distances come from `source`, called with
/// the scan time and the beam angles (deg, scanner frame), returning ranges in m
/// (infinity or NaN: no echo within range).
class Lms291 {
 public:
  using RangeSource = std::function<std::vector<double>(TimeNs t_ns, const ScanConfig&)>;

  explicit Lms291(RangeSource source, ScanConfig config = {});

  /// Bytes from the host, arriving over the line starting at `t_ns` (paced at the baud).
  void host_write(TimeNs t_ns, std::span<const std::uint8_t> bytes);

  /// Every scanner byte whose last bit is on the line by `t_ns`, in order. Generates the
  /// continuous telegrams due up to `t_ns` first.
  std::vector<std::uint8_t> read_until(TimeNs t_ns);
  /// The same bytes into `out` (cleared first; a buffer the caller reuses).
  void read_until(TimeNs t_ns, std::vector<std::uint8_t>& out);
  /// Time the next scanner byte completes, or INT64_MAX when none is pending or due.
  TimeNs next_byte_time_ns() const;

  const ScanConfig& config() const { return config_; }
  bool continuous() const { return continuous_; }
  std::uint64_t telegrams_sent() const { return scans_sent_; }
  /// A failed scanner sends nothing (sensor failure injection).
  void set_failed(bool failed) { failed_ = failed; }

 private:
  void handle_request(TimeNs t_ns, const Telegram& request);
  void send(TimeNs t_ns, std::span<const std::uint8_t> bytes);
  void reply(TimeNs t_ns, std::uint8_t command, std::span<const std::uint8_t> data);
  void generate_until(TimeNs t_ns);
  std::vector<std::uint8_t> scan_frame(TimeNs t_ns);

  RangeSource source_;
  ScanConfig config_;
  bool continuous_ = false;
  bool failed_ = false;
  TimeNs line_free_ns_ = 0;  // time the last queued byte completes
  TimeNs host_free_ns_ = 0;
  TelegramParser host_parser_{kHostAddress, false};
  struct TimedByte {
    TimeNs done_ns;
    std::uint8_t byte;
  };
  // Bytes on their way to the host: out_[out_head_] onwards, in completion order. A vector
  // read from a head index, compacted as it is read: no allocation per byte or per read.
  std::vector<TimedByte> out_;
  std::size_t out_head_ = 0;
  std::uint64_t scans_sent_ = 0;
};

}  // namespace hil::bench::lms
