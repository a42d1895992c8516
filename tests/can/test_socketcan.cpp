#include "can/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <linux/errqueue.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <utility>
#include <vector>

#include <cerrno>
#include <cstring>
#include <string>

// The kernel here may or may not have CAN; these tests drive SocketCan through its
// system-call seam so that every error path and the message parsing are checked anyway.
// The real kernel stack is exercised by the QEMU test (tests/qemu).

namespace hil::can {
namespace {

struct Fake {
  int socket_errno = 0;
  int index_errno = 0;
  bool up = true;
  int bind_errno = 0;
  int write_errno = 0;
  int closes = 0;
  int interrupted_writes = 0;  // how many writes fail with EINTR before succeeding
  can_frame written{};
  canfd_frame written_fd{};
  unsigned long written_size = 0;
  std::vector<int> raw_options;  // SOL_CAN_RAW options set, in order
  // What the next recvmsg returns: `incoming`, or `incoming_fd` (CANFD_MTU) if fd_next.
  can_frame incoming{};
  canfd_frame incoming_fd{};
  bool fd_next = false;
  bool incoming_confirm = false;
  timespec software_stamp{};
  timespec hardware_stamp{};
  std::optional<std::uint32_t> drops;  // SO_RXQ_OVFL's count on the next frame, if any
  int rcvbufforce_errno = 0;            // SO_RCVBUFFORCE refused with this errno
  std::vector<std::pair<int, int>> socket_options;  // SOL_SOCKET (option, int value) set
};
Fake* fake = nullptr;

SocketCanSyscalls fake_calls() {
  SocketCanSyscalls c = SocketCanSyscalls::system();
  c.socket = [](int, int, int) {
    if (fake->socket_errno != 0) {
      errno = fake->socket_errno;
      return -1;
    }
    return 42;
  };
  c.ioctl = [](int, unsigned long request, ifreq* r) {
    if (request == SIOCGIFINDEX) {
      if (fake->index_errno != 0) {
        errno = fake->index_errno;
        return -1;
      }
      r->ifr_ifindex = 7;
      return 0;
    }
    r->ifr_flags = static_cast<short>(fake->up ? IFF_UP : 0);
    return 0;
  };
  c.bind = [](int, const sockaddr*, socklen_t) {
    if (fake->bind_errno != 0) {
      errno = fake->bind_errno;
      return -1;
    }
    return 0;
  };
  c.setsockopt = [](int, int level, int name, const void* value, socklen_t) {
    if (level == SOL_CAN_RAW) fake->raw_options.push_back(name);
    if (level == SOL_SOCKET && name == SO_RCVBUFFORCE && fake->rcvbufforce_errno != 0) {
      errno = fake->rcvbufforce_errno;
      return -1;
    }
    if (level == SOL_SOCKET) {
      int v = 0;
      if (name != SO_TIMESTAMPING) std::memcpy(&v, value, sizeof v);
      fake->socket_options.emplace_back(name, v);
    }
    return 0;
  };
  c.write = [](int, const void* buffer, unsigned long size) -> long {
    if (fake->interrupted_writes > 0) {
      --fake->interrupted_writes;
      errno = EINTR;
      return -1;
    }
    if (fake->write_errno != 0) {
      errno = fake->write_errno;
      return -1;
    }
    std::memcpy(&fake->written, buffer, sizeof(can_frame));
    std::memcpy(&fake->written_fd, buffer, std::min<unsigned long>(size, sizeof(canfd_frame)));
    fake->written_size = size;
    return static_cast<long>(size);
  };
  c.poll = [](pollfd* fds, unsigned long, int) {
    fds[0].revents = POLLIN;
    return 1;
  };
  c.recvmsg = [](int, msghdr* m, int) -> long {
    const bool fd = fake->fd_next;
    if (fd) {
      std::memcpy(m->msg_iov[0].iov_base, &fake->incoming_fd, sizeof(canfd_frame));
    } else {
      std::memcpy(m->msg_iov[0].iov_base, &fake->incoming, sizeof(can_frame));
    }
    cmsghdr* header = CMSG_FIRSTHDR(m);
    header->cmsg_level = SOL_SOCKET;
    header->cmsg_type = SO_TIMESTAMPING;
    header->cmsg_len = CMSG_LEN(sizeof(scm_timestamping));
    scm_timestamping stamps{};
    stamps.ts[0] = fake->software_stamp;
    stamps.ts[2] = fake->hardware_stamp;
    std::memcpy(CMSG_DATA(header), &stamps, sizeof stamps);
    std::size_t used = CMSG_SPACE(sizeof(scm_timestamping));
    if (fake->drops) {
      cmsghdr* count = CMSG_NXTHDR(m, header);  // while msg_controllen is the whole buffer
      count->cmsg_level = SOL_SOCKET;
      count->cmsg_type = SO_RXQ_OVFL;
      count->cmsg_len = CMSG_LEN(sizeof(std::uint32_t));
      std::memcpy(CMSG_DATA(count), &*fake->drops, sizeof(std::uint32_t));
      used += CMSG_SPACE(sizeof(std::uint32_t));
    }
    m->msg_controllen = used;
    m->msg_flags = fake->incoming_confirm ? MSG_CONFIRM : 0;
    return static_cast<long>(fd ? CANFD_MTU : CAN_MTU);
  };
  c.close = [](int) {
    ++fake->closes;
    return 0;
  };
  return c;
}

class SocketCanTest : public ::testing::Test {
 protected:
  void SetUp() override { fake = &state; }
  void TearDown() override { fake = nullptr; }
  Fake state;
  SocketCanSyscalls calls = fake_calls();
};

std::string open_error(const SocketCanSyscalls& calls, int* code = nullptr) {
  try {
    SocketCan::open("can0", {}, calls);
  } catch (const SocketCanError& e) {
    if (code != nullptr) *code = e.code().value();
    return e.what();
  }
  return "";
}

TEST_F(SocketCanTest, KernelWithoutCanIsNamedAsSuch) {
  state.socket_errno = EAFNOSUPPORT;
  int code = 0;
  const std::string what = open_error(calls, &code);
  EXPECT_EQ(code, EAFNOSUPPORT);
  EXPECT_NE(what.find("can0"), std::string::npos) << what;
  EXPECT_NE(what.find("no CAN support"), std::string::npos) << what;
  EXPECT_EQ(state.closes, 0);  // nothing was opened
}

TEST_F(SocketCanTest, MissingInterfaceClosesTheSocket) {
  state.index_errno = ENODEV;
  const std::string what = open_error(calls);
  EXPECT_NE(what.find("no such interface"), std::string::npos) << what;
  EXPECT_EQ(state.closes, 1);
}

TEST_F(SocketCanTest, InterfaceDownIsReportedWithTheFix) {
  state.up = false;
  int code = 0;
  const std::string what = open_error(calls, &code);
  EXPECT_EQ(code, ENETDOWN);
  EXPECT_NE(what.find("down"), std::string::npos) << what;
  EXPECT_EQ(state.closes, 1);
}

TEST_F(SocketCanTest, BindFailureDoesNotLeakTheDescriptor) {
  state.bind_errno = EADDRNOTAVAIL;
  int code = 0;
  open_error(calls, &code);
  EXPECT_EQ(code, EADDRNOTAVAIL);
  EXPECT_EQ(state.closes, 1);
}

TEST_F(SocketCanTest, MovedHandleClosesOnce) {
  {
    SocketCan a = SocketCan::open("can0", {}, calls);
    SocketCan b = std::move(a);
    EXPECT_EQ(b.fd(), 42);
    EXPECT_EQ(a.fd(), -1);  // NOLINT(bugprone-use-after-move): checking the moved-from state
  }
  EXPECT_EQ(state.closes, 1);
}

TEST_F(SocketCanTest, SendWritesTheKernelFrameAndRetriesInterruptedWrites) {
  SocketCan s = SocketCan::open("can0", {}, calls);
  state.interrupted_writes = 2;
  const std::uint8_t bytes[] = {0xDE, 0xAD};
  s.send(Frame::make_data(0x12345678, bytes, true));
  EXPECT_EQ(state.written.can_id, 0x12345678U | CAN_EFF_FLAG);
  EXPECT_EQ(state.written.len, 2);
  EXPECT_EQ(state.written.data[1], 0xAD);

  state.write_errno = ENOBUFS;
  try {
    s.send(Frame::make_remote(0x123, 4));
    FAIL() << "send should have thrown";
  } catch (const SocketCanError& e) {
    EXPECT_EQ(e.code().value(), ENOBUFS);
    EXPECT_NE(std::string(e.what()).find("transmit queue full"), std::string::npos);
  }
}

TEST_F(SocketCanTest, ReceivePrefersHardwareStampsAndFlagsOwnFrames) {
  SocketCan s = SocketCan::open("can0", {}, calls);
  state.incoming.can_id = 0x123;
  state.incoming.len = 1;
  state.incoming.data[0] = 0x5A;
  state.software_stamp = {1436509052, 249713000};
  state.incoming_confirm = true;
  auto got = s.receive(0);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->timestamp_source, TimestampSource::software);
  EXPECT_EQ(got->frame.time_ns, 1436509052249713000);
  EXPECT_TRUE(got->own_frame);
  EXPECT_EQ(got->frame.frame, Frame::make_data(0x123, std::array<std::uint8_t, 1>{0x5A}));

