#include "can/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/netlink.h>
#include <linux/can/raw.h>
#include <linux/errqueue.h>
#include <linux/net_tstamp.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <libsocketcan.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace hil::can {
namespace {

// EINTR is retried everywhere: a signal is not an error of the socket.
template <typename Call>
auto retry_eintr(Call call) {
  for (;;) {
    auto result = call();
    if (result >= 0 || errno != EINTR) return result;
  }
}

[[noreturn]] void fail(int error, const std::string& interface, const char* call,
                       const char* hint = nullptr) {
  std::string what = fmt::format("CAN interface '{}': {} failed", interface, call);
  if (hint != nullptr) what += fmt::format(" ({})", hint);
  throw SocketCanError(error, what);
}

const char* socket_hint(int error) {
  return error == EAFNOSUPPORT ? "this kernel has no CAN support: load the can and can-raw modules"
                               : nullptr;
}

}  // namespace

const SocketCanSyscalls& SocketCanSyscalls::system() {
  static const SocketCanSyscalls calls{
      [](int domain, int type, int protocol) { return ::socket(domain, type, protocol); },
      [](int fd, unsigned long request, ifreq* data) { return ::ioctl(fd, request, data); },
      [](int fd, const sockaddr* address, socklen_t length) { return ::bind(fd, address, length); },
      [](int fd, int level, int name, const void* value, socklen_t length) {
        return ::setsockopt(fd, level, name, value, length);
      },
      [](int fd, const void* buffer, unsigned long size) {
        return static_cast<long>(::write(fd, buffer, size));
      },
      [](int fd, msghdr* message, int flags) {
        return static_cast<long>(::recvmsg(fd, message, flags));
      },
      [](pollfd* fds, unsigned long count, int timeout_ms) { return ::poll(fds, count, timeout_ms); },
      [](int fd) { return ::close(fd); },
  };
  return calls;
}

const char* to_string(TimestampSource source) {
  switch (source) {
    case TimestampSource::hardware: return "hardware";
    case TimestampSource::software: return "software";
    case TimestampSource::none: return "none";
  }
  return "unknown";
}

SocketCan SocketCan::open(const std::string& interface, const SocketCanOptions& options,
                          const SocketCanSyscalls& calls) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    throw SocketCanError(EINVAL, fmt::format("CAN interface name '{}' must have 1 to {} characters",
                                             interface, IFNAMSIZ - 1));
  }
  const int fd = calls.socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) {
    const int error = errno;
    fail(error, interface, "socket(PF_CAN, SOCK_RAW, CAN_RAW)", socket_hint(error));
  }
  // From here on the handle owns fd, so every throw below closes it.
  SocketCan handle(fd, interface, &calls);

  ifreq request{};
  std::memcpy(request.ifr_name, interface.c_str(), interface.size() + 1);
  if (calls.ioctl(fd, SIOCGIFINDEX, &request) < 0) {
    const int error = errno;
    fail(error, interface, "ioctl(SIOCGIFINDEX)",
         error == ENODEV ? "no such interface" : nullptr);
  }
  const int index = request.ifr_ifindex;
  if (calls.ioctl(fd, SIOCGIFFLAGS, &request) < 0) fail(errno, interface, "ioctl(SIOCGIFFLAGS)");
  if ((request.ifr_flags & IFF_UP) == 0) {
    fail(ENETDOWN, interface, "opening",
         "the interface is down: ip link set IFACE type can bitrate B; ip link set IFACE up");
  }

  const auto set = [&](int level, int name, const void* value, socklen_t length, const char* what) {
    if (calls.setsockopt(fd, level, name, value, length) < 0) fail(errno, interface, what);
  };
  if (options.all_errors) {
    const can_err_mask_t mask = CAN_ERR_MASK;
    set(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask, "setsockopt(CAN_RAW_ERR_FILTER)");
  }
  if (options.receive_own_frames) {
    const int on = 1;
    set(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on, "setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  if (!options.filters.empty()) {
    std::vector<can_filter> filters;
    filters.reserve(options.filters.size());
    for (const auto& f : options.filters) filters.push_back(can_filter{f.id, f.mask});
    set(SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
        static_cast<socklen_t>(filters.size() * sizeof(can_filter)), "setsockopt(CAN_RAW_FILTER)");
  }
  if (options.fd_frames) {
    const int on = 1;
    set(SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on, "setsockopt(CAN_RAW_FD_FRAMES)");
  }
  if (options.timestamps) {
    const int flags = SOF_TIMESTAMPING_RX_HARDWARE | SOF_TIMESTAMPING_RAW_HARDWARE |
                      SOF_TIMESTAMPING_RX_SOFTWARE | SOF_TIMESTAMPING_SOFTWARE;
    set(SOL_SOCKET, SO_TIMESTAMPING, &flags, sizeof flags, "setsockopt(SO_TIMESTAMPING)");
  }

  if (options.count_drops) {
    const int on = 1;
    set(SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on, "setsockopt(SO_RXQ_OVFL)");
  }
  if (options.receive_buffer_bytes > 0) {
    const int bytes = options.receive_buffer_bytes;
    // Without CAP_NET_ADMIN the forced size is refused; the plain one is then capped.
    if (calls.setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) < 0) {
      if (errno != EPERM) fail(errno, interface, "setsockopt(SO_RCVBUFFORCE)");
      set(SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes, "setsockopt(SO_RCVBUF)");
    }
  }

  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = index;
  if (calls.bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) < 0) {
    fail(errno, interface, "bind");
  }
  return handle;
}

