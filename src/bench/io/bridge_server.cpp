#include "bench/io/bridge_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <system_error>

#include <fmt/format.h>

#include "bench/io/socketcand_protocol.hpp"

namespace hil::bench {
namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}

void set_nonblocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) fail("fcntl(O_NONBLOCK)");
}

}  // namespace

BridgeServer::BridgeServer(BridgeOptions options, SendHandler on_send)
    : options_(std::move(options)), on_send_(std::move(on_send)) {
  const std::string where = fmt::format("bridge {}:{}", options_.address, options_.port);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(options_.port);
  if (::inet_pton(AF_INET, options_.address.c_str(), &address.sin_addr) != 1) {
    throw std::system_error(EINVAL, std::generic_category(),
                            where + ": not an IPv4 address");
  }
  listener_.reset(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!listener_.valid()) fail(where + ": socket");
  const int on = 1;
  if (::setsockopt(listener_.get(), SOL_SOCKET, SO_REUSEADDR, &on, sizeof on) < 0) {
    fail(where + ": setsockopt(SO_REUSEADDR)");
  }
  if (::bind(listener_.get(), reinterpret_cast<const sockaddr*>(&address), sizeof address) < 0) {
    fail(where + ": bind");
  }
  if (::listen(listener_.get(), 128) < 0) fail(where + ": listen");
  set_nonblocking(listener_.get());
  socklen_t length = sizeof address;
  if (::getsockname(listener_.get(), reinterpret_cast<sockaddr*>(&address), &length) < 0) {
    fail(where + ": getsockname");
  }
  port_ = ntohs(address.sin_port);
}

void BridgeServer::poll(int timeout_ms) {
  std::vector<pollfd> fds;
  fds.reserve(clients_.size() + 1);
  fds.push_back(pollfd{listener_.get(), POLLIN, 0});
  for (const Client& c : clients_) {
    const short events = static_cast<short>(POLLIN | (c.output.empty() ? 0 : POLLOUT));
    fds.push_back(pollfd{c.fd.get(), events, 0});
  }
  int ready = 0;
  do {
    ready = ::poll(fds.data(), fds.size(), timeout_ms);
  } while (ready < 0 && errno == EINTR);
  if (ready < 0) fail("bridge: poll");
  if (ready == 0) return;

  // Clients first (their indices match fds[1..]), then new connections.
  for (std::size_t i = 0; i < clients_.size(); ++i) {
    const short revents = fds[i + 1].revents;
    if (revents & (POLLIN | POLLHUP | POLLERR)) read_from(clients_[i]);
    if ((revents & POLLOUT) && !clients_[i].closing) write_to(clients_[i]);
  }
  std::erase_if(clients_, [](const Client& c) { return c.closing && c.output.empty(); });
  if (fds[0].revents & POLLIN) accept_clients();
}

void BridgeServer::accept_clients() {
  for (;;) {
    can::UniqueFd fd(::accept4(listener_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (!fd.valid()) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
      if (errno == EMFILE || errno == ENFILE || errno == ECONNABORTED) return;  // try later
      fail("bridge: accept");
    }
    if (clients_.size() >= options_.max_clients) {
      ++stats_.rejected;
      const std::string refusal = socketcand::format_error("too many clients");
      // Best effort: the connection is closed right after either way.
      [[maybe_unused]] const auto sent = ::send(fd.get(), refusal.data(), refusal.size(), MSG_NOSIGNAL);
      continue;
    }
    const int on = 1;
    ::setsockopt(fd.get(), IPPROTO_TCP, TCP_NODELAY, &on, sizeof on);  // latency, not required
    // Receive timestamps: without them frames are still taken, counted as unstamped.
    ::setsockopt(fd.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
    ++stats_.accepted;
    Client client;
    client.fd = std::move(fd);
    client.number = stats_.accepted;
    queue(client, socketcand::hi());
    clients_.push_back(std::move(client));
    write_to(clients_.back());
  }
}

void BridgeServer::read_from(Client& client) {
  char buffer[4096];
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  for (;;) {
    iovec iov{buffer, sizeof buffer};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t got = ::recvmsg(client.fd.get(), &msg, 0);
    if (got == 0) {
      client.closing = true;
      client.output.clear();
      return;
    }
    if (got < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return;
      if (errno == EINTR) continue;
      client.closing = true;  // ECONNRESET and friends: the peer is gone
      client.output.clear();
      return;
    }
    arrival_realtime_ns_ = -1;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        arrival_realtime_ns_ = static_cast<can::TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      }
    }
    client.input.append(buffer, static_cast<std::size_t>(got));
    const bool within_limit = socketcand::take_elements(client.input, [&](std::string_view element) {
      if (!client.closing) handle(client, element);
    });
    if (client.closing) return;  // dropped for its backlog
    if (!within_limit) {
      ++stats_.disconnected_for_flooding;
      client.output.clear();
      queue(client, socketcand::format_error("element too long"));
      write_to(client);
      client.closing = true;
      client.output.clear();
      return;
    }
    // Replies go out now, each in its own write: python-can's handshake expects
    // `< ok >` alone in one read, not followed by frames broadcast meanwhile.
    write_to(client);
  }
}

