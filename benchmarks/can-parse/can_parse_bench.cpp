// can-parse benchmark: writes a seeded 10-million-line candump log with the AGV's traffic
// mix, then times CandumpReader over it.
//
//   can_parse_bench generate --out FILE [--lines N] [--seed S]
//   can_parse_bench read FILE [--repeat R]
//
// The traffic mix is a 10 ms schedule at 125 kbit/s (about one frame per millisecond):
// wheel commands and status for four wheel nodes, IMU, laser, RF guide, ultrasonic,
// battery, heartbeats of the eight nodes, task messages, some extended diagnostics,
// remote requests and error frames. Identifiers are illustrative; fixtures/agv.dbc is the
// catalogue.

#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <exception>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <linux/can/error.h>

#include "common/bench_stats.hpp"

#include "can/candump.hpp"
#include "can/error_frame.hpp"
#include "can/trace_error.hpp"

namespace {

using hil::can::Frame;
using hil::can::TimedFrame;

struct Slot {
  std::uint32_t id;
  int period_cycles;  // in 10 ms cycles
};

// One 10 ms cycle's periodic traffic (standard identifiers, lower = higher priority).
constexpr std::array<Slot, 25> kSchedule{{
    {0x101, 1}, {0x102, 1}, {0x103, 1}, {0x104, 1},  // wheel speed commands
    {0x111, 1}, {0x112, 1}, {0x113, 1}, {0x114, 1},  // wheel status
    {0x120, 1},                                      // IMU motion
    {0x130, 2}, {0x150, 2},                          // laser obstacles, RF guide wire
    {0x140, 5},                                      // ultrasonic range
    {0x160, 10},                                     // battery
    {0x300, 10}, {0x301, 10},                        // map building
    {0x701, 10}, {0x702, 10}, {0x703, 10}, {0x704, 10},  // heartbeats, nodes 1..8
    {0x705, 10}, {0x706, 10}, {0x707, 10}, {0x708, 10},
    {0x200, 0}, {0x201, 0},                          // task messages (events)
}};

int generate(const std::string& out, std::uint64_t lines, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  hil::can::CandumpWriter writer(out);
  hil::can::TimeNs t = 1765623600LL * 1'000'000'000LL;
  std::uint64_t written = 0;
  std::uint64_t cycle = 0;
  std::array<std::uint8_t, 8> bytes{};
  auto emit = [&](const Frame& f) {
    if (written == lines) return;
    // ~1 ms per frame at 125 kbit/s, with microsecond jitter.
    t += 1'000'000 + static_cast<hil::can::TimeNs>(rng() % 80) * 1000;
    writer.write(TimedFrame{t, f}, "can0");
    ++written;
  };
  const auto start = std::chrono::steady_clock::now();
  while (written < lines) {
    for (const auto& slot : kSchedule) {
      const bool due = slot.period_cycles == 0 ? rng() % 50 == 0 : cycle % slot.period_cycles == 0;
      if (!due) continue;
      const std::uint64_t r = rng();
      for (std::size_t i = 0; i < 8; ++i) bytes[i] = static_cast<std::uint8_t>(r >> (8 * i));
      emit(Frame::make_data(slot.id, bytes));
    }
    const std::uint64_t r = rng();
    if (r % 20 == 0) {  // diagnostics on extended identifiers
      emit(Frame::make_data(0x18DA01F1, std::span(bytes.data(), 1 + (r >> 8) % 8), true));
    }
    if (r % 97 == 0) emit(Frame::make_remote(0x120, 8));
    if (r % 211 == 0) emit(Frame::make_remote(0x18FF0000, 0, true));
    if (r % 503 == 0) {
      hil::can::ErrorInfo e;
      e.error_class = CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT;
      e.protocol_type = CAN_ERR_PROT_STUFF;
      e.protocol_location = CAN_ERR_PROT_LOC_DATA;
      e.tx_error_count = static_cast<std::uint8_t>((r >> 16) % 128);
      emit(e.to_frame());
    }
    ++cycle;
  }
  writer.commit();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  fmt::print("generate: {} lines (seed {}) in {:.2f} s: {:.1f} Mlines/s written to {}\n", written,
             seed, s, static_cast<double>(written) / s / 1e6, out);
  return 0;
}

int read(const std::string& path, int repeat, std::size_t buffer_bytes) {
  std::vector<double> wall, cpu;
  std::uint64_t frames = 0;
  for (int i = 0; i < repeat; ++i) {
    const double start = hil::bench::wall_s();
    const double cpu_start = hil::bench::process_cpu_s();
    hil::can::CandumpReadOptions options;
    options.buffer_bytes = buffer_bytes;
    hil::can::CandumpReader reader(path, options);
    TimedFrame tf;
    std::uint64_t n = 0;
    std::uint64_t checksum = 0;  // keeps the loop from being optimized away
    while (reader.next(tf)) {
      ++n;
      checksum += tf.frame.id + tf.frame.data[0] + static_cast<std::uint64_t>(tf.time_ns);
    }
    wall.push_back(hil::bench::wall_s() - start);
    cpu.push_back(hil::bench::process_cpu_s() - cpu_start);
    fmt::print("read {}: {} frames in {:.3f} s ({:.3f} s CPU): {:.1f} Mframes/s (checksum {:x})\n",
               i + 1, n, wall.back(), cpu.back(), static_cast<double>(n) / wall.back() / 1e6, checksum);
    frames = n;
  }
  const auto n = static_cast<double>(frames) / 1e6;
  const hil::bench::Stats w = hil::bench::rates_of(wall, n);
  fmt::print("Mframes per CPU second: {}\n", hil::bench::describe(hil::bench::rates_of(cpu, n), "%.1f"));
  fmt::print("Mframes per wall second: {}\n", hil::bench::describe(w, "%.1f"));
  fmt::print("can-parse: {:.1f} Mframes/s\n", w.median);
  return frames > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"can-parse benchmark: generate a candump log, time CandumpReader over it"};
  app.require_subcommand(1);
  std::string out;
  std::uint64_t lines = 10'000'000;
  std::uint64_t seed = 1;
  auto* gen = app.add_subcommand("generate", "write a seeded candump log");
  gen->add_option("--out", out, "output file")->required();
  gen->add_option("--lines", lines, "number of frame lines")->capture_default_str();
  gen->add_option("--seed", seed, "random seed")->capture_default_str();
  std::string in;
  int repeat = 5;
  std::size_t buffer_bytes = std::size_t{1} << 20;
  auto* rd = app.add_subcommand("read", "time CandumpReader over a log; prints the median rate last");
  rd->add_option("file", in, "candump log")->required()->check(CLI::ExistingFile);
  rd->add_option("--repeat", repeat, "timed passes (median, min and max reported)")->capture_default_str()
      ->check(CLI::Range(hil::bench::kMinRuns, 100));
  rd->add_option("--buffer", buffer_bytes, "read buffer in bytes")->capture_default_str()
      ->check(CLI::Range(std::size_t{4096}, std::size_t{1} << 30));
  CLI11_PARSE(app, argc, argv);
  try {
    if (*gen) return generate(out, lines, seed);
    return read(in, repeat, buffer_bytes);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "can_parse_bench: %s\n", e.what());
    return 1;
  }
}
