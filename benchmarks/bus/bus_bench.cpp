// Saturated virtual bus: N nodes keep all three TX buffers loaded (a new frame as soon as
// one is confirmed). Every node receives every frame into its MCP2515 model (acceptance
// filtering at end of frame); as firmware does, each node's filters accept the frames of
// its two neighbours (node n-1 and n+1), which its RX interrupt service routine reads.
// Two traffic shapes. "greedy": a confirmed buffer is reloaded at once, so the node with the
// lowest identifiers wins every arbitration and the others only contend (the bus's worst
// case for starvation, and the cheapest for the model: one sender). "periodic": each buffer
// is reloaded one period after its frame went out, the period chosen so that all 3 x N
// buffers together ask for about 95 % of the bus: every node sends (the reloads settle
// into a rotation, so arbitrations seldom have more than one offer: docs/bus.md). Prints
// simulated frames per second of CPU time (one core) and of wall-clock time for 8 and 64
// nodes and both shapes, the median of --runs runs (default 5) with min and max; the last
// line is the lowest median CPU-time figure.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bench/bus/virtual_bus.hpp"
#include "common/bench_stats.hpp"

namespace {

struct Result {
  std::uint64_t frames = 0;
  double wall_s = 0;
  double sim_s = 0;
  double cpu_s = 0;
};

enum class Traffic { greedy, periodic };

// About the longest 8-byte standard data frame at 125 kbit/s (135 bits x 8 us), so that a
// period of 3 N frame times over 0.95 asks for about 95 % of the bus.
constexpr std::int64_t kFrameTimeNs = 135 * 8000;

Result run(int nodes, std::uint64_t frames, std::uint64_t seed, bool accept_all, Traffic traffic) {
  using namespace hil;
  Result r;
  bench::Scheduler sched;
  std::mt19937_64 rng(seed);
  bench::VirtualBus bus(sched, rng);
  std::uint64_t received = 0;
  auto id_of = [](int node, int buffer) { return static_cast<std::uint32_t>(0x100 + node * 4 + buffer); };
  for (int n = 0; n < nodes; ++n) {
    auto& c = bus.add_controller();
    c.on_rx([&received](const bench::RxMessage&) { ++received; });
    // RXB0 takes node n-1's frames, RXB1 node n+1's: mask the two buffer bits.
    bench::RxConfig rx;
    rx.accept_all = {false, false};
    rx.rollover = true;
    rx.masks = {bench::std_mask(0x7FC), bench::std_mask(0x7FC)};
    rx.filters[0] = bench::std_filter(id_of((n + nodes - 1) % nodes, 0));
    rx.filters[1] = rx.filters[0];
    for (int f = 2; f < bench::kRxFilterCount; ++f) rx.filters[static_cast<std::size_t>(f)] = bench::std_filter(id_of((n + 1) % nodes, 0));
    if (!accept_all) c.configure_rx(rx);
  }
  // The frame each buffer sends next, kept by its "firmware" as the bench's nodes keep
  // their messages and updated in place (its last bytes a counter): the reload timer refers to it (a timer capturing a whole 76-byte
  // can::Frame does not fit the scheduler's in-place storage and costs an allocation).
  std::vector<can::Frame> next(static_cast<std::size_t>(nodes) * bench::kTxBufferCount);
  for (int n = 0; n < nodes; ++n) {
    auto& c = bus.controller(n);
    for (int b = 0; b < bench::kTxBufferCount; ++b) {
      // Distinct identifiers: node-major, buffer-minor.
      const auto id = id_of(n, b);
      std::uint8_t payload[8] = {static_cast<std::uint8_t>(n), static_cast<std::uint8_t>(b)};
      can::Frame& f = next[static_cast<std::size_t>(n * bench::kTxBufferCount + b)];
      f = can::Frame::make_data(id, payload);
      c.submit(b, f, b);
    }
    const std::int64_t period_ns = static_cast<std::int64_t>(3.0 * nodes * kFrameTimeNs / 0.95);
    c.on_tx([&c, &sched, &next, n, traffic, period_ns](const bench::TxResult& done) {
      const int buffer = done.buffer;
      // The buffer's message, as sent (done.frame is a copy of it): its counter moves on.
      can::Frame& f = next[static_cast<std::size_t>(n * bench::kTxBufferCount + buffer)];
      ++f.data[7];  // new contents, new stuffing
      if (f.data[7] == 0) ++f.data[6];
      if (traffic == Traffic::greedy) {
        c.submit(buffer, f, buffer);
      } else {
        const can::Frame* frame = &f;
        sched.schedule_after(period_ns, [&c, frame, buffer] { c.submit(buffer, *frame, buffer); });
      }
    });
  }
  const double t0 = hil::bench::wall_s();
  const double c0 = hil::bench::thread_cpu_s();
  while (bus.stats().frames < frames && sched.step()) {
  }
  const double c1 = hil::bench::thread_cpu_s();
  const double t1 = hil::bench::wall_s();
  r.cpu_s = c1 - c0;
  r.frames = bus.stats().frames;
  r.wall_s = t1 - t0;
  r.sim_s = static_cast<double>(sched.now()) * 1e-9;
  // Every frame is taken by exactly two nodes, its sender's neighbours (one with 2 nodes).
  const std::uint64_t takers = accept_all ? static_cast<std::uint64_t>(nodes - 1) : nodes == 2 ? 1 : 2;
  if (received != r.frames * takers) {
    std::fprintf(stderr, "bus bench: %llu receptions, expected %llu\n",
                 static_cast<unsigned long long>(received),
                 static_cast<unsigned long long>(r.frames * takers));
    std::exit(2);
  }
  // The periodic shape claims that every node sends: hold it to that.
  bool all_sent = true;
  for (int n = 0; n < nodes; ++n) all_sent = all_sent && bus.controller(n).frames_sent() > 0;
  if (traffic == Traffic::periodic && !all_sent) {
    std::fprintf(stderr, "bus bench: a node sent nothing in the periodic shape\n");
    std::exit(2);
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Simulated frames per second (CPU time of one core, and wall-clock) on a saturated virtual CAN bus"};
  std::uint64_t frames = 2'000'000;
  std::uint64_t seed = 1;
  std::vector<int> sizes{8, 64};
  app.add_option("--frames", frames, "frames to simulate per run")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the run's generator");
  app.add_option("--nodes", sizes, "node counts to run")->check(CLI::Range(3, 1024));
  int runs = hil::bench::kMinRuns;
  app.add_option("--runs", runs, "runs per node count (median, min and max reported)")
      ->check(CLI::Range(hil::bench::kMinRuns, 100));
  bool accept_all = false;
  app.add_flag("--accept-all", accept_all, "every node's filters off: each takes every frame");
  std::vector<std::string> shapes{"greedy", "periodic"};
  app.add_option("--shape", shapes, "traffic shapes to run (for profiling one; the figure is the lowest of those run)")
      ->check(CLI::IsMember({"greedy", "periodic"}));
  CLI11_PARSE(app, argc, argv);
  double worst = 0;
  for (const Traffic traffic : {Traffic::greedy, Traffic::periodic}) {
    if (std::find(shapes.begin(), shapes.end(), traffic == Traffic::greedy ? "greedy" : "periodic") == shapes.end()) continue;
    const char* shape = traffic == Traffic::greedy ? "greedy" : "periodic";
    for (int n : sizes) {
      std::vector<double> cpu, wall;
      for (int k = 0; k < runs; ++k) {
        const Result r = run(n, frames, seed, accept_all, traffic);
        const double rate = static_cast<double>(r.frames) / r.cpu_s;
        fmt::print("{} nodes, {}, run {}: {} frames, {:.3f} s simulated, {:.3f} s CPU, {:.3f} s wall: "
                   "{:.0f} frames/s CPU ({:.0f}x real time), {:.0f} frames/s wall\n",
                   n, shape, k + 1, r.frames, r.sim_s, r.cpu_s, r.wall_s, rate, r.sim_s / r.cpu_s,
                   static_cast<double>(r.frames) / r.wall_s);
        cpu.push_back(rate);
        wall.push_back(static_cast<double>(r.frames) / r.wall_s);
      }
      const hil::bench::Stats c = hil::bench::stats_of(cpu);
      fmt::print("{} nodes, {}: frames/s CPU {}; frames/s wall {}\n", n, shape, hil::bench::describe(c, "%.0f"),
                 hil::bench::describe(hil::bench::stats_of(wall), "%.0f"));
      worst = worst == 0 ? c.median : std::min(worst, c.median);
    }
  }
  fmt::print("bus: {:.0f} frames/s\n", worst);
  return 0;
}