void BridgeServer::handle(Client& client, std::string_view element) {
  using Kind = socketcand::Command::Kind;
  auto parsed = socketcand::parse_element(element);
  if (!parsed.command) {
    ++stats_.protocol_errors;
    queue(client, socketcand::format_error(parsed.error));
    return;
  }
  const auto& command = *parsed.command;
  switch (command.kind) {
    case Kind::open:
      if (std::find(options_.channels.begin(), options_.channels.end(), command.argument) ==
          options_.channels.end()) {
        ++stats_.protocol_errors;
        queue(client, socketcand::format_error("no such channel " + command.argument.substr(0, 32)));
        return;
      }
      client.channel = command.argument;
      client.state = Client::State::opened;
      queue(client, socketcand::ok());
      return;
    case Kind::rawmode:
      if (client.state == Client::State::greeted) {
        ++stats_.protocol_errors;
        queue(client, socketcand::format_error("open a channel first"));
        return;
      }
      client.state = Client::State::raw;
      queue(client, socketcand::ok());
      return;
    case Kind::echo:
      queue(client, "< echo >");
      return;
    case Kind::send:
      if (client.state != Client::State::raw) {
        ++stats_.protocol_errors;
        queue(client, socketcand::format_error("send needs raw mode"));
        return;
      }
      ++stats_.frames_in;
      if (arrival_realtime_ns_ < 0) ++stats_.frames_unstamped;
      on_send_(client.channel, command.frame);
      return;
    case Kind::unknown:
      ++stats_.protocol_errors;
      queue(client, socketcand::format_error("unknown command " + command.argument));
      return;
  }
}

void BridgeServer::broadcast(const std::string& channel, const can::TimedFrame& frame) {
  std::string text;
  for (Client& c : clients_) {
    if (c.closing || c.state != Client::State::raw || c.channel != channel) continue;
    if (text.empty()) text = socketcand::format_frame(frame);
    if (c.output.size() + text.size() > options_.max_output_bytes) {
      ++stats_.frames_dropped;
      continue;
    }
    ++stats_.frames_out;
    queue(c, text);
  }
}

void BridgeServer::queue(Client& client, const std::string& text) {
  if (client.closing) return;
  if (client.output.size() + text.size() > options_.max_output_bytes) {
    // Replies it never reads: it asks and asks (`< echo >`, bad elements) but does not
    // take the answers. Dropping it is the only bound that does not lie to it.
    ++stats_.disconnected_for_backlog;
    const std::size_t unread = client.output.size() + text.size();
    client.closing = true;
    client.output.clear();
    client.input.clear();
    if (on_event_) {
      on_event_(fmt::format("bridge: client {} disconnected: {} bytes of replies unread, above the "
                                    "limit of {} bytes (it sends but does not read)",
                                    client.number, unread, options_.max_output_bytes));
    }
    return;
  }
  client.output += text;
}

void BridgeServer::write_to(Client& client) {
  while (!client.output.empty()) {
    const ssize_t sent =
        ::send(client.fd.get(), client.output.data(), client.output.size(), MSG_NOSIGNAL);
    if (sent < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return;
      client.closing = true;  // EPIPE, ECONNRESET: the peer is gone
      client.output.clear();
      return;
    }
    client.output.erase(0, static_cast<std::size_t>(sent));
  }
}

}  // namespace hil::bench
