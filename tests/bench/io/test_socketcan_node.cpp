#include "bench/io/socketcan_node.hpp"

#include <linux/can.h>
#include <linux/errqueue.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <map>
#include <vector>

// The gateway between a real node's interface and the virtual bus, driven through
// can::SocketCan's system-call seam: which frames go where, our own frames told from the
// node's, and writes that meet a full interface queue. The kernel stack itself is
// exercised by the QEMU test (tests/qemu/guest_bench.sh).

namespace hil::bench {
namespace {

struct Incoming {
  can_frame frame{};
  bool own = false;  // MSG_CONFIRM: the TX confirmation of one of our writes
};

struct FakeKernel {
  std::map<std::string, int> fd_of;  // interface -> fd
  int next_fd = 40;
  std::string binding;               // the interface SIOCGIFINDEX was last asked for
  std::map<int, std::deque<Incoming>> incoming;
  std::map<int, std::vector<can_frame>> written;
  int full_writes = 0;               // the next N writes fail with ENOBUFS
  int write_errno = 0;               // every write fails with this (0: none)
};
FakeKernel* kernel = nullptr;

can::SocketCanSyscalls fake_calls() {
  can::SocketCanSyscalls c = can::SocketCanSyscalls::system();
  c.socket = [](int, int, int) { return kernel->next_fd++; };
  c.ioctl = [](int fd, unsigned long request, ifreq* r) {
    if (request == SIOCGIFINDEX) {
      kernel->fd_of[r->ifr_name] = fd;
      r->ifr_ifindex = 3;
      return 0;
    }
    r->ifr_flags = IFF_UP;
    return 0;
  };
  c.bind = [](int, const sockaddr*, socklen_t) { return 0; };
  c.setsockopt = [](int, int, int, const void*, socklen_t) { return 0; };
  c.write = [](int fd, const void* buffer, unsigned long size) -> long {
    if (kernel->write_errno != 0) {
      errno = kernel->write_errno;
      return -1;
    }
    if (kernel->full_writes > 0) {
      --kernel->full_writes;
      errno = ENOBUFS;
      return -1;
    }
    can_frame f{};
    std::memcpy(&f, buffer, sizeof f);
    kernel->written[fd].push_back(f);
    return static_cast<long>(size);
  };
  c.poll = [](pollfd* fds, unsigned long, int) {
    const bool ready = !kernel->incoming[fds[0].fd].empty();
    fds[0].revents = ready ? POLLIN : 0;
    return ready ? 1 : 0;
  };
  c.recvmsg = [](int fd, msghdr* m, int) -> long {
    auto& q = kernel->incoming[fd];
    const Incoming in = q.front();
    q.pop_front();
    std::memcpy(m->msg_iov[0].iov_base, &in.frame, sizeof(can_frame));
    cmsghdr* header = CMSG_FIRSTHDR(m);
    header->cmsg_level = SOL_SOCKET;
    header->cmsg_type = SO_TIMESTAMPING;
    header->cmsg_len = CMSG_LEN(sizeof(scm_timestamping));
    scm_timestamping stamps{};
    stamps.ts[0] = {1, 500};  // a software stamp only
    std::memcpy(CMSG_DATA(header), &stamps, sizeof stamps);
    m->msg_controllen = CMSG_SPACE(sizeof(scm_timestamping));
    m->msg_flags = in.own ? MSG_CONFIRM : 0;
    return static_cast<long>(sizeof(can_frame));
  };
  c.close = [](int) { return 0; };
  return c;
}

can_frame raw(canid_t id, std::initializer_list<std::uint8_t> data) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<std::uint8_t>(data.size());
  std::copy(data.begin(), data.end(), f.data);
  return f;
}

class SocketCanNodeTest : public ::testing::Test {
 protected:
  void SetUp() override { kernel = &k; }
  void TearDown() override { kernel = nullptr; }

  SocketCanNode make(ExternalInterface spec) {
    SocketCanNode::Hooks hooks;
    hooks.to_virtual_bus = [this](int n, const can::Frame& f) {
      to_bus.push_back(f);
      from.push_back(n);
    };
    hooks.motor_voltage = [this](int n, double v) {
      volts.push_back(v);
      volt_nodes.push_back(n);
    };
    return SocketCanNode(2, std::move(spec), std::move(hooks), calls);
  }

  // Nodes 2 and 3 on can0, their plant I/O both on vcan0; whose a frame is: 0x0n2/0x0n3 by
  // the low nibble (a stand-in for the catalogue's senders, bench/campaign/senders.hpp).
  SocketCanNode make_two() {
    SocketCanNode::Hooks hooks;
    hooks.to_virtual_bus = [this](int n, const can::Frame& f) {
      to_bus.push_back(f);
      from.push_back(n);
    };
    hooks.motor_voltage = [this](int n, double v) {
      volts.push_back(v);
      volt_nodes.push_back(n);
    };
    hooks.sender = [](const can::Frame& f) {
      const int n = static_cast<int>(f.id & 0xF);
      return n == 2 || n == 3 ? n : 0;
    };
    return SocketCanNode({{2, {"can0", "vcan0", 0, "", ""}}, {3, {"can0", "vcan0", 0, "", ""}}}, std::move(hooks), calls);
  }