  state.hardware_stamp = {1436509052, 249713500};
  state.incoming_confirm = false;
  state.incoming.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  state.incoming.len = 8;
  got = s.receive(0);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->timestamp_source, TimestampSource::hardware);
  EXPECT_EQ(got->frame.time_ns, 1436509052249713500);
  EXPECT_FALSE(got->own_frame);
  EXPECT_TRUE(got->frame.frame.is_error());
  EXPECT_EQ(got->frame.frame.id, static_cast<std::uint32_t>(CAN_ERR_BUSOFF));
}

TEST_F(SocketCanTest, FramesCarryTheKernelsDropCount) {
  SocketCan s = SocketCan::open("can0", {}, calls);
  EXPECT_NE(std::find(state.socket_options.begin(), state.socket_options.end(), std::pair{SO_RXQ_OVFL, 1}),
            state.socket_options.end());
  state.incoming.can_id = 0x123;
  auto got = s.receive(0);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->dropped_total, 0u);  // no count sent: nothing dropped yet
  state.drops = 21;
  got = s.receive(0);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->dropped_total, 21u);
  EXPECT_EQ(got->frame.frame.id, 0x123u);  // the timestamp and the frame still read beside it
  EXPECT_EQ(got->timestamp_source, TimestampSource::none);
}

