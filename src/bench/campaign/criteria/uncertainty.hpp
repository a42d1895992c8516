#pragma once
// The uncertainty U of the timing criteria from the host's measured timing error
// (ScenarioResult::host, docs/verdicts.md). Pure functions: the tests give them a host's
// delays directly.
//
// Model: a frame of an external node is stamped late by d_i >= 0 (the firmware process
// kept waiting on a run queue, the bench late to read its socket). In each 100 ms slice j
// the bench measures D_j = the firmware's growth of run-queue wait + the larger of the
// bench's latest event and the largest delay from a frame's kernel arrival stamp to the
// bench's stamp (slice_delay_ms); every d_i of the slice lies in [0, D_j].
//  - Period std-dev (jitter_max): a period is T_i + d_i - d_{i-1}. Taking d_i uniform on
//    [0, D_j], d_i - d_{i-1} has standard deviation D_j / sqrt(6); over the run the host's
//    share of the measured std-dev is u = sqrt(mean(D_j^2) / 6) = D_rms / sqrt(6), and the
//    measured std-dev exceeds the firmware's own by at most u (root-sum-square of
//    independent parts). U = k u with k = 2.
//  - Mean period (cycle_time): the mean of N periods is (t_N - t_0) / N; its error is
//    (d_N - d_0) / N, within +-D_max / N. U = 100 D_max / (N C) percent of the cycle C
//    (a bound: no coverage factor).
//  - Emulated nodes run in the bench's own time: U = 0.

#include <algorithm>
#include <cmath>

#include "bench/campaign/results.hpp"

namespace hil::bench::criteria::uncertainty {

inline constexpr double kCoverage = 2.0;  // k of the jitter's expanded uncertainty

/// D_j of one slice, ms, from what the bench measured in it: the firmware's run-queue
/// wait, the bench's latest event against the wall clock, and the largest delay between
/// a frame's socket arrival (kernel stamp) and the bench's stamp. The arrival delay is
/// measured per read; TCP stamps a read with its latest segment, so an earlier frame of
/// the same read waited longer, by at most the time the bench was busy elsewhere, which
/// its lateness bounds: the larger of the two covers both.
inline double slice_delay_ms(double fw_wait_ms, double bench_late_ms, double stamp_delay_ms) {
  return fw_wait_ms + std::max(bench_late_ms, stamp_delay_ms);
}

/// U of a period standard deviation, ms.
inline double jitter_ms(const HostTiming& h) { return h.slices ? kCoverage * h.delay_rms_ms / std::sqrt(6.0) : 0.0; }

/// U of a mean period's deviation from its cycle `cycle_ms` over `periods`, percent.
inline double cycle_pct(const HostTiming& h, long periods, double cycle_ms) {
  if (!h.slices || periods <= 0 || cycle_ms <= 0) return 0.0;
  return 100.0 * h.delay_max_ms / (static_cast<double>(periods) * cycle_ms);
}

}  // namespace hil::bench::criteria::uncertainty
