#include "bench/campaign/run/scenario_run.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench::run {

namespace {

std::string substitute(std::string arg, const std::string& key, const std::string& value) {
  for (std::size_t at = arg.find(key); at != std::string::npos; at = arg.find(key, at + value.size())) {
    arg.replace(at, key.size(), value);
  }
  return arg;
}

}  // namespace

void Run::build_external(int n, Mcp2515& mcp) {
  auto e = std::make_unique<External>();
  External* ep = e.get();
  e->node = n;
  e->spec = *sc_.processes[static_cast<std::size_t>(n - 1)];
  links_.push_back(std::make_unique<CanPortLink>(mcp, sc_.tx_policy));
  e->link = links_.back().get();
  const int w = n - 1;
  BridgeOptions bo;
  bo.address = "127.0.0.1";
  bo.port = 0;
  bo.channels = {"can0", "io0"};
  e->bridge = std::make_unique<BridgeServer>(bo, [this, ep, w](const std::string& channel, const can::Frame& f) {
    if (ep->failed) return;
    if (channel == "can0") {
      at_arrival(*ep, [ep, f] {
        if (!ep->failed) ep->submit(f);
      });
    } else if (channel == "io0" && f.kind == can::FrameKind::data && f.id == kHilMotorId + static_cast<std::uint32_t>(ep->node) && f.dlc >= 2) {
      const auto raw = static_cast<std::int16_t>(f.data[0] | (f.data[1] << 8));
      at_arrival(*ep, [this, ep, w, raw] {
        if (!ep->failed) plant_->set_motor_voltage(w, raw * 0.001);
      });
    }
  });
  // A client dropped for replies it never reads is an event of the run, with the reason.
  e->bridge->on_event([this, n](const std::string& reason) {
    recorder_.events_.push_back(
        {to_s(sched_.now()), EventKind::node_failed, fmt::format("node {} {}", n, reason)});
  });
  const std::string port = std::to_string(e->bridge->port());
  for (const std::string& a : e->spec.argv) {
    std::string s = substitute(a, "{bus}", "socketcand:127.0.0.1:" + port + ":can0");
    s = substitute(s, "{io}", "socketcand:127.0.0.1:" + port + ":io0");
    e->argv.push_back(substitute(s, "{node}", std::to_string(n)));
  }
  e->link->on_receive([ep](const can::Frame& f, TimeNs t) {
    if (!ep->failed) ep->bridge->broadcast("can0", {t, f});
  });
  e->link->on_tx_free([ep] { ep->drain(); });
  plant_->set_motor_powered(w, true);
  externals_.push_back(std::move(e));
}

void Run::send_encoder(External& e) {
  if (e.failed) return;
  const int w = e.node - 1;
  can::Frame f = can::Frame::make_data(kHilEncoderId + static_cast<std::uint32_t>(e.node), std::array<std::uint8_t, 8>{});
  const auto count = static_cast<std::int32_t>(plant_->encoder_counts(w));
  const auto current_ma = static_cast<std::int16_t>(std::clamp(plant_->motor_current_a(w) * 1000.0, -32768.0, 32767.0));
  const auto supply_mv = static_cast<std::uint16_t>(std::clamp(plant_->battery_no_load_voltage_v() * 1000.0, 0.0, 65535.0));
  for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(count) >> (8 * i));
  f.data[4] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(current_ma) & 0xFF);
  f.data[5] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(current_ma) >> 8);
  f.data[6] = static_cast<std::uint8_t>(supply_mv & 0xFF);
  f.data[7] = static_cast<std::uint8_t>(supply_mv >> 8);
  if (e.bridge) {
    e.bridge->broadcast("io0", {sched_.now(), f});
    return;
  }
  if (!e.real || e.real->spec(e.node).io.empty() || sched_.now() < e.next_io_ns) return;
  e.next_io_ns = sched_.now() + e.real->spec(e.node).io_period_ns;
  try {
    e.real->send_io(e.node, f);
  } catch (const can::SocketCanError& x) {
    fail_gateway(*e.real, x.what());
  }
}

Run::External* Run::external_of(int node) {
  for (auto& e : externals_) {
    if (e->node == node) return e.get();
  }
  return nullptr;
}