  FakeKernel k;
  can::SocketCanSyscalls calls = fake_calls();
  std::vector<can::Frame> to_bus;
  std::vector<double> volts;
  std::vector<int> from, volt_nodes;
};

TEST_F(SocketCanNodeTest, NodeFramesGoToTheVirtualBusAndItsMotorVoltageToThePlant) {
  SocketCanNode node = make({"can0", "vcan0", 0, "", ""});
  const int bus = k.fd_of.at("can0"), io = k.fd_of.at("vcan0");
  ASSERT_NE(bus, io);
  EXPECT_EQ(node.spec().io_period_ns, 1'000'000);  // an I/O interface of its own: 1 ms
  k.incoming[bus].push_back({raw(0x062, {1, 2, 3}), false});      // the node's WHEEL2_STATUS
  k.incoming[bus].push_back({raw(0x041, {9}), true});             // our own write coming back
  k.incoming[bus].push_back({raw(CAN_ERR_FLAG | CAN_ERR_BUSERROR, {0, 0, 0, 0, 0, 0, 0, 0}), false});
  k.incoming[io].push_back({raw(0x512, {0xB8, 0x0B}), false});    // HIL_MOTOR_2: 3.000 V
  k.incoming[io].push_back({raw(0x513, {0x10, 0x27}), false});    // another node's: not ours
  node.poll(0);
  ASSERT_EQ(to_bus.size(), 1U);
  EXPECT_EQ(to_bus[0].id, 0x062U);
  EXPECT_EQ(to_bus[0].dlc, 3);
  ASSERT_EQ(volts.size(), 1U);
  EXPECT_DOUBLE_EQ(volts[0], 3.0);
  EXPECT_EQ(node.stats().from_node, 1U);
  EXPECT_EQ(node.stats().io_in, 1U);
  EXPECT_EQ(node.stats().error_frames, 1U);
  EXPECT_EQ(node.stats().stamps, can::TimestampSource::software);

  // The vehicle's traffic goes to the bus interface, the encoder to the I/O interface.
  node.forward(can::Frame::make_data(0x020, std::array<std::uint8_t, 2>{7, 8}));
  node.send_io(can::Frame::make_data(0x502, std::array<std::uint8_t, 8>{1, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(k.written[bus].size(), 1U);
  EXPECT_EQ(k.written[bus][0].can_id, 0x020U);
  ASSERT_EQ(k.written[io].size(), 1U);
  EXPECT_EQ(k.written[io][0].can_id, 0x502U);
}

TEST_F(SocketCanNodeTest, IoSharingTheBusIsSeparatedByIdentifier) {
  SocketCanNode node = make({"can0", "can0", 0, "", ""});
  EXPECT_TRUE(node.io_shares_bus());
  EXPECT_EQ(node.spec().io_period_ns, 10'000'000);  // on the bus itself: 10 ms
  const int bus = k.fd_of.at("can0");
  k.incoming[bus].push_back({raw(0x512, {0x18, 0xFC}), false});  // HIL_MOTOR_2: -1.000 V
  k.incoming[bus].push_back({raw(0x503, {0, 0, 0, 0, 0, 0, 0, 0}), false});  // another bench's encoder
  k.incoming[bus].push_back({raw(0x102, {2}), false});  // the node's heartbeat
  node.poll(0);
  ASSERT_EQ(volts.size(), 1U);
  EXPECT_DOUBLE_EQ(volts[0], -1.0);
  ASSERT_EQ(to_bus.size(), 1U);
  EXPECT_EQ(to_bus[0].id, 0x102U);
  node.send_io(can::Frame::make_data(0x502, std::array<std::uint8_t, 8>{}));
  ASSERT_EQ(k.written[bus].size(), 1U);
  EXPECT_EQ(k.written[bus][0].can_id, 0x502U);
}

TEST_F(SocketCanNodeTest, AFullInterfaceQueueDelaysWritesInOrderAndDropsBeyondItsLimit) {
  SocketCanNode node = make({"can0", "", 0, "", ""});
  const int bus = k.fd_of.at("can0");
  k.full_writes = 1;  // the first write meets ENOBUFS; later ones would pass
  for (std::uint32_t id = 0x10; id < 0x13; ++id) node.forward(can::Frame::make_data(id, std::array<std::uint8_t, 0>{}));
  EXPECT_TRUE(k.written[bus].empty());  // the later ones wait behind the first: order kept
  EXPECT_EQ(node.stats().queued_max, 3U);
  node.poll(0);
  ASSERT_EQ(k.written[bus].size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(k.written[bus][i].can_id, 0x10U + i);

  k.full_writes = 1'000'000;  // the interface stays full
  for (std::size_t i = 0; i < SocketCanNode::kQueueLimit + 5; ++i) {
    node.forward(can::Frame::make_data(0x100, std::array<std::uint8_t, 0>{}));
  }
  node.poll(0);
  EXPECT_EQ(node.stats().dropped, 5U);
  EXPECT_EQ(node.stats().queued_max, SocketCanNode::kQueueLimit);
}

TEST_F(SocketCanNodeTest, AFailedInterfaceThrowsWithItsNameAndErrno) {
  SocketCanNode node = make({"can0", "", 0, "", ""});
  k.write_errno = ENETDOWN;
  try {
    node.forward(can::Frame::make_data(0x20, std::array<std::uint8_t, 0>{}));
    FAIL() << "no error";
  } catch (const can::SocketCanError& e) {
    EXPECT_EQ(e.code().value(), ENETDOWN);
    EXPECT_NE(std::string(e.what()).find("can0"), std::string::npos) << e.what();
  }
}

TEST_F(SocketCanNodeTest, OneRealNodeTakesEveryFrameAndCountsThoseNotItsOwn) {
  SocketCanNode::Hooks hooks;
  hooks.to_virtual_bus = [this](int n, const can::Frame& f) {
    to_bus.push_back(f);
    from.push_back(n);
  };
  hooks.sender = [](const can::Frame& f) { return f.id == 0x062 ? 2 : 0; };
  SocketCanNode node(2, {"can0", "", 0, "", ""}, std::move(hooks), calls);
  const int bus = k.fd_of.at("can0");
  k.incoming[bus].push_back({raw(0x062, {1}), false});
  k.incoming[bus].push_back({raw(0x3AB, {2}), false});  // not in its messages: still its own
  node.poll(0);
  ASSERT_EQ(from, (std::vector<int>{2, 2}));
  EXPECT_EQ(node.stats().from_node, 2U);
  EXPECT_EQ(node.stats().unmatched, 1U);
}

TEST_F(SocketCanNodeTest, TwoRealNodesOnOneInterfaceEachGetTheirFramesAndTheirPlantIo) {
  SocketCanNode gw = make_two();
  ASSERT_EQ(k.fd_of.size(), 2U);  // can0 and vcan0, each opened once
  const int bus = k.fd_of.at("can0"), io = k.fd_of.at("vcan0");
  EXPECT_EQ(gw.spec(2).io_period_ns, 1'000'000);
  EXPECT_EQ(gw.spec(3).io_period_ns, 1'000'000);
  EXPECT_THROW(gw.spec(4), std::out_of_range);
  k.incoming[bus].push_back({raw(0x062, {1}), false});  // node 2's
  k.incoming[bus].push_back({raw(0x103, {2}), false});  // node 3's
  k.incoming[bus].push_back({raw(0x061, {3}), false});  // no real node's: counted, not sent
  k.incoming[bus].push_back({raw(0x513, {0xE8, 0x03}), false});  // I/O on the bus: not ours here
  k.incoming[io].push_back({raw(0x512, {0xB8, 0x0B}), false});   // HIL_MOTOR_2: 3 V
  k.incoming[io].push_back({raw(0x513, {0xD0, 0x07}), false});   // HIL_MOTOR_3: 2 V
  k.incoming[io].push_back({raw(0x514, {0xD0, 0x07}), false});   // node 4 is not here
  gw.poll(0);
  ASSERT_EQ(to_bus.size(), 2U);
  EXPECT_EQ(to_bus[0].id, 0x062U);
  EXPECT_EQ(to_bus[1].id, 0x103U);
  EXPECT_EQ(from, (std::vector<int>{2, 3}));
  EXPECT_EQ(volt_nodes, (std::vector<int>{2, 3}));
  EXPECT_EQ(volts, (std::vector<double>{3.0, 2.0}));
  EXPECT_EQ(gw.stats().unmatched, 1U);
  EXPECT_EQ(gw.stats().from_each[2], 1U);
  EXPECT_EQ(gw.stats().from_each[3], 1U);
  EXPECT_EQ(gw.stats().io_in_each[3], 1U);

  // The virtual bus's frames go out, except what the real nodes here sent themselves
  // (node 3's frame reaches node 2's controller on the virtual bus).
  gw.forward(can::Frame::make_data(0x020, std::array<std::uint8_t, 1>{0x11}));
  gw.forward(can::Frame::make_data(0x103, std::array<std::uint8_t, 1>{2}));
  ASSERT_EQ(k.written[bus].size(), 1U);
  EXPECT_EQ(k.written[bus][0].can_id, 0x020U);
  EXPECT_EQ(gw.stats().to_node, 1U);
  // Each wheel's encoder on its I/O interface.
  gw.send_io(3, can::Frame::make_data(0x503, std::array<std::uint8_t, 8>{}));
  gw.send_io(2, can::Frame::make_data(0x502, std::array<std::uint8_t, 8>{}));
  ASSERT_EQ(k.written[io].size(), 2U);
  EXPECT_EQ(k.written[io][0].can_id, 0x503U);
  EXPECT_EQ(gw.stats().io_out_each[3], 1U);
}

}  // namespace
}  // namespace hil::bench
