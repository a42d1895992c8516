#include "bench/io/bridge_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <time.h>

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "can/unique_fd.hpp"

namespace hil::bench {
namespace {

// A plain blocking-connect client on loopback; reads never block.
class Client {
 public:
  explicit Client(std::uint16_t port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_.get(), reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  bool connected() const { return connected_; }
  void send(const std::string& text) {
    ASSERT_EQ(::send(fd_.get(), text.data(), text.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(text.size()));
  }
  // Everything the server has sent so far (or "" and closed=true when it hung up).
  std::string drain() {
    std::string out;
    char buf[65536];
    for (;;) {
      const ssize_t n = ::recv(fd_.get(), buf, sizeof buf, MSG_DONTWAIT);
      if (n > 0) {
        out.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      // A hang-up is an orderly close or, with our flood still unread, a reset.
      if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) closed_ = true;
      return out;
    }
  }
  bool closed() const { return closed_; }

 private:
  can::UniqueFd fd_;
  bool connected_ = false;
  bool closed_ = false;
};

struct BridgeServerTest : ::testing::Test {
  std::vector<std::pair<std::string, can::Frame>> received;
  std::vector<can::TimeNs> arrivals;  // the kernel's receive stamp of each, CLOCK_REALTIME
  BridgeServer server{BridgeOptions{.address = "127.0.0.1", .port = 0, .channels = {"can0"},
                                    .max_clients = 4, .max_output_bytes = 4096},
                      [this](const std::string& ch, const can::Frame& f) {
                        received.emplace_back(ch, f);
                        arrivals.push_back(server.arrival_realtime_ns());
                      }};
  void spin(int rounds = 5) {
    for (int i = 0; i < rounds; ++i) server.poll(5);
  }
  void handshake(Client& c) {
    spin();
    ASSERT_EQ(c.drain(), "< hi >");
    c.send("< open can0 >");
    spin();
    ASSERT_EQ(c.drain(), "< ok >");
    c.send("< rawmode >");
    spin();
    ASSERT_EQ(c.drain(), "< ok >");
  }
};

TEST_F(BridgeServerTest, HandshakeThenFramesBothWays) {
  Client c(server.port());
  ASSERT_TRUE(c.connected());
  handshake(c);
  c.send("< send 123 2 de ad >");
  spin();
  ASSERT_EQ(received.size(), 1U);
  EXPECT_EQ(received[0].first, "can0");
  const std::uint8_t bytes[] = {0xDE, 0xAD};
  EXPECT_EQ(received[0].second, can::Frame::make_data(0x123, bytes));

  server.broadcast("can0", {2'500'000, can::Frame::make_data(0x456, bytes)});
  spin();
  EXPECT_EQ(c.drain(), "< frame 456 0.002500 DEAD >");
}

can::TimeNs realtime_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<can::TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Each frame carries the kernel's receive stamp: taken when the bytes reached the socket
// (on loopback, before the client's send returned), not when the bench read them later.
TEST_F(BridgeServerTest, FramesCarryTheKernelsArrivalStampNotTheReadTime) {
  Client c(server.port());
  handshake(c);
  const can::TimeNs before = realtime_now();
  c.send("< send 123 1 01 >");
  const can::TimeNs sent = realtime_now();
  const timespec pause{0, 20'000'000};
  nanosleep(&pause, nullptr);  // the bench is busy elsewhere: the frame waits in the socket
  const can::TimeNs read_after = realtime_now();
  spin();
  ASSERT_EQ(arrivals.size(), 1U);
  EXPECT_GE(arrivals[0], before);
  EXPECT_LE(arrivals[0], sent);
  EXPECT_LT(arrivals[0], read_after);  // so the bench can tell it waited
  c.send("< send 124 1 02 >");
  spin();
  ASSERT_EQ(arrivals.size(), 2U);
  EXPECT_GE(arrivals[1], read_after);
  EXPECT_EQ(server.stats().frames_unstamped, 0U);
}

TEST_F(BridgeServerTest, MalformedInputGetsAnErrorAndTheConnectionLives) {
  Client c(server.port());
  handshake(c);
  c.send("< send 123 4 de >< bogus >< open can9 >");
  spin();
  const std::string replies = c.drain();
  EXPECT_NE(replies.find("< error send: the number of data bytes differs from DLC >"), std::string::npos) << replies;
  EXPECT_NE(replies.find("< error unknown command bogus >"), std::string::npos);
  EXPECT_NE(replies.find("< error no such channel can9 >"), std::string::npos);
  EXPECT_TRUE(received.empty());
  EXPECT_EQ(server.stats().protocol_errors, 3U);
  c.send("< send 7FF 0 >");
  spin();
  EXPECT_EQ(received.size(), 1U);
}

TEST_F(BridgeServerTest, FloodingClientIsDroppedOthersKeepWorking) {
  Client good(server.port());
  handshake(good);
  Client bad(server.port());
  spin();
  bad.drain();
  bad.send("<" + std::string(10000, 'A'));
  spin();
  bad.drain();
  EXPECT_TRUE(bad.closed());
  EXPECT_EQ(server.stats().disconnected_for_flooding, 1U);
  EXPECT_EQ(server.client_count(), 1U);
  good.send("< send 001 1 01 >");
  spin();
  EXPECT_EQ(received.size(), 1U);
}

TEST_F(BridgeServerTest, SlowReaderLosesFramesNotMemory) {
  Client slow(server.port());
  handshake(slow);
  // The client never reads: once the kernel's socket buffers fill, the server keeps at
  // most max_output_bytes (4096) for it and counts the rest as dropped.
  const std::uint8_t bytes[8] = {};
  for (int i = 0; i < 200000; ++i) {
    server.broadcast("can0", {i, can::Frame::make_data(0x100, bytes)});
    if (i % 1000 == 0) server.poll(0);
  }
  EXPECT_GT(server.stats().frames_dropped, 0U);
  EXPECT_EQ(server.stats().frames_out + server.stats().frames_dropped, 200000U);
}

// A client that asks (`< echo >`) and never reads the answers: once its unread replies
// pass max_output_bytes it is dropped, the reason is an event, and the server's memory
// stays bounded; a good client is served throughout.
TEST(BridgeServerHostile, ClientThatNeverReadsIsDroppedWithTheReason) {
  std::vector<std::string> events;
  std::vector<can::Frame> received;
  BridgeServer server{BridgeOptions{.address = "127.0.0.1", .port = 0, .channels = {"can0"}, .max_clients = 4,
                                    .max_output_bytes = 4096},
                      [&](const std::string&, const can::Frame& f) { received.push_back(f); }};
  server.on_event([&](const std::string& e) { events.push_back(e); });
  Client good(server.port());
  can::UniqueFd mute(::socket(AF_INET, SOCK_STREAM, 0));
  const int small = 4096;
  ASSERT_EQ(::setsockopt(mute.get(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small), 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(server.port());
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(mute.get(), reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  std::string echoes;
  for (int i = 0; i < 8192; ++i) echoes += "< echo >";
  std::uint64_t sent = 0;
  bool dropped = false;
  for (int round = 0; round < 20000 && !dropped; ++round) {  // at most 1.3 GB: never reached
    const ssize_t n = ::send(mute.get(), echoes.data(), echoes.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n > 0) sent += static_cast<std::uint64_t>(n);
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) dropped = true;  // reset by the server
    server.poll(0);
    dropped = dropped || server.stats().disconnected_for_backlog > 0;
  }
  ASSERT_TRUE(dropped) << sent << " bytes of echo requests sent";
  EXPECT_EQ(server.stats().disconnected_for_backlog, 1U);
  ASSERT_EQ(events.size(), 1U);
  EXPECT_NE(events[0].find("client 2 disconnected"), std::string::npos) << events[0];
  EXPECT_NE(events[0].find("above the limit of 4096 bytes (it sends but does not read)"), std::string::npos) << events[0];
  for (int i = 0; i < 5; ++i) server.poll(5);
  EXPECT_EQ(server.client_count(), 1U);
  // The good client still does its handshake and sends.
  EXPECT_EQ(good.drain(), "< hi >");
  good.send("< open can0 >");
  for (int i = 0; i < 5; ++i) server.poll(5);
  EXPECT_EQ(good.drain(), "< ok >");
  good.send("< rawmode >< send 001 1 01 >");
  for (int i = 0; i < 5; ++i) server.poll(5);
  EXPECT_EQ(received.size(), 1U);
}

// A client that reads its replies is never dropped, however many it asks for.
TEST(BridgeServerHostile, ClientThatReadsItsRepliesStays) {
  BridgeServer server{BridgeOptions{.address = "127.0.0.1", .port = 0, .channels = {"can0"}, .max_clients = 4,
                                    .max_output_bytes = 4096},
                      [](const std::string&, const can::Frame&) {}};
  Client c(server.port());
  std::string echoes;
  for (int i = 0; i < 256; ++i) echoes += "< echo >";
  std::size_t replies = 0;
  for (int round = 0; round < 200; ++round) {
    c.send(echoes);
    for (int i = 0; i < 3; ++i) server.poll(1);
    replies += c.drain().size();
  }
  for (int i = 0; i < 5; ++i) server.poll(5);
  replies += c.drain().size();
  EXPECT_EQ(server.stats().disconnected_for_backlog, 0U);
  EXPECT_FALSE(c.closed());
  EXPECT_EQ(replies, std::string("< hi >").size() + 200U * echoes.size());
}

TEST_F(BridgeServerTest, ClientsBeyondTheLimitAreRefused) {
  std::vector<std::unique_ptr<Client>> clients;
  for (int i = 0; i < 6; ++i) clients.push_back(std::make_unique<Client>(server.port()));
  spin(10);
  EXPECT_EQ(server.client_count(), 4U);
  EXPECT_EQ(server.stats().rejected, 2U);
}

}  // namespace
}  // namespace hil::bench

namespace hil::bench {
namespace {

long resident_kib() {
  // /proc/self/statm: size resident ... in pages.
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  long size = 0, resident = 0;
  if (f == nullptr || std::fscanf(f, "%ld %ld", &size, &resident) != 2) resident = -1;
  if (f != nullptr) std::fclose(f);
  return resident * (::sysconf(_SC_PAGESIZE) / 1024);
}

TEST(BridgeServerHostile, ThousandConnectionsAndGarbageLeaveAGoodClientServed) {
  rlimit files{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &files), 0);
  if (files.rlim_cur < 2200 && files.rlim_max >= 2200) {
    files.rlim_cur = 2200;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &files), 0);
  }
  ASSERT_GE(files.rlim_cur, 2200U) << "needs 2 descriptors per connection in this process";

  std::vector<can::Frame> received;
  BridgeServer server(BridgeOptions{.address = "127.0.0.1", .port = 0, .channels = {"can0"},
                                    .max_clients = 1500, .max_output_bytes = 8192},
                      [&](const std::string&, const can::Frame& f) { received.push_back(f); });
  auto spin = [&](int rounds) {
    for (int i = 0; i < rounds; ++i) server.poll(1);
  };
  Client good(server.port());
  spin(5);
  ASSERT_EQ(good.drain(), "< hi >");
  good.send("< open can0 >< rawmode >");
  spin(5);
  good.drain();

  const long before_kib = resident_kib();
  std::mt19937_64 rng(20261213);  // the test's one generator
  for (int round = 0; round < 3; ++round) {
    std::vector<std::unique_ptr<Client>> crowd;
    for (int i = 0; i < 1000; ++i) {
      crowd.push_back(std::make_unique<Client>(server.port()));
      if (i % 50 == 0) spin(1);
    }
    spin(20);
    EXPECT_EQ(server.client_count(), 1001U) << "round " << round;
    // A third send binary garbage, a third half-open elements, a third nothing at all.
    std::string garbage(512, '\0');
    for (std::size_t i = 0; i < crowd.size(); ++i) {
      if (i % 3 == 0) {
        for (char& c : garbage) c = static_cast<char>(rng());
        crowd[i]->send(garbage);
      } else if (i % 3 == 1) {
        crowd[i]->send("< send 123 8 00 11");
      }
    }
    spin(20);
    // The well-behaved client is still served both ways, in the middle of it.
    const std::size_t before = received.size();
    good.send("< send 0A1 1 5a >");
    server.broadcast("can0", {1'000'000, can::Frame::make_data(0x0A2, std::array<std::uint8_t, 1>{0xA5})});
    spin(20);
    ASSERT_EQ(received.size(), before + 1);
    EXPECT_EQ(received.back(), can::Frame::make_data(0x0A1, std::array<std::uint8_t, 1>{0x5A}));
    EXPECT_NE(good.drain().find("< frame 0A2 0.001000 A5 >"), std::string::npos);
    crowd.clear();
    spin(50);
    EXPECT_EQ(server.client_count(), 1U) << "round " << round;
  }
  // Three rounds of a thousand clients cost no lasting memory: what a client holds is
  // bounded and freed with it (allowance for allocator slack, not per-client growth).
  // AddressSanitizer keeps freed memory in quarantine, so there the leak checker judges.
#if !defined(__SANITIZE_ADDRESS__)
  EXPECT_LT(resident_kib() - before_kib, 4096) << "before " << before_kib << " KiB";
#else
  (void)before_kib;
#endif
}

}  // namespace
}  // namespace hil::bench