TEST_F(SocketCanTest, ReceiveBufferIsForcedWherePermittedElseAskedFor) {
  SocketCanOptions options;
  options.receive_buffer_bytes = 4 << 20;
  { SocketCan forced = SocketCan::open("can0", options, calls); }
  EXPECT_NE(std::find(state.socket_options.begin(), state.socket_options.end(), std::pair{SO_RCVBUFFORCE, 4 << 20}),
            state.socket_options.end());
  EXPECT_EQ(std::count_if(state.socket_options.begin(), state.socket_options.end(),
                          [](const auto& o) { return o.first == SO_RCVBUF; }), 0);
  state.socket_options.clear();
  state.rcvbufforce_errno = EPERM;  // no CAP_NET_ADMIN: the plain request, capped by rmem_max
  { SocketCan asked = SocketCan::open("can0", options, calls); }
  EXPECT_NE(std::find(state.socket_options.begin(), state.socket_options.end(), std::pair{SO_RCVBUF, 4 << 20}),
            state.socket_options.end());
  state.rcvbufforce_errno = ENOMEM;  // any other refusal is an error, named
  try {
    SocketCan::open("can0", options, calls);
    FAIL() << "SO_RCVBUFFORCE failing with ENOMEM was accepted";
  } catch (const SocketCanError& e) {
    EXPECT_EQ(e.code().value(), ENOMEM);
    EXPECT_NE(std::string(e.what()).find("SO_RCVBUFFORCE"), std::string::npos);
  }
}

TEST_F(SocketCanTest, CanFdFramesNeedTheOptionAndComeAsCanfdFrames) {
  {
    SocketCan classical = SocketCan::open("can0", {}, calls);
    EXPECT_EQ(std::count(state.raw_options.begin(), state.raw_options.end(), CAN_RAW_FD_FRAMES), 0);
  }
  SocketCanOptions options;
  options.fd_frames = true;
  SocketCan s = SocketCan::open("can0", options, calls);
  EXPECT_EQ(std::count(state.raw_options.begin(), state.raw_options.end(), CAN_RAW_FD_FRAMES), 1);
  // A 72-byte record is a CAN FD frame with its flags.
  state.fd_next = true;
  state.incoming_fd.can_id = CAN_EFF_FLAG | 0x1ABCDE12;
  state.incoming_fd.len = 12;
  state.incoming_fd.flags = CANFD_BRS | CANFD_ESI;
  state.incoming_fd.data[11] = 0x77;
  auto got = s.receive(0);
  ASSERT_TRUE(got.has_value());
  std::array<std::uint8_t, 12> twelve{};
  twelve[11] = 0x77;
  EXPECT_EQ(got->frame.frame, Frame::make_fd(0x1ABCDE12, twelve, true, true, true));
  // Classical frames still come as 16 bytes, len8_dlc included.
  state.fd_next = false;
  state.incoming.can_id = 0x123;
  state.incoming.len = 8;
  state.incoming.len8_dlc = 15;
  got = s.receive(0);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->frame.frame, Frame::make_data_dlc(0x123, 15, std::array<std::uint8_t, 8>{}));
  // Sending: struct canfd_frame, CANFD_MTU bytes, BRS in the flags.
  s.send(Frame::make_fd(0x321, twelve, false, true));
  EXPECT_EQ(state.written_size, static_cast<unsigned long>(CANFD_MTU));
  EXPECT_EQ(state.written_fd.can_id, 0x321U);
  EXPECT_EQ(state.written_fd.len, 12);
  EXPECT_EQ(state.written_fd.flags, CANFD_BRS);
  EXPECT_EQ(state.written_fd.data[11], 0x77);
  s.send(Frame::make_data(0x321, std::array<std::uint8_t, 1>{1}));
  EXPECT_EQ(state.written_size, static_cast<unsigned long>(CAN_MTU));
}

TEST(SocketCanLink, MissingInterfaceIsAClearError) {
  try {
    read_link_status("nosuchcan7");
    FAIL() << "expected an error";
  } catch (const SocketCanError& e) {
    EXPECT_NE(std::string(e.what()).find("nosuchcan7"), std::string::npos);
  }
}

}  // namespace
}  // namespace hil::can
