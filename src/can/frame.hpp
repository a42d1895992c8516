#pragma once
// The CAN frame model shared by every part of the product.
//
// A Frame is one frame as SocketCAN presents it: a classical CAN data frame, a remote
// frame, an error frame as the kernel reports bus errors (see error_frame.hpp), or a CAN
// FD data frame (ISO 11898-1:2015; fdf set, with its BRS and ESI bits). Identifiers are
// kept without flag bits; socketcan_id() and from_socketcan() convert to and from the
// kernel's can_id with CAN_EFF_FLAG / CAN_RTR_FLAG / CAN_ERR_FLAG.
//
// `dlc` is the 4-bit data length code the wire carries, 0..15. A CAN FD frame carries
// fd_dlc_to_length(dlc) bytes (0..8, 12, 16, 20, 24, 32, 48, 64). A classical frame with
// DLC 9..15 is legal on the wire and carries 8 bytes (SocketCAN's len8_dlc). So the bytes
// on the wire are payload(), never `dlc` itself.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace hil::can {

/// Time everywhere in the product: signed 64-bit nanoseconds.
using TimeNs = std::int64_t;

inline constexpr std::uint32_t kMaxStandardId = 0x7FF;       // 11-bit identifier
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;  // 29-bit identifier
inline constexpr std::uint8_t kMaxDlc = 8;                   // classical CAN data bytes
inline constexpr std::uint8_t kMaxDlcCode = 15;              // 4-bit DLC field
inline constexpr std::size_t kMaxFdData = 64;                // CAN FD data bytes

