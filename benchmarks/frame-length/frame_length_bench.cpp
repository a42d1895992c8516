// Throughput of the exact frame length (frame_bits_exact) over random frames of every
// kind, against the bit-by-bit reference encoder. Prints ns/frame for both and, last,
// "frame-length: VALUE Mframes/s" for the fast path. Times are the thread's CPU time
// (CLOCK_THREAD_CPUTIME_ID), so that a machine shared with other jobs does not halve the
// figure; the wall-clock figure is printed beside it.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/bench_stats.hpp"
#include "common/length_passes.hpp"

#include "can/bitstuff.hpp"
#include "can/frame_length.hpp"

namespace {

using hil::can::Frame;

std::vector<Frame> make_frames(std::size_t count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Frame> frames;
  frames.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint64_t r = rng();
    const bool extended = (r & 1U) != 0;
    const auto dlc = static_cast<std::uint8_t>((r >> 1) % 9);
    const auto id = static_cast<std::uint32_t>(r >> 8) &
                    (extended ? hil::can::kMaxExtendedId : hil::can::kMaxStandardId);
    if (((r >> 5) & 7U) == 0) {
      frames.push_back(Frame::make_remote(id, dlc, extended));
      continue;
    }
    std::array<std::uint8_t, 8> bytes{};
    const std::uint64_t d = rng();
    for (int b = 0; b < dlc; ++b) bytes[b] = static_cast<std::uint8_t>(d >> (8 * b));
    frames.push_back(Frame::make_data(id, std::span<const std::uint8_t>(bytes.data(), dlc), extended));
  }
  return frames;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Measures frame_bits_exact() throughput over random CAN frames"};
  std::size_t count = 4'000'000;
  int repeats = hil::bench::kMinRuns;
  std::uint64_t seed = 1;
  app.add_option("--frames", count, "frames per pass")->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "passes (median, min and max reported)")->check(CLI::Range(hil::bench::kMinRuns, 1000));
  app.add_option("--seed", seed, "seed of the frame generator");
  CLI11_PARSE(app, argc, argv);

  const std::vector<Frame> frames = make_frames(count, seed);
  long sink = 0;
  const hil::bench::LengthPasses fast = hil::bench::time_length_passes(
      frames, repeats, [](const Frame& f) { return hil::can::frame_bits_exact(f); }, sink);
  const std::vector<Frame> sample(frames.begin(), frames.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(count, 200'000)));
  const hil::bench::LengthPasses reference = hil::bench::time_length_passes(
      sample, hil::bench::kMinRuns, [](const Frame& f) { return hil::can::encode_frame(f).stuffed_size + 13; }, sink);
  std::printf("frames per pass: %zu, passes: %d, checksum %ld\n", count, repeats, sink);
  std::printf("reference encode_frame (%zu frames), ns/frame CPU: %s\n", sample.size(), hil::bench::describe(reference.cpu_ns, "%.1f").c_str());
  std::printf("frame_bits_exact, ns/frame CPU: %s\n", hil::bench::describe(fast.cpu_ns, "%.1f").c_str());
  std::printf("frame_bits_exact, ns/frame wall: %s\n", hil::bench::describe(fast.wall_ns, "%.1f").c_str());
  std::printf("frame-length: %.1f Mframes/s\n", 1e3 / fast.cpu_ns.median);
  return 0;
}
