#pragma once
// The seeded traffic of the analyzer benchmarks (analyzer, analyzer-fd): periodic streams,
// each release jittered by up to 5 % of its cycle, frames that find the bus busy queued
// back-to-back, written as a candump log. The caller says what each stream sends and how
// long a frame holds the bus; the schedule and its draws from the one generator are here.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <queue>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "can/candump.hpp"
#include "can/frame.hpp"

namespace hil::bench {

/// Writes `frames` frames of streams with cycle times `cycles_ns` to candump log `out`
/// (interface can0). Stream i is first released at a random point of its first cycle;
/// each next release is one cycle later, less 2.5 %, plus up to 5 % of jitter. For each
/// frame `make(stream, rng)` gives the frame (drawing what it needs from `rng` after the
/// schedule's draws), `busy_ns(frame)` how long it holds the bus up to its end; the bus is
/// free `gap_ns` after that end. The record's time is the end of the frame.
inline void write_periodic_log(const std::string& out, std::uint64_t frames, std::uint64_t seed,
                               const std::vector<can::TimeNs>& cycles_ns, can::TimeNs gap_ns,
                               const std::function<can::Frame(std::size_t, std::mt19937_64&)>& make,
                               const std::function<can::TimeNs(const can::Frame&)>& busy_ns) {
  std::mt19937_64 rng(seed);
  can::CandumpWriter writer(out);
  const can::TimeNs t0 = 1765623600LL * 1'000'000'000LL;
  using Due = std::pair<can::TimeNs, std::size_t>;
  std::priority_queue<Due, std::vector<Due>, std::greater<>> due;
  for (std::size_t i = 0; i < cycles_ns.size(); ++i)
    due.push({t0 + static_cast<can::TimeNs>(rng() % static_cast<std::uint64_t>(cycles_ns[i])), i});
  can::TimeNs bus_free = t0;
  for (std::uint64_t n = 0; n < frames; ++n) {
    auto [release, i] = due.top();
    due.pop();
    const can::TimeNs cycle = cycles_ns[i];
    const auto jitter = static_cast<can::TimeNs>(rng() % static_cast<std::uint64_t>(cycle / 20 + 1));
    due.push({release + cycle - cycle / 40 + jitter, i});
    can::TimedFrame tf;
    tf.frame = make(i, rng);
    const can::TimeNs start = std::max(release, bus_free);
    tf.time_ns = start + busy_ns(tf.frame);
    bus_free = tf.time_ns + gap_ns;
    writer.write(tf, "can0");
  }
  writer.commit();
  std::printf("wrote %llu frames to %s\n", static_cast<unsigned long long>(frames), out.c_str());
}

}  // namespace hil::bench
