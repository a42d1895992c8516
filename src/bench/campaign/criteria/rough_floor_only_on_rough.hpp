#pragma once
// The measurement of the criterion rough_floor_only_on_rough
// (criteria/rough_floor_only_on_rough.cpp), on its own so tests can give it frames and
// ground truth: the times node 5 raised RoughFloor with no wheel on rough floor.

#include <cstdint>
#include <vector>

#include "bench/campaign/run/recorder.hpp"

namespace hil::bench::criteria {

/// A rise of RoughFloor is judged against the ground truth of this long before it: the
/// detector's window (0.4 s of samples, bench/nodes/rough_detector.hpp) and up to four
/// IMU_MOTION periods (25 ms) until the flag is on the bus.
inline constexpr std::int64_t kRoughLookbackNs = 500'000'000;
/// IMU_MOTION frames with RoughFloor=1 this close together are one stretch of the flag.
inline constexpr std::int64_t kRoughGapNs = 100'000'000;

struct FalseRough {
  int rises = 0;             // stretches of RoughFloor=1
  int false_rises = 0;       // ... that began with no wheel on rough floor in the lookback
  std::int64_t first_false_ns = -1;
};

/// `rough_frames`: end times of IMU_MOTION frames with RoughFloor=1, in order; `truth`:
/// the plant's ground truth in time order (every 10 ms).
FalseRough measure_false_rough(const std::vector<std::int64_t>& rough_frames, const std::vector<run::Truth>& truth);

}  // namespace hil::bench::criteria
