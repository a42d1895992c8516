// Throughput of the exact CAN FD frame length per phase (fd_frame_bits_exact) over random
// FD frames of every DLC, base and extended, with and without BRS, against the bit-by-bit
// reference encoder (encode_fd_frame). Runs `--runs` timed passes (at least 5) and prints
// the median with min and max; the last line is "frame-length-fd: VALUE Mframes/s" (the
// median). Times are the thread's CPU time (CLOCK_THREAD_CPUTIME_ID), so that a machine
// shared with other jobs does not halve the figure; wall clock is printed beside it.
// No peer computes exact CAN FD lengths (canbusload's FD path is an approximation, inside
// its own program), so there is no ratio.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/bench_stats.hpp"
#include "common/length_passes.hpp"

#include "can/fd_bitstream.hpp"
#include "can/fd_length.hpp"

namespace {

using hil::can::Frame;

std::vector<Frame> make_frames(std::size_t count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Frame> frames;
  frames.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint64_t r = rng();
    const bool extended = (r & 1U) != 0;
    const auto dlc = static_cast<std::uint8_t>((r >> 1) & 0xFU);
    const auto id = static_cast<std::uint32_t>(r >> 8) &
                    (extended ? hil::can::kMaxExtendedId : hil::can::kMaxStandardId);
    std::array<std::uint8_t, 64> bytes{};
    for (std::size_t b = 0; b < bytes.size(); b += 8) {
      const std::uint64_t d = rng();
      for (std::size_t k = 0; k < 8; ++k) bytes[b + k] = static_cast<std::uint8_t>(d >> (8 * k));
    }
    frames.push_back(Frame::make_fd(
        id, std::span<const std::uint8_t>(bytes.data(), hil::can::fd_dlc_to_length(dlc)), extended,
        (r & 0x20U) != 0, (r & 0x40U) != 0));
  }
  return frames;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Measures fd_frame_bits_exact() throughput over random CAN FD frames"};
  std::size_t count = 2'000'000;
  int runs = 5;
  std::uint64_t seed = 1;
  app.add_option("--frames", count, "frames per pass")->check(CLI::PositiveNumber);
  app.add_option("--runs", runs, "timed passes (median, min and max reported)")->check(CLI::Range(hil::bench::kMinRuns, 1000));
  app.add_option("--seed", seed, "seed of the frame generator");
  CLI11_PARSE(app, argc, argv);

  const std::vector<Frame> frames = make_frames(count, seed);
  long sink = 0;
  const auto fast = hil::bench::time_length_passes(frames, runs, [](const Frame& f) { return hil::can::fd_frame_bits_exact(f).total(); }, sink);
  const std::vector<Frame> sample(frames.begin(), frames.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(count, 200'000)));
  const auto reference = hil::bench::time_length_passes(sample, 5, [](const Frame& f) { return hil::can::encode_fd_frame(f).total_bits(); }, sink);
  std::printf("frames per pass: %zu, runs: %d, checksum %ld\n", count, runs, sink);
  std::printf("reference encode_fd_frame (%zu frames), ns/frame CPU: %s\n", sample.size(),
              hil::bench::describe(reference.cpu_ns, "%.1f").c_str());
  std::printf("fd_frame_bits_exact, ns/frame CPU: %s\n", hil::bench::describe(fast.cpu_ns, "%.1f").c_str());
  std::printf("fd_frame_bits_exact, ns/frame wall: %s\n", hil::bench::describe(fast.wall_ns, "%.1f").c_str());
  std::printf("frame-length-fd: %.1f Mframes/s\n", 1e3 / fast.cpu_ns.median);
  return 0;
}