/// Bytes a CAN FD frame carries for data length code `dlc` (0..15; higher bits ignored).
constexpr std::uint8_t fd_dlc_to_length(std::uint8_t dlc) {
  constexpr std::uint8_t kLen[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  return kLen[dlc & 0xFU];
}

/// The smallest CAN FD DLC whose length holds `length` bytes (0..64): what the kernel does
/// with a canfd_frame whose len is not one of the 16 lengths. 15 for more than 64.
/// A table, not a search: the candump parser calls it for every CAN FD line, whose lengths
/// vary from frame to frame, so that a loop's branches would be mispredicted.
constexpr std::uint8_t fd_length_to_dlc(std::size_t length) {
  constexpr auto kDlc = [] {
    std::array<std::uint8_t, kMaxFdData + 1> t{};
    for (std::size_t n = 0; n <= kMaxFdData; ++n) {
      std::uint8_t dlc = n <= 8 ? static_cast<std::uint8_t>(n) : 9;
      while (dlc < 15 && fd_dlc_to_length(dlc) < n) ++dlc;
      t[n] = dlc;
    }
    return t;
  }();
  return length <= kMaxFdData ? kDlc[length] : kMaxDlcCode;
}

/// True if `length` is one of the 16 data lengths of CAN FD.
constexpr bool is_fd_length(std::size_t length) {
  return length <= kMaxFdData && fd_dlc_to_length(fd_length_to_dlc(length)) == length;
}

/// Bytes a classical data frame with data length code `dlc` carries: min(dlc, 8).
constexpr std::uint8_t classical_dlc_to_length(std::uint8_t dlc) {
  return dlc > kMaxDlc ? kMaxDlc : dlc;
}

// The flag bits of the kernel's can_id (linux/can.h).
inline constexpr std::uint32_t kSocketCanEffFlag = 0x80000000U;
inline constexpr std::uint32_t kSocketCanRtrFlag = 0x40000000U;
inline constexpr std::uint32_t kSocketCanErrFlag = 0x20000000U;
// struct canfd_frame's flags byte (linux/can.h): bit rate switch, error state indicator,
// and (Linux 5.14 and later) "this is a CAN FD frame", set by the kernel on FD frames.
inline constexpr std::uint8_t kCanFdBrs = 0x01;
inline constexpr std::uint8_t kCanFdEsi = 0x02;
inline constexpr std::uint8_t kCanFdFdf = 0x04;

enum class FrameKind : std::uint8_t { data, remote, error };

struct Frame {
  /// 11- or 29-bit identifier. For an error frame: the error class bits (CAN_ERR_MASK).
  std::uint32_t id = 0;
  bool extended = false;  // 29-bit identifier (IDE bit recessive)
  FrameKind kind = FrameKind::data;
  /// Data length code 0..15 as on the wire (see the header comment). For a remote frame:
  /// the requested length (no data follows).
  std::uint8_t dlc = 0;
  std::array<std::uint8_t, kMaxFdData> data{};  // bytes beyond payload() are zero
  /// CAN FD format (FDF bit recessive). Data frames only; then brs and esi apply.
  bool fdf = false;
  /// Bit rate switch: the data phase runs at the data bit rate (CAN FD only).
  bool brs = false;
  /// Error state indicator: the transmitter was error passive (CAN FD only).
  bool esi = false;

  /// A data frame; throws std::invalid_argument on an identifier or length out of range.
  static Frame make_data(std::uint32_t id, std::span<const std::uint8_t> payload,
                         bool extended = false);
  /// A classical data frame with data length code `dlc` 0..15: `payload` holds dlc bytes,
  /// or 8 for DLC 9..15. Throws std::invalid_argument otherwise.
  static Frame make_data_dlc(std::uint32_t id, std::uint8_t dlc,
                             std::span<const std::uint8_t> payload, bool extended = false);
  /// A CAN FD data frame; `payload` must be one of the 16 FD lengths (is_fd_length).
  /// Throws std::invalid_argument on an identifier or length out of range.
  static Frame make_fd(std::uint32_t id, std::span<const std::uint8_t> payload,
                       bool extended = false, bool brs = false, bool esi = false);
  /// A remote frame requesting `dlc` bytes.
  static Frame make_remote(std::uint32_t id, std::uint8_t dlc = 0, bool extended = false);
  /// An error frame with class bits `error_class` and the 8 data bytes of linux/can/error.h.
  static Frame make_error(std::uint32_t error_class, const std::array<std::uint8_t, 8>& bytes);

  bool is_data() const { return kind == FrameKind::data; }
  bool is_remote() const { return kind == FrameKind::remote; }
  bool is_error() const { return kind == FrameKind::error; }

  bool is_fd() const { return fdf; }

  /// Number of data bytes on the wire: 0 for remote frames, fd_dlc_to_length(dlc) for CAN
  /// FD, min(dlc, 8) for classical data and error frames.
  std::size_t data_length() const {
    if (kind == FrameKind::remote) return 0;
    return fdf ? fd_dlc_to_length(dlc) : classical_dlc_to_length(dlc);
  }

  /// The data bytes actually carried on the wire (empty for remote frames).
  std::span<const std::uint8_t> payload() const { return {data.data(), data_length()}; }

  /// The kernel's can_id with flag bits, as in struct can_frame.
  std::uint32_t socketcan_id() const;
  /// Builds a Frame from struct can_frame's fields; throws std::invalid_argument if len > 8.
  /// `len8_dlc` (struct can_frame's len8_dlc, 9..15 when len is 8) gives a classical DLC
  /// above 8; other values are ignored.
  static Frame from_socketcan(std::uint32_t can_id, std::uint8_t len, const std::uint8_t* bytes,
                              std::uint8_t len8_dlc = 0);
  /// Builds a CAN FD Frame from struct canfd_frame's fields (`flags`: kCanFdBrs,
  /// kCanFdEsi). A len that is not an FD length is rounded up to the next one, the extra
  /// bytes zero, as the kernel does; throws std::invalid_argument if len > 64 or can_id
  /// has CAN_RTR_FLAG or CAN_ERR_FLAG (CAN FD has neither).
  static Frame from_socketcan_fd(std::uint32_t can_id, std::uint8_t len, std::uint8_t flags,
                                 const std::uint8_t* bytes);
  /// struct canfd_frame's flags byte: kCanFdFdf | BRS | ESI for an FD frame, 0 otherwise.
  std::uint8_t socketcan_fd_flags() const;

  friend bool operator==(const Frame&, const Frame&) = default;
};

/// A frame with the time it was seen (start of the log line, or end of frame on the bus).
struct TimedFrame {
  TimeNs time_ns = 0;
  Frame frame;
  friend bool operator==(const TimedFrame&, const TimedFrame&) = default;
};

/// True if the identifier fits its format (11 or 29 bits).
constexpr bool id_in_range(std::uint32_t id, bool extended) {
  return id <= (extended ? kMaxExtendedId : kMaxStandardId);
}

}  // namespace hil::can
