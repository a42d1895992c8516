#pragma once
// A raw SocketCAN socket bound to one named interface, and the interface's controller
// state read through rtnetlink.
//
// The socket receives every error class (CAN_RAW_ERR_FILTER = CAN_ERR_MASK), gets its own
// frames back as TX confirmations (CAN_RAW_RECV_OWN_MSGS, flagged MSG_CONFIRM), and carries
// kernel receive timestamps (SO_TIMESTAMPING: the driver's hardware stamp where it has one,
// else the kernel's software stamp; each frame says which) and the kernel's count of frames
// dropped from a full receive queue (SO_RXQ_OVFL). The handle is move-only and
// closes in its destructor. Every system call goes through SocketCanSyscalls, one seam that
// tests replace to make each call fail.

#include <sys/socket.h>

#include <cstdint>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "can/error_frame.hpp"
#include "can/frame.hpp"
#include "can/unique_fd.hpp"

struct ifreq;
struct pollfd;

namespace hil::can {

/// A failed system call on a CAN interface. code() holds errno; what() names the
/// interface, the call and, where it helps, the likely cause.
class SocketCanError : public std::system_error {
 public:
  SocketCanError(int errno_value, const std::string& context)
      : std::system_error(errno_value, std::generic_category(), context) {}
};

/// The system calls SocketCan makes. system() holds the real ones.
struct SocketCanSyscalls {
  int (*socket)(int domain, int type, int protocol);
  int (*ioctl)(int fd, unsigned long request, ifreq* request_data);
  int (*bind)(int fd, const sockaddr* address, socklen_t length);
  int (*setsockopt)(int fd, int level, int name, const void* value, socklen_t length);
  long (*write)(int fd, const void* buffer, unsigned long size);
  long (*recvmsg)(int fd, msghdr* message, int flags);
  int (*poll)(pollfd* fds, unsigned long count, int timeout_ms);
  int (*close)(int fd);

  static const SocketCanSyscalls& system();
};

enum class TimestampSource : std::uint8_t { hardware, software, none };
const char* to_string(TimestampSource source);

/// An acceptance filter as struct can_filter has it: a frame passes when
/// (received can_id & mask) == (id & mask); id and mask carry the SocketCAN flag bits.
struct SocketCanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
};

struct SocketCanOptions {
  bool receive_own_frames = true;  // TX confirmation of our own frames
  bool all_errors = true;          // every error class as error frames
  bool timestamps = true;          // kernel timestamps (hardware where the driver has them)
  /// CAN_RAW_FD_FRAMES: receive CAN FD frames too (and allow sending them). The kernel
  /// refuses the option (ENOPROTOOPT) only where it has no CAN FD support at all.
  bool fd_frames = false;
  std::vector<SocketCanFilter> filters;  // empty: receive everything
  /// SO_RXQ_OVFL: each received frame carries the count of frames the kernel dropped for
  /// this socket because its receive queue was full (ReceivedFrame::dropped_total).
  bool count_drops = true;
  /// Receive queue size to ask for, in bytes (0: the kernel's default). SO_RCVBUFFORCE
  /// where permitted (CAP_NET_ADMIN), else SO_RCVBUF, which the kernel caps at
  /// net.core.rmem_max; as candump -r does.
  int receive_buffer_bytes = 0;
};

struct ReceivedFrame {
  TimedFrame frame;  // time_ns: kernel timestamp, CLOCK_REALTIME
  TimestampSource timestamp_source = TimestampSource::none;
  bool own_frame = false;  // our own transmission coming back: the TX confirmation
  /// Frames the kernel dropped for this socket since it was opened (receive queue full),
  /// as of this frame; 0 without SocketCanOptions::count_drops.
  std::uint32_t dropped_total = 0;
};

class SocketCan {
 public:
  /// Opens a raw CAN socket on `interface`. Throws SocketCanError when the kernel has no
  /// CAN support, the interface does not exist or is down, or any call fails.
  static SocketCan open(const std::string& interface, const SocketCanOptions& options = {},
                        const SocketCanSyscalls& calls = SocketCanSyscalls::system());

  SocketCan(SocketCan&& other) noexcept = default;
  SocketCan& operator=(SocketCan&& other) noexcept = default;
  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;
  ~SocketCan() = default;  // the descriptor closes through the seam's close

  /// Queues one frame for transmission; throws SocketCanError (ENOBUFS when the
  /// interface's queue is full, ENETDOWN when it went down).
  void send(const Frame& frame);
  /// Waits up to timeout_ms (-1: forever) for one frame; nullopt on timeout.
  std::optional<ReceivedFrame> receive(int timeout_ms);

  int fd() const { return fd_.get(); }
  const std::string& interface() const { return interface_; }

 private:
  SocketCan(int fd, std::string interface, const SocketCanSyscalls* calls)
      : fd_(fd, calls->close), interface_(std::move(interface)), calls_(calls) {}

  UniqueFd fd_;
  std::string interface_;
  const SocketCanSyscalls* calls_ = nullptr;
};

/// What `ip -details -statistics link show IFACE` prints of a CAN interface.
struct CanLinkStatus {
  ControllerState state = ControllerState::error_active;
  bool stopped = false;  // CAN_STATE_STOPPED or SLEEPING: the controller is not on the bus
  int tx_error_count = 0;  // TEC
  int rx_error_count = 0;  // REC
  std::uint32_t bitrate = 0;       // bit/s
  std::uint32_t sample_point_permille = 0;
  std::uint32_t time_quantum_ns = 0;
  std::uint32_t prop_seg = 0, phase_seg1 = 0, phase_seg2 = 0, sjw = 0, brp = 0;
  std::uint32_t clock_hz = 0;
  std::uint32_t restart_ms = 0;
  // can_device_stats
  std::uint32_t bus_error = 0, error_warning = 0, error_passive = 0, bus_off = 0,
                arbitration_lost = 0, restarts = 0;
};

/// Reads the interface's CAN attributes through rtnetlink (IFLA_CAN_*); throws
/// SocketCanError when the interface is missing or is not a CAN device.
CanLinkStatus read_link_status(const std::string& interface);

}  // namespace hil::can
