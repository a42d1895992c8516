#pragma once
// A TCP server speaking socketcand's raw mode (socketcand_protocol.hpp), so that a
// firmware process or any socketcand client (python-can, SavvyCAN) joins the bench's bus.
//
// Single-threaded and non-blocking: the bench calls poll() from its event loop. It listens
// on loopback by default. A client that sends malformed input gets `< error ... >`; one
// that floods it with an element longer than kMaxElementBytes is disconnected; a reader
// too slow to take its frames loses the frames beyond max_output_bytes (counted); a
// client whose replies (to `< echo >`, to bad elements) pile up beyond max_output_bytes
// because it never reads them is disconnected, with the reason given to on_event(). So no
// client can make the server's memory grow or stall the others.
//
// Every client socket asks the kernel for receive timestamps (SO_TIMESTAMPNS): while the
// send handler runs, arrival_realtime_ns() tells when the kernel received the bytes that
// completed the frame, so the bench can stamp the frame at its arrival and measure how
// much later it read it (docs/verdicts.md). TCP gives one stamp per read: that of the
// latest segment the read took.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "can/unique_fd.hpp"
#include "can/frame.hpp"

namespace hil::bench {

struct BridgeOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 29536;  // socketcand's port; 0 picks a free one
  std::vector<std::string> channels{"can0"};  // what `< open CHANNEL >` accepts
  std::size_t max_clients = 64;
  std::size_t max_output_bytes = 1 << 20;  // per client
};

struct BridgeStats {
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;       // beyond max_clients
  std::uint64_t frames_in = 0;      // `send` commands accepted
  std::uint64_t frames_out = 0;     // frames queued to clients
  std::uint64_t frames_dropped = 0; // for slow readers
  std::uint64_t protocol_errors = 0;
  std::uint64_t disconnected_for_flooding = 0;
  std::uint64_t disconnected_for_backlog = 0;  // replies unread beyond max_output_bytes
  std::uint64_t frames_unstamped = 0;  // `send` commands read without a kernel timestamp
};

class BridgeServer {
 public:
  /// Called for each frame a client sends: the channel it opened and the frame.
  using SendHandler = std::function<void(const std::string& channel, const can::Frame& frame)>;

  /// Binds and listens; throws std::system_error with errno and the address on failure.
  BridgeServer(BridgeOptions options, SendHandler on_send);

  std::uint16_t port() const { return port_; }
  /// Told why a client was disconnected for its backlog (for the run's events).
  void on_event(std::function<void(const std::string& reason)> handler) { on_event_ = std::move(handler); }
  /// Accepts, reads and writes whatever is ready, waiting at most timeout_ms.
  void poll(int timeout_ms);
  /// Queues a bus frame to every client in raw mode on `channel`.
  void broadcast(const std::string& channel, const can::TimedFrame& frame);

  /// During a SendHandler call: CLOCK_REALTIME ns at which the kernel received the bytes
  /// that completed the frame (SO_TIMESTAMPNS), or -1 when it gave no timestamp.
  can::TimeNs arrival_realtime_ns() const { return arrival_realtime_ns_; }

  std::size_t client_count() const { return clients_.size(); }
  const BridgeStats& stats() const { return stats_; }

 private:
  struct Client {
    can::UniqueFd fd;
    enum class State { greeted, opened, raw } state = State::greeted;
    std::string channel;
    std::string input;
    std::string output;
    bool closing = false;
    std::uint64_t number = 0;  // in order of acceptance, for messages
  };
  void accept_clients();
  void read_from(Client& client);
  void write_to(Client& client);
  void handle(Client& client, std::string_view element);
  void queue(Client& client, const std::string& text);

  BridgeOptions options_;
  SendHandler on_send_;
  std::function<void(const std::string&)> on_event_;
  can::UniqueFd listener_;
  std::uint16_t port_ = 0;
  std::vector<Client> clients_;
  BridgeStats stats_;
  can::TimeNs arrival_realtime_ns_ = -1;  // of the read being handled
};

}  // namespace hil::bench
