// analyzer benchmark: writes a seeded candump log of AGV-like traffic, then times the
// analyzer's whole pass over it (candump parsing, exact frame lengths, bus load in three
// modes over 10 ms / 100 ms / 1 s windows, per-ID periods, jitter, missed/late against the
// nominal cycles, estimated latency histograms, error classes and states).
//
//   analyzer_bench generate --out FILE [--frames N] [--seed S]
//   analyzer_bench run FILE [--repeat R]
//
// The traffic: 20 periodic identifiers (5 ms .. 1 s cycles, each release jittered by up to
// 5 % of its cycle), random payload lengths and bytes, 1 % remote frames, 2 % extended
// diagnostics, one error frame in 10 000.

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <ctime>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <linux/can/error.h>

#include "analyzer/inputs.hpp"
#include "common/analyzer_passes.hpp"
#include "common/bench_stats.hpp"
#include "common/periodic_log.hpp"
#include "analyzer/metrics.hpp"
#include "can/candump.hpp"
#include "can/error_frame.hpp"
#include "can/trace_error.hpp"

namespace {

using hil::can::TimeNs;

struct Stream {
  std::uint32_t id;
  TimeNs cycle_ns;
};

constexpr TimeNs kMs = 1'000'000;
const std::array<Stream, 20> kStreams{{
    {0x041, 5 * kMs},   {0x042, 5 * kMs},   {0x043, 5 * kMs},   {0x044, 5 * kMs},
    {0x061, 10 * kMs},  {0x062, 10 * kMs},  {0x063, 10 * kMs},  {0x064, 10 * kMs},
    {0x080, 10 * kMs},  {0x081, 20 * kMs},  {0x0A0, 20 * kMs},  {0x0A8, 50 * kMs},
    {0x0C0, 20 * kMs},  {0x0C8, 100 * kMs}, {0x101, 200 * kMs}, {0x102, 200 * kMs},
    {0x103, 200 * kMs}, {0x104, 200 * kMs}, {0x300, 100 * kMs}, {0x7F0, 1000 * kMs},
}};
// 8-byte frames at these cycles load a 125 kbit/s bus to about 60 %: realistic and dense.

int generate(const std::string& out, std::uint64_t frames, std::uint64_t seed) {
  std::vector<TimeNs> cycles;
  for (const Stream& s : kStreams) cycles.push_back(s.cycle_ns);
  std::uniform_int_distribution<int> percent(0, 9999), length(0, 8), byte(0, 255);
  std::array<std::uint8_t, 8> data{};
  const auto make = [&](std::size_t i, std::mt19937_64& rng) {
    const Stream& s = kStreams[i];
    const int p = percent(rng);
    if (p == 0) {
      hil::can::ErrorInfo info;
      info.error_class = CAN_ERR_PROT | CAN_ERR_BUSERROR;
      info.protocol_type = CAN_ERR_PROT_STUFF;
      return info.to_frame();
    }
    if (p < 100) return hil::can::Frame::make_remote(s.id, static_cast<std::uint8_t>(length(rng)));
    const int n_bytes = length(rng);
    for (int k = 0; k < n_bytes; ++k) data[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(byte(rng));
    const std::span<const std::uint8_t> payload(data.data(), static_cast<std::size_t>(n_bytes));
    return p < 300 ? hil::can::Frame::make_data(0x18DA0000U | s.id, payload, true)
                   : hil::can::Frame::make_data(s.id, payload);
  };
  // A frame ends about one frame time (~1 ms at 125 kbit/s) after it starts; frames queued
  // while the bus is busy go back-to-back.
  hil::bench::write_periodic_log(out, frames, seed, cycles, 24'000, make,
                                 [](const hil::can::Frame&) { return TimeNs{1'000'000}; });
  return 0;
}

int run(const std::string& path, int runs) {
  using hil::bench::describe;
  std::vector<double> metrics_cpu;
  const hil::bench::AnalyzerPasses passes = hil::bench::time_analyzer_passes(
      path, runs, hil::analyzer::MetricsConfig{},
      [](hil::analyzer::MetricsEngine& engine) {
        for (const Stream& s : kStreams) engine.set_cycle_time(s.id, false, s.cycle_ns);
      },
      [](const hil::analyzer::Metrics& m) {
        std::printf("checked: %llu frames, %llu error frames, %zu identifiers, mean load %.1f %%\n",
                    static_cast<unsigned long long>(m.bus.frames), static_cast<unsigned long long>(m.bus.error_frames),
                    m.ids.size(), m.bus.load_mean * 100);
      });
  const std::uint64_t frames = passes.frames;
  // The metrics alone, over up to 2 million records held in memory.
  std::vector<hil::analyzer::Record> records;
  {
    hil::analyzer::CandumpSource source(path);
    hil::analyzer::Record rec;
    while (records.size() < 2'000'000 && source.next(rec)) records.push_back(rec);
  }
  for (int r = 0; r < runs; ++r) {
    const double cpu = hil::bench::thread_cpu_s();
    hil::analyzer::MetricsEngine engine;
    for (const Stream& s : kStreams) engine.set_cycle_time(s.id, false, s.cycle_ns);
    for (const auto& rec : records) engine.add(rec);
    const hil::analyzer::Metrics m = engine.finish();
    metrics_cpu.push_back(hil::bench::thread_cpu_s() - cpu);
    if (m.bus.frames == 0) std::printf("no frames\n");
  }
  const auto n = static_cast<double>(frames);
  std::printf("parse only, Mframes/CPU s: %s\n", describe(hil::bench::rates_of(passes.parse_cpu, n / 1e6), "%.2f").c_str());
  std::printf("metrics only (%zu records in memory), Mframes/CPU s: %s\n", records.size(),
              describe(hil::bench::rates_of(metrics_cpu, static_cast<double>(records.size()) / 1e6), "%.2f").c_str());
  std::printf("parse + metrics, Mframes/wall s: %s\n", describe(hil::bench::rates_of(passes.all_wall, n / 1e6), "%.2f").c_str());
  const hil::bench::Stats all = hil::bench::rates_of(passes.all_cpu, n / 1e6);
  std::printf("parse + metrics, Mframes/CPU s: %s\n", describe(all, "%.2f").c_str());
  std::printf("analyzer rate: %.3f Mframes/s\n", all.median);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"analyzer benchmark: generate a candump log, time parse + every metric"};
  app.require_subcommand(1);
  std::string out, file;
  std::uint64_t frames = 10'000'000, seed = 1;
  int runs = hil::bench::kMinRuns;
  auto* gen = app.add_subcommand("generate", "write a seeded candump log");
  gen->add_option("--out", out, "log file")->required();
  gen->add_option("--frames", frames, "number of frames")->capture_default_str();
  gen->add_option("--seed", seed, "random seed")->capture_default_str();
  auto* runc = app.add_subcommand("run", "time the analyzer over a log");
  runc->add_option("file", file, "candump log")->required()->check(CLI::ExistingFile);
  runc->add_option("--runs", runs, "timed runs (median, min and max reported)")
      ->capture_default_str()
      ->check(CLI::Range(hil::bench::kMinRuns, 100));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "analyzer_bench: %s\n", e.what());
    return 1;
  }
  try {
    if (gen->parsed()) return generate(out, frames, seed);
    return run(file, runs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "analyzer_bench: %s\n", e.what());
    return 1;
  }
}
