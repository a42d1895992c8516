#pragma once
// Test helpers shared by the bus tests: a trace sink that keeps every event the virtual
// bus reports and hands them back by type, and the rig every bus test starts from.
#include <cstdint>
#include <optional>
#include <random>
#include <sstream>
#include <variant>
#include <vector>

#include "bench/bus/trace_writer.hpp"
#include "bench/bus/virtual_bus.hpp"
#include "can/bench_trace.hpp"

namespace hil::bench::testing {

struct Recorder : BusTraceSink {
  std::vector<can::BenchEvent> events;
  void on_event(const can::BenchEvent& e) override { events.push_back(e); }
  template <class T>
  std::vector<T> all() const {
    std::vector<T> out;
    for (const auto& e : events) {
      if (const auto* f = std::get_if<T>(&e)) out.push_back(*f);
    }
    return out;
  }
  std::vector<can::BenchFrameEvent> frames() const { return all<can::BenchFrameEvent>(); }
};

/// A bus of `nodes` controllers on its own queue, with the run's generator seeded by
/// `seed` and a Recorder as its first sink; with_trace() adds the bench trace writer
/// (into `trace`) as the second.
/// The generator may also be the caller's, to go on with its stream.
struct BusRig {
  Scheduler sched;
  std::mt19937_64 own_rng;
  std::mt19937_64& rng;
  VirtualBus bus;
  Recorder rec;
  std::ostringstream trace;
  std::optional<BenchTraceWriter> writer;

  explicit BusRig(int nodes, std::uint64_t seed = 3, BusConfig config = {})
      : own_rng(seed), rng(own_rng), bus(sched, rng, config) {
    add_nodes(nodes);
  }
  BusRig(int nodes, std::mt19937_64& generator) : rng(generator), bus(sched, rng) { add_nodes(nodes); }
  BusRig(const BusRig&) = delete;
  BusRig& operator=(const BusRig&) = delete;
  BusRig& with_trace() {
    writer.emplace(trace, bus.bit_ns());
    bus.add_sink(&*writer);
    return *this;
  }
  Mcp2515& node(int i) { return bus.controller(i); }

 private:
  void add_nodes(int nodes) {
    for (int i = 0; i < nodes; ++i) bus.add_controller();
    bus.add_sink(&rec);
  }
};

}  // namespace hil::bench::testing