void SocketCan::send(const Frame& frame) {
  if (frame.is_error()) throw std::invalid_argument("error frames cannot be sent");
  const auto payload = frame.payload();
  can_frame raw{};
  canfd_frame raw_fd{};
  const void* buffer = &raw;
  unsigned long size = sizeof raw;
  if (frame.is_fd()) {  // needs CAN_RAW_FD_FRAMES (SocketCanOptions::fd_frames)
    raw_fd.can_id = frame.socketcan_id();
    raw_fd.len = static_cast<std::uint8_t>(payload.size());
    raw_fd.flags = static_cast<std::uint8_t>(frame.socketcan_fd_flags() & (CANFD_BRS | CANFD_ESI));
    std::memcpy(raw_fd.data, payload.data(), payload.size());
    buffer = &raw_fd;
    size = sizeof raw_fd;
  } else {
    raw.can_id = frame.socketcan_id();
    raw.len = static_cast<std::uint8_t>(frame.is_remote() ? classical_dlc_to_length(frame.dlc)
                                                          : payload.size());
    if (frame.dlc > kMaxDlc && !frame.is_remote()) raw.len8_dlc = frame.dlc;
    std::memcpy(raw.data, payload.data(), payload.size());
  }
  const long written = retry_eintr([&] { return calls_->write(fd_.get(), buffer, size); });
  if (written < 0) {
    const int error = errno;
    fail(error, interface_, "write",
         error == ENOBUFS                    ? "transmit queue full"
         : error == ENETDOWN                 ? "interface down"
         : error == EINVAL && frame.is_fd()  ? "CAN FD frame on a socket or interface without CAN FD"
                                             : nullptr);
  }
  if (written != static_cast<long>(size)) fail(EIO, interface_, "write (short)");
}

