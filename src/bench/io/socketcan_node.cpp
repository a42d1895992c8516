#include "bench/io/socketcan_node.hpp"

#include <algorithm>
#include <cerrno>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

namespace hil::bench {

namespace {

can::SocketCanOptions gateway_options() {
  can::SocketCanOptions o;
  o.receive_own_frames = true;  // flagged own_frame, so our writes are told from the node's
  o.all_errors = true;          // the real bus's error frames are counted in the report
  o.timestamps = true;
  return o;
}

}  // namespace

SocketCanNode::SocketCanNode(std::vector<Member> members, Hooks hooks, const can::SocketCanSyscalls& calls)
    : members_(std::move(members)), hooks_(std::move(hooks)) {
  if (members_.empty()) throw std::invalid_argument("SocketCanNode: no real node");
  const std::string& bus = members_.front().spec.bus;
  channels_.reserve(members_.size() + 1);
  channels_.push_back(Channel{bus, can::SocketCan::open(bus, gateway_options(), calls), {}});
  for (Member& m : members_) {
    if (m.spec.bus != bus) {
      throw std::invalid_argument(fmt::format("SocketCanNode: node {} is on {}, not {}", m.node, m.spec.bus, bus));
    }
    std::size_t io = kNoIo;
    if (!m.spec.io.empty()) {
      const auto it = std::find_if(channels_.begin(), channels_.end(), [&](const Channel& c) { return c.name == m.spec.io; });
      if (it != channels_.end()) {
        io = static_cast<std::size_t>(it - channels_.begin());
      } else {
        channels_.push_back(Channel{m.spec.io, can::SocketCan::open(m.spec.io, gateway_options(), calls), {}});
        io = channels_.size() - 1;
      }
    }
    io_of_.push_back(io);
    if (m.spec.io_period_ns == 0) m.spec.io_period_ns = io != 0 && io != kNoIo ? 1'000'000 : 10'000'000;
  }
}

int SocketCanNode::member_index(int node) const {
  for (std::size_t i = 0; i < members_.size(); ++i) {
    if (members_[i].node == node) return static_cast<int>(i);
  }
  return -1;
}

const ExternalInterface& SocketCanNode::spec(int node) const {
  const int i = member_index(node);
  if (i < 0) throw std::out_of_range(fmt::format("node {} is no real node on {}", node, channels_.front().name));
  return members_[static_cast<std::size_t>(i)].spec;
}

bool SocketCanNode::io_shares_bus() const { return io_of_.front() == 0 || io_of_.front() == kNoIo; }

void SocketCanNode::write(Channel& c, const can::Frame& frame) {
  if (!c.queue.empty()) {  // keep the order: behind what already waits
    if (c.queue.size() >= kQueueLimit) {
      c.queue.pop_front();
      ++stats_.dropped;
    }
    c.queue.push_back(frame);
    stats_.queued_max = std::max<std::uint64_t>(stats_.queued_max, c.queue.size());
    return;
  }
  try {
    c.socket.send(frame);
  } catch (const can::SocketCanError& e) {
    if (e.code().value() != ENOBUFS) throw;
    c.queue.push_back(frame);  // the interface's queue is full: retried by poll()
    stats_.queued_max = std::max<std::uint64_t>(stats_.queued_max, c.queue.size());
  }
}

void SocketCanNode::flush(Channel& c) {
  while (!c.queue.empty()) {
    try {
      c.socket.send(c.queue.front());
    } catch (const can::SocketCanError& e) {
      if (e.code().value() != ENOBUFS) throw;
      return;
    }
    c.queue.pop_front();
  }
}

void SocketCanNode::forward(const can::Frame& frame) {
  if (frame.is_error()) return;  // the virtual bus's error frames are not sent
  // With several real nodes here, one node's frame reaches the others' controllers on the
  // virtual bus: it was on this interface already.
  if (members_.size() > 1 && hooks_.sender && member_index(hooks_.sender(frame)) >= 0) return;
  write(channels_.front(), frame);
  ++stats_.to_node;
}

void SocketCanNode::send_io(int node, const can::Frame& frame) {
  const int i = member_index(node);
  if (i < 0 || io_of_[static_cast<std::size_t>(i)] == kNoIo) return;
  write(channels_[io_of_[static_cast<std::size_t>(i)]], frame);
  ++stats_.io_out;
  ++stats_.io_out_each[static_cast<std::size_t>(node)];
}

bool SocketCanNode::take(std::size_t c, int timeout_ms) {
  const auto got = channels_[c].socket.receive(timeout_ms);
  if (!got) return false;
  if (got->own_frame) return true;  // the TX confirmation of one of our writes
  if (got->timestamp_source != can::TimestampSource::none) stats_.stamps = got->timestamp_source;
  const can::Frame& f = got->frame.frame;
  if (f.is_error()) {
    ++stats_.error_frames;
    return true;
  }
  const bool io_range = !f.extended && (f.id & ~0x1Fu) == kHilEncoderId;  // 0x500..0x51F, hil_io.dbc
  if (io_range && f.id >= kHilMotorId) {
    const int i = member_index(static_cast<int>(f.id - kHilMotorId));
    if (i >= 0 && io_of_[static_cast<std::size_t>(i)] == c) {
      const int n = members_[static_cast<std::size_t>(i)].node;
      if (f.kind == can::FrameKind::data && f.dlc >= 2 && hooks_.motor_voltage) {
        const auto millivolts = static_cast<std::int16_t>(f.data[0] | (f.data[1] << 8));
        hooks_.motor_voltage(n, millivolts * 0.001);
        ++stats_.io_in;
        ++stats_.io_in_each[static_cast<std::size_t>(n)];
      }
      return true;
    }
  }
  if (c != 0) return true;  // anything else on an I/O interface is not for us
  if (io_range) return true; // I/O of another bench, or of a node not ours
  int n = hooks_.sender ? hooks_.sender(f) : members_.front().node;
  if (member_index(n) < 0) {
    ++stats_.unmatched;
    if (members_.size() > 1) return true;  // no controller to send it from
    n = members_.front().node;             // the one real node here: its frame all the same
  }
  ++stats_.from_node;
  ++stats_.from_each[static_cast<std::size_t>(n)];
  if (hooks_.to_virtual_bus) hooks_.to_virtual_bus(n, f);
  return true;
}

void SocketCanNode::poll(int timeout_ms) {
  for (Channel& c : channels_) flush(c);
  // Wait on the bus for the first frame, then drain every interface without waiting.
  if (take(0, timeout_ms)) {
    while (take(0, 0)) {
    }
  }
  for (std::size_t c = 1; c < channels_.size(); ++c) {
    while (take(c, 0)) {
    }
  }
}

std::string SocketCanNode::describe_link() const {
  try {
    const std::string& bus = channels_.front().name;
    const can::CanLinkStatus s = can::read_link_status(bus);
    return fmt::format("{}: {}, tec {} rec {}, bitrate {} bit/s, bus errors {}, bus-off {}", bus,
                       can::to_string(s.state), s.tx_error_count, s.rx_error_count, s.bitrate,
                       s.bus_error, s.bus_off);
  } catch (const can::SocketCanError& e) {
    // vcan has no CAN attributes: say so rather than fail the report.
    return fmt::format("{}: controller state not available ({})", channels_.front().name, e.what());
  }
}

}  // namespace hil::bench
