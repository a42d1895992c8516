#pragma once
// The uncertainty U of the timing criteria from the host's measured timing error
// (ScenarioResult::host, docs/verdicts.md). Pure functions: the tests give them a host's
// delays directly.
//
// Model: a frame of an external node is stamped late by d_i >= 0 (the firmware's timer
// woke late, the firmware process kept waiting on a run queue, the bench late to read its
// socket). In each 100 ms slice j the bench measures D_j = the firmware's growth of
// run-queue wait + the host's timer wake-up latency (the largest lateness of the bench's
// own timed sleeps: schedstat counts no wait before a timer fires) + the larger of the
// bench's latest event and the largest delay from a frame's kernel arrival stamp to the
// bench's stamp (slice_delay_ms); every d_i of the slice lies in [0, D_j].
//  - Period std-dev (jitter_max): a period is T_i + d_i - d_{i-1}. The host's share of the
//    measured variance is var(d_i - d_{i-1}) <= E[(d_i - d_{i-1})^2] <= 2 E[d^2] (both d are
//    >= 0), whatever the delays' distribution (bursty loads are far from uniform); with the
//    slices' mean(D_j^2) for E[d^2], the measured std-dev exceeds the firmware's own by at
//    most U = sqrt(2) D_rms (a bound: no coverage factor). An earlier model took d uniform
//    on [0, D_j] (U = 2 D_rms / sqrt 6) and let a good build FAIL under bursty load.
//  - Mean period (cycle_time): the mean of N periods is (t_N - t_0) / N; its error is
//    (d_N - d_0) / N, within +-D_max / N. U = 100 D_max / (N C) percent of the cycle C
//    (a bound: no coverage factor).
//  - Gap between two frames (heartbeats_present): each stamp is late by d in [0, D_max],
//    so a gap is off by at most D_max. U = D_max (a bound).
//  - The control loop through an outside node (goal_reached, min_obstacle_clearance,
//    no_collision): its motor commands reach the plant late by up to D_max and what it
//    senses reaches the supervisor late by up to D_max, so the vehicle's motion lags the
//    firmware's own by at most L = 2 D_max. An arrival time is off by at most L (U = L);
//    a distance by at most the distance covered in L at the run's top speed (U = v_max L).
//    The model holds while L <= kLoopLagToleranceS (one supervise cycle each way); beyond
//    it a FAIL of these criteria is INCONCLUSIVE (a validity bound).
//    A contact (no_collision) counts no distance: it is judged by a validity bound, the
//    run's lag distance v_max L must stay below kContactToleranceM or a contact is
//    inconclusive (the lagging stop may have made it).
//  - Emulated nodes run in the bench's own time: U = 0; a scenario without a node played
//    outside the bench has U = 0 for every criterion (the host's delay only paces the run).

#include <algorithm>
#include <cmath>

#include "bench/campaign/results.hpp"

namespace hil::bench::criteria::uncertainty {

/// D_j of one slice, ms, from what the bench measured in it: the firmware's run-queue
/// wait; the host's timer wake-up latency (the largest lateness of the bench's timed
/// sleeps in the slice: a firmware waiting on a timer is not on a run queue until the
/// timer fires, so its run-queue wait misses how late that was; the bench's sleeps feel
/// the same timers, and their lateness holds the bench's own run-queue wait too, an over-
/// bound); the bench's latest event against the wall clock; and the largest delay between
/// a frame's socket arrival (kernel stamp) and the bench's stamp. The arrival delay is
/// measured per read; TCP stamps a read with its latest segment, so an earlier frame of
/// the same read waited longer, by at most the time the bench was busy elsewhere, which
/// its lateness bounds: the larger of the two covers both. The bench's lateness no longer
/// holds the timer's latency once the pacer spins to its deadlines (the hybrid wait,
/// io/realtime.hpp): the wake-up latency is its own term.
inline double slice_delay_ms(double fw_wait_ms, double timer_wake_ms, double bench_late_ms, double stamp_delay_ms) {
  return fw_wait_ms + timer_wake_ms + std::max(bench_late_ms, stamp_delay_ms);
}

/// U of a period standard deviation, ms.
inline double jitter_ms(const HostTiming& h) { return h.slices ? std::sqrt(2.0) * h.delay_rms_ms : 0.0; }

/// U of a mean period's deviation from its cycle `cycle_ms` over `periods`, percent.
inline double cycle_pct(const HostTiming& h, long periods, double cycle_ms) {
  if (!h.slices || periods <= 0 || cycle_ms <= 0) return 0.0;
  return 100.0 * h.delay_max_ms / (static_cast<double>(periods) * cycle_ms);
}

/// U of a gap between two frames of an outside node, ms.
inline double gap_ms(const HostTiming& h) { return h.slices ? h.delay_max_ms : 0.0; }

/// The lag L the host adds to the control loop through an outside node, s.
inline double loop_lag_s(const HostTiming& h) { return h.slices ? 2.0 * h.delay_max_ms / 1e3 : 0.0; }

/// The lag model holds while the host delays the loop by at most one 25 ms supervise cycle
/// each way: beyond it the closed loop's motion is no longer the firmware's alone (delays
/// compound), so a failed outcome (goal_reached, min_obstacle_clearance) is INCONCLUSIVE.
inline constexpr double kLoopLagToleranceS = 0.050;
inline bool loop_lag_valid(const HostTiming& h) { return loop_lag_s(h) <= kLoopLagToleranceS; }

/// Below this lag distance a contact is the firmware's (no_collision's validity bound), m.
inline constexpr double kContactToleranceM = 0.01;

}  // namespace hil::bench::criteria::uncertainty
