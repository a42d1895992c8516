// analyzer-fd benchmark: writes a seeded candump log of CAN FD traffic, then times the
// analyzer's whole pass over it (candump parsing of '##' lines, exact ISO CAN FD lengths
// per phase, bus load in three modes over 10 ms / 100 ms / 1 s windows with the data phase
// at 2 Mbit/s, per-ID periods, jitter, missed/late against the nominal cycles, estimated
// latency histograms, error classes).
//
//   analyzer_fd_bench generate --out FILE [--frames N] [--seed S]
//   analyzer_fd_bench run FILE [--runs R]     (R >= 5: median, min and max)
//
// The traffic: 24 periodic identifiers (1 ms .. 100 ms, each release jittered by up to 5 %
// of its cycle), each with its own FD length (8 to 64 bytes) and BRS on all but four, four
// classical identifiers, 2 % extended, random bytes, one error frame in 10 000. Frame
// times come from the exact lengths at 500 kbit/s nominal and 2 Mbit/s data.

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <exception>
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
#include "can/fd_length.hpp"

namespace {

using hil::can::TimeNs;


constexpr TimeNs kMs = 1'000'000;
constexpr std::int64_t kBitrate = 500'000;
constexpr std::int64_t kDataBitrate = 2'000'000;

struct Stream {
  std::uint32_t id;
  TimeNs cycle_ns;
  std::uint8_t bytes;  // 0..8 for classical streams
  bool fd;
  bool brs;
};

const std::array<Stream, 28> kStreams{{
    {0x010, 1 * kMs, 8, true, true},     {0x011, 2 * kMs, 12, true, true},
    {0x012, 2 * kMs, 16, true, true},    {0x013, 5 * kMs, 20, true, true},
    {0x020, 5 * kMs, 24, true, true},    {0x021, 5 * kMs, 32, true, true},
    {0x022, 10 * kMs, 48, true, true},   {0x023, 10 * kMs, 64, true, true},
    {0x030, 10 * kMs, 64, true, true},   {0x031, 10 * kMs, 8, true, false},
    {0x040, 20 * kMs, 12, true, true},   {0x041, 20 * kMs, 16, true, true},
    {0x042, 20 * kMs, 32, true, true},   {0x043, 20 * kMs, 48, true, false},
    {0x050, 50 * kMs, 64, true, true},   {0x051, 50 * kMs, 24, true, true},
    {0x060, 50 * kMs, 20, true, true},   {0x061, 50 * kMs, 8, true, true},
    {0x070, 100 * kMs, 64, true, true},  {0x071, 100 * kMs, 64, true, false},
    {0x080, 100 * kMs, 32, true, true},  {0x081, 100 * kMs, 16, true, true},
    {0x090, 100 * kMs, 12, true, false}, {0x091, 100 * kMs, 48, true, true},
    {0x100, 10 * kMs, 8, false, false},  {0x101, 20 * kMs, 8, false, false},
    {0x102, 50 * kMs, 4, false, false},  {0x103, 100 * kMs, 2, false, false},
}};

TimeNs frame_ns(const hil::can::Frame& f) {
  const hil::can::PhaseBits b = hil::can::frame_phase_bits(f, hil::can::LengthMode::exact);
  return (b.nominal - 3) * (1'000'000'000 / kBitrate) + b.data * (1'000'000'000 / kDataBitrate);
}

int generate(const std::string& out, std::uint64_t frames, std::uint64_t seed) {
  std::vector<TimeNs> cycles;
  for (const Stream& s : kStreams) cycles.push_back(s.cycle_ns);
  std::array<std::uint8_t, 64> data{};
  const auto make = [&](std::size_t i, std::mt19937_64& rng) {
    const Stream& s = kStreams[i];
    const std::uint64_t p = rng() % 10'000;
    for (std::size_t k = 0; k < s.bytes; k += 8) {
      const std::uint64_t d = rng();
      for (std::size_t b = 0; b < 8 && k + b < s.bytes; ++b) data[k + b] = static_cast<std::uint8_t>(d >> (8 * b));
    }
    const std::span<const std::uint8_t> payload(data.data(), s.bytes);
    if (p == 0) {
      hil::can::ErrorInfo info;
      info.error_class = CAN_ERR_PROT | CAN_ERR_BUSERROR;
      info.protocol_type = CAN_ERR_PROT_STUFF;
      return info.to_frame();
    }
    if (p < 200)
      return s.fd ? hil::can::Frame::make_fd(0x18DA0000U | s.id, payload, true, s.brs)
                  : hil::can::Frame::make_data(0x18DA0000U | s.id, payload, true);
    return s.fd ? hil::can::Frame::make_fd(s.id, payload, false, s.brs) : hil::can::Frame::make_data(s.id, payload);
  };
  // The bus is free an intermission (6 us at 500 kbit/s) after a frame's end.
  hil::bench::write_periodic_log(out, frames, seed, cycles, 6'000, make, [](const hil::can::Frame& f) {
    return f.is_error() ? TimeNs{40'000} : frame_ns(f);
  });
  return 0;
}

hil::analyzer::MetricsConfig fd_config() {
  hil::analyzer::MetricsConfig config;
  config.bitrate_bps = kBitrate;
  config.data_bitrate_bps = kDataBitrate;
  return config;
}

int run(const std::string& path, int runs) {
  const hil::bench::AnalyzerPasses passes = hil::bench::time_analyzer_passes(
      path, runs, fd_config(),
      [](hil::analyzer::MetricsEngine& engine) {
        for (const Stream& s : kStreams) engine.set_cycle_time(s.id, false, s.cycle_ns);
      },
      [](const hil::analyzer::Metrics& m) {
        std::printf("checked: %llu frames (%llu CAN FD, %llu with BRS), %llu error frames, %zu identifiers, "
                    "mean load %.1f %%, bits nominal %llu + data %llu\n",
                    static_cast<unsigned long long>(m.bus.frames), static_cast<unsigned long long>(m.bus.fd_frames),
                    static_cast<unsigned long long>(m.bus.brs_frames),
                    static_cast<unsigned long long>(m.bus.error_frames), m.ids.size(), m.bus.load_mean * 100,
                    static_cast<unsigned long long>(m.bus.bits_nominal),
                    static_cast<unsigned long long>(m.bus.bits_data));
      });
  const std::uint64_t frames = passes.frames;
  using hil::bench::describe;
  const auto n = static_cast<double>(frames) / 1e6;
  std::printf("parse only, Mframes/CPU s: %s\n", describe(hil::bench::rates_of(passes.parse_cpu, n), "%.2f").c_str());
  const hil::bench::Stats all = hil::bench::rates_of(passes.all_cpu, n);
  std::printf("parse + metrics, Mframes/CPU s: %s\n", describe(all, "%.3f").c_str());
  std::printf("analyzer-fd rate: %.3f Mframes/s\n", all.median);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"analyzer-fd benchmark: generate a CAN FD candump log, time parse + every metric"};
  app.require_subcommand(1);
  std::string out, file;
  std::uint64_t frames = 10'000'000, seed = 1;
  int runs = 5;
  auto* gen = app.add_subcommand("generate", "write a seeded CAN FD candump log");
  gen->add_option("--out", out, "log file")->required();
  gen->add_option("--frames", frames, "number of frames")->capture_default_str();
  gen->add_option("--seed", seed, "random seed")->capture_default_str();
  auto* runc = app.add_subcommand("run", "time the analyzer over a log");
  runc->add_option("file", file, "candump log")->required()->check(CLI::ExistingFile);
  runc->add_option("--runs", runs, "timed runs (median, min and max)")->capture_default_str()->check(CLI::Range(5, 100));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "analyzer_fd_bench: %s\n", e.what());
    return 1;
  }
  try {
    if (gen->parsed()) return generate(out, frames, seed);
    return run(file, runs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "analyzer_fd_bench: %s\n", e.what());
    return 1;
  }
}