void Run::build_real_nodes(const std::string& interface) {
  const std::vector<int> nodes = real_nodes_on(sc_, interface);
  senders_.push_back(std::make_unique<RealSenders>(cat_, nodes));
  const RealSenders& senders = *senders_.back();
  if (!senders.ambiguities().empty()) {  // hilbench refuses these before the run
    throw std::runtime_error(fmt::format("{}: real nodes on {}: {}", sc_.name, interface, senders.ambiguities().front()));
  }
  SocketCanNode::Hooks hooks;
  hooks.to_virtual_bus = [this](int n, const can::Frame& f) {
    External* e = external_of(n);
    if (e && !e->failed) e->submit(f);
  };
  hooks.motor_voltage = [this](int n, double v) {
    if (n >= 1 && n <= 4) plant_->set_motor_voltage(n - 1, v);
  };
  hooks.sender = [&senders](const can::Frame& f) { return senders.sender(f); };
  std::vector<SocketCanNode::Member> members;
  for (const int n : nodes) members.push_back({n, *sc_.interfaces[static_cast<std::size_t>(n - 1)]});
  std::shared_ptr<SocketCanNode> gateway;
  try {
    gateway = std::make_shared<SocketCanNode>(std::move(members), std::move(hooks));
  } catch (const can::SocketCanError& x) {
    throw std::runtime_error(fmt::format("{}: node {} (external on SocketCAN): {}", sc_.name, nodes.front(), x.what()));
  }
  for (const int n : nodes) {
    auto e = std::make_unique<External>();
    External* ep = e.get();
    e->node = n;
    e->real = gateway;
    e->polls = n == nodes.front();
    Mcp2515& mcp = bus_.controller(ctrl_[static_cast<std::size_t>(n - 1)]);
    links_.push_back(std::make_unique<CanPortLink>(mcp, sc_.tx_policy));
    e->link = links_.back().get();
    e->argv = {"socketcan:" + interface};
    if (e->polls) {
      // The first real node's controller hears every other node of the virtual bus; the
      // gateway leaves out what its other real nodes sent (it came from the interface).
      e->link->on_receive([this, ep](const can::Frame& f, TimeNs) {
        if (ep->failed) return;
        try {
          ep->real->forward(f);
        } catch (const can::SocketCanError& x) {
          fail_gateway(*ep->real, x.what());
        }
      });
    }
    e->link->on_tx_free([ep] { ep->drain(); });
    if (n <= 4) plant_->set_motor_powered(n - 1, true);
    const ExternalInterface& spec = gateway->spec(n);
    fault_events_.push_back({0.0, EventKind::note,
                             fmt::format("node {} external on {}{}", n, spec.bus,
                                         spec.io.empty() ? std::string()
                                                         : fmt::format(", plant I/O on {} every {:.1f} ms", spec.io,
                                                                       static_cast<double>(spec.io_period_ns) / 1e6))});
    externals_.push_back(std::move(e));
  }
}

void Run::fail_gateway(const SocketCanNode& gateway, const std::string& summary) {
  for (auto& e : externals_) {
    if (e->real.get() == &gateway) fail_external(*e, summary);
  }
}

void Run::fail_external(External& e, const std::string& summary, const std::string& detail) {
  if (e.failed) return;
  const double t = to_s(sched_.now());
  e.failed = true;
  e.failure = detail.empty() ? fmt::format("at {:.3f} s: {}", t, summary) : detail;
  recorder_.events_.push_back({t, EventKind::node_failed, fmt::format("node {} failed: {}", e.node, summary)});
  e.link->set_silent(true);
}

void Run::at_arrival(External& e, std::function<void()> deliver) {
  const TimeNs arrival_rt = e.bridge->arrival_realtime_ns();
  const TimeNs now = sched_.now();
  if (arrival_rt < 0 || !pacer_) {
    deliver();
    return;
  }
  ++frames_kernel_stamped_;
  const TimeNs arrival = pacer_->scheduler_time_of_realtime(arrival_rt);
  if (arrival > now) {
    // Read while the scheduler stood before its arrival (the pacer was waiting): the
    // frame enters the bus at the moment it arrived.
    sched_.schedule_at(arrival, std::move(deliver));
    return;
  }
  const TimeNs delay = now - arrival;
  stamp_delay_slice_max_ns_ = std::max(stamp_delay_slice_max_ns_, delay);
  stamp_delay_max_ns_ = std::max(stamp_delay_max_ns_, delay);
  deliver();
}

void Run::start_process(External& e) {
  e.process = std::make_unique<FirmwareProcess>(e.argv);
  for (std::string& refusal : apply_realtime_to(e.process->pid(), opt_.rt_request)) {
    // The same refusal for every restart says nothing new: the first is kept.
    const std::string what = refusal.substr(refusal.find("): ") + 3);
    if (std::none_of(rt_refused_.begin(), rt_refused_.end(),
                     [&](const std::string& r) { return r.ends_with(what); })) {
      rt_refused_.push_back(std::move(refusal));
    }
  }
}

void Run::start_externals() {
  for (auto& e : externals_) {
    if (e->real) continue;  // a real node is already running
    start_process(*e);
    fault_events_.push_back({0.0, EventKind::note,
                             fmt::format("node {} external: started {} (pid {})", e->node, e->argv.front(), e->process->pid())});
  }
}

void Run::serve_externals(int timeout_ms) {
  for (auto& e : externals_) {
    if (e->real) {
      if (e->polls && !e->failed) {
        try {
          e->real->poll(timeout_ms);
        } catch (const can::SocketCanError& x) {
          fail_gateway(*e->real, x.what());
        }
        timeout_ms = 0;
      }
      continue;
    }
    e->bridge->poll(timeout_ms);
    timeout_ms = 0;
    if (e->failed || !e->process) continue;
    const auto exit = e->process->poll();
    if (!exit) continue;
    const double t = to_s(sched_.now());
    if (e->spec.restart) {
      ++e->restarts;
      recorder_.events_.push_back(
          {t, EventKind::node_failed, fmt::format("node {} firmware ended ({}); restarted", e->node, exit->describe())});
      e->txq.clear();
      start_process(*e);
    } else {
      std::string out = e->process->last_output();
      while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
      std::string last_lines;
      for (char ch : out) last_lines += ch == '\n' ? std::string(" | ") : std::string(1, ch);
      fail_external(*e, exit->describe(),
                    fmt::format("firmware process ended at {:.3f} s: {}; last output: {}", t, exit->describe(),
                                last_lines.empty() ? "(none)" : last_lines));
    }
  }
}

}  // namespace hil::bench::run
