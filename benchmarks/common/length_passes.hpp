#pragma once
// The timed passes of the frame-length benchmarks (frame-length, frame-length-fd): a
// function of a frame run over a vector of frames, `runs` times, in ns per frame on the
// calling thread's CPU clock (so that a machine shared with other jobs does not halve the
// figure) and on the wall clock.

#include <vector>

#include "can/frame.hpp"
#include "common/bench_stats.hpp"

namespace hil::bench {

struct LengthPasses {
  Stats cpu_ns;   // per frame, thread CPU time
  Stats wall_ns;  // per frame, wall clock
};

/// `bits(frame)` is summed into `sink`, so that no pass can be optimised away.
template <class F>
LengthPasses time_length_passes(const std::vector<can::Frame>& frames, int runs, F&& bits, long& sink) {
  std::vector<double> cpu, wall;
  const auto n = static_cast<double>(frames.size());
  for (int r = 0; r < runs; ++r) {
    const double c0 = thread_cpu_s();
    const double t0 = wall_s();
    long sum = 0;
    for (const can::Frame& f : frames) sum += bits(f);
    const double t1 = wall_s();
    const double c1 = thread_cpu_s();
    sink += sum;
    cpu.push_back((c1 - c0) * 1e9 / n);
    wall.push_back((t1 - t0) * 1e9 / n);
  }
  return {stats_of(cpu), stats_of(wall)};
}

}  // namespace hil::bench