std::optional<ReceivedFrame> SocketCan::receive(int timeout_ms) {
  pollfd waiter{fd_.get(), POLLIN, 0};
  const int ready = retry_eintr([&] { return calls_->poll(&waiter, 1, timeout_ms); });
  if (ready < 0) fail(errno, interface_, "poll");
  if (ready == 0) return std::nullopt;
  if ((waiter.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (waiter.revents & POLLIN) == 0) {
    fail(ENETDOWN, interface_, "poll", "the interface went away or down");
  }

  canfd_frame raw{};  // a struct can_frame fills its first CAN_MTU bytes
  iovec vector{&raw, sizeof raw};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(scm_timestamping)) + CMSG_SPACE(sizeof(std::uint32_t))];
  msghdr message{};
  message.msg_iov = &vector;
  message.msg_iovlen = 1;
  message.msg_control = control;
  message.msg_controllen = sizeof control;
  const long got = retry_eintr([&] { return calls_->recvmsg(fd_.get(), &message, 0); });
  if (got < 0) fail(errno, interface_, "recvmsg");
  if (got != static_cast<long>(CAN_MTU) && got != static_cast<long>(CANFD_MTU)) {
    fail(EPROTO, interface_, "recvmsg", "neither a CAN nor a CAN FD frame (CAN XL is not supported)");
  }

  ReceivedFrame out;
  if (got == static_cast<long>(CANFD_MTU)) {
    out.frame.frame = Frame::from_socketcan_fd(raw.can_id & ~(kSocketCanRtrFlag | kSocketCanErrFlag),
                                               raw.len > kMaxFdData ? kMaxFdData : raw.len,
                                               raw.flags, raw.data);
  } else {
    // struct can_frame's len, __pad, __res0, len8_dlc lie over canfd_frame's len, flags,
    // __res0, __res1.
    out.frame.frame = Frame::from_socketcan(raw.can_id, raw.len > 8 ? 8 : raw.len, raw.data, raw.__res1);
  }
  out.own_frame = (message.msg_flags & MSG_CONFIRM) != 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&message); c != nullptr; c = CMSG_NXTHDR(&message, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_RXQ_OVFL) {
      std::memcpy(&out.dropped_total, CMSG_DATA(c), sizeof out.dropped_total);
      continue;
    }
    if (c->cmsg_type != SO_TIMESTAMPING) continue;
    scm_timestamping stamps;
    std::memcpy(&stamps, CMSG_DATA(c), sizeof stamps);
    const auto to_ns = [](const timespec& t) {
      return static_cast<TimeNs>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
    };
    if (stamps.ts[2].tv_sec != 0 || stamps.ts[2].tv_nsec != 0) {
      out.frame.time_ns = to_ns(stamps.ts[2]);
      out.timestamp_source = TimestampSource::hardware;
    } else if (stamps.ts[0].tv_sec != 0 || stamps.ts[0].tv_nsec != 0) {
      out.frame.time_ns = to_ns(stamps.ts[0]);
      out.timestamp_source = TimestampSource::software;
    }
  }
  return out;
}

CanLinkStatus read_link_status(const std::string& interface) {
  // libsocketcan does the rtnetlink request and parsing; it reports failure as -1 and
  // leaves errno unreliable, so the context here says which attribute was missing.
  const char* name = interface.c_str();
  if (if_nametoindex(name) == 0) fail(errno, interface, "if_nametoindex", "no such interface");
  CanLinkStatus status;
  int state = 0;
  if (can_get_state(name, &state) != 0) {
    fail(ENODEV, interface, "rtnetlink IFLA_CAN_STATE", "not a CAN controller (vcan has no state)");
  }
  status.stopped = state == CAN_STATE_STOPPED || state == CAN_STATE_SLEEPING;
  switch (state) {
    case CAN_STATE_ERROR_WARNING: status.state = ControllerState::error_warning; break;
    case CAN_STATE_ERROR_PASSIVE: status.state = ControllerState::error_passive; break;
    case CAN_STATE_BUS_OFF: status.state = ControllerState::bus_off; break;
    default: status.state = ControllerState::error_active; break;
  }
  can_berr_counter counters{};
  if (can_get_berr_counter(name, &counters) == 0) {
    status.tx_error_count = counters.txerr;
    status.rx_error_count = counters.rxerr;
  }
  can_bittiming timing{};
  if (can_get_bittiming(name, &timing) == 0) {
    status.bitrate = timing.bitrate;
    status.sample_point_permille = timing.sample_point;
    status.time_quantum_ns = timing.tq;
    status.prop_seg = timing.prop_seg;
    status.phase_seg1 = timing.phase_seg1;
    status.phase_seg2 = timing.phase_seg2;
    status.sjw = timing.sjw;
    status.brp = timing.brp;
  }
  can_clock clock{};
  if (can_get_clock(name, &clock) == 0) status.clock_hz = clock.freq;
  __u32 restart_ms = 0;
  if (can_get_restart_ms(name, &restart_ms) == 0) status.restart_ms = restart_ms;
  can_device_stats stats{};
  if (can_get_device_stats(name, &stats) == 0) {
    status.bus_error = stats.bus_error;
    status.error_warning = stats.error_warning;
    status.error_passive = stats.error_passive;
    status.bus_off = stats.bus_off;
    status.arbitration_lost = stats.arbitration_lost;
    status.restarts = stats.restarts;
  }
  return status;
}

}  // namespace hil::can
