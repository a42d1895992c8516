#pragma once
// Real-time pacing over the Scheduler (scheduler.hpp): each event runs when
// CLOCK_MONOTONIC has reached its time (time 0 = when start() was called), never
// earlier, and the pacer measures how late each one ran. The scheduler itself is
// unchanged: the pacer only chooses when to call step().
//
// The pace is the ratio of scheduler time to wall time: 1 runs the scheduler's time as
// real time; 5 runs five simulated seconds in each second of CLOCK_MONOTONIC (`hilbench
// run --pace 5`). Lateness is always wall-clock time (ns of CLOCK_MONOTONIC).
//
// While it waits the pacer moves the scheduler's now() up to the wall clock (with
// run_until, which runs nothing when no event is due) and calls an idle handler, so that
// input from outside (a firmware process's frames) is stamped at the time it arrived.
//
// The last stretch before a deadline is waited one of two ways (PacerWait):
//  - sleep: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to the deadline. No CPU, but
//    the event runs late by the timer's wake-up latency (on a VM about 100 us at the 99th
//    percentile, SCHED_FIFO);
//  - hybrid: clock_nanosleep to a margin before the deadline, then spin on
//    CLOCK_MONOTONIC until it is reached. The event runs within a clock reading of its
//    time whenever the wake-up came within the margin. The margin adapts to the measured
//    wake-up lateness (WakeMargin), between a floor and a ceiling: by default the 99th
//    percentile of the last 1000 wake-ups, so that 99 in 100 come within it whatever the
//    shape of their distribution (the older rule, mean + 4 deviations as TCP sets its
//    retransmit timeout, is kept for comparison: MarginRule). The CPU spent spinning is
//    counted (LatenessStats::spin_ns): about margin minus wake-up latency per deadline.
//    Asked to (PacerOptions::serve_while_spinning), the pacer goes on serving outside
//    input while it spins (the idle handler with a timeout of 0), as long as the deadline
//    is further than a guard: twice the longest recent idle call, at least
//    spin_idle_guard_ns; nearer, it only spins. Off by default: `benchmarks/run pacing
//    --ab serve` measured twice the p99 lateness with it (docs/verdicts.md).
// The clock and the sleep go through one seam (PacerClock) so tests give the pacer a fake
// clock and check its logic without timing anything.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bench/scheduler.hpp"

namespace hil::bench {

/// How the pacer waits the last stretch before a deadline (above).
enum class PacerWait { sleep, hybrid };
/// "sleep" or "hybrid"; throws std::invalid_argument naming the choices.
PacerWait parse_pacer_wait(std::string_view text);
std::string pacer_wait_name(PacerWait wait);

/// How the hybrid wait's margin follows the measured wake-up lateness (WakeMargin).
enum class MarginRule {
  quantile,        // a percentile of the last wake-ups (PacerOptions::margin_quantile, margin_window)
  mean_deviation,  // smoothed mean + 4 mean deviations (RFC 6298's estimator)
};
/// "quantile" or "mean-deviation"; throws std::invalid_argument naming the choices.
MarginRule parse_margin_rule(std::string_view text);
std::string margin_rule_name(MarginRule rule);

struct PacerOptions {
  PacerWait wait = PacerWait::sleep;
  TimeNs margin_ns = 200'000;      // hybrid: the first margin (the only one when not adaptive)
  bool adaptive = true;            // hybrid: the margin from measured wake-up lateness
  TimeNs min_margin_ns = 30'000;   // adaptive margin's floor
  TimeNs max_margin_ns = 1'000'000;  // and ceiling (the pacer serves outside input every ms)
  MarginRule margin_rule = MarginRule::quantile;
  double margin_quantile = 0.99;   // quantile: the share of wake-ups the margin covers, (0, 1]
  int margin_window = 1000;        // quantile: over this many latest wake-ups (1 s at 1 kHz)
  bool serve_while_spinning = false;  // hybrid: call the idle handler (timeout 0) while spinning
  TimeNs spin_idle_guard_ns = 20'000;  // ... but not within this of the deadline (at least)
};

/// The margin of the hybrid wait from the wake-up lateness of the sleeps before it,
/// within [floor, ceiling]. Pure: fed lateness figures, no clock.
///  - MarginRule::quantile: the smallest margin that the given share of the last
///    `window` wake-ups came within, in steps of kQuantileStepNs (rounded up). A
///    histogram over the window: O(1) to add one wake-up, one pass over at most
///    ceiling / step buckets for the margin.
///  - MarginRule::mean_deviation: a smoothed mean and mean deviation (gains 1/8 and 1/4,
///    RFC 6298), margin = mean + 4 deviations. A distribution with a long tail (a loaded
///    VM's) has more than 1 % of its wake-ups beyond it.
class WakeMargin {
 public:
  static constexpr TimeNs kQuantileStepNs = 2'000;
  WakeMargin(TimeNs initial_ns, TimeNs floor_ns, TimeNs ceiling_ns, MarginRule rule = MarginRule::quantile,
             double quantile = 0.99, int window = 1000);
  /// One sleep that should have ended at t woke at t + late_ns (late_ns >= 0). A wake-up
  /// later than the ceiling (a preemption, not the timer) counts as the ceiling.
  void observe(TimeNs late_ns);
  /// A wait of `wait_ns` the margin covered wholly: spun, no sleep, nothing measured.
  /// When the wait was at least half the ceiling the margin is far above what the
  /// wake-ups need (else the wait would have slept): it decays as if the wake-up had
  /// come on time, so a margin one long wake-up raised comes back down until sleeps are
  /// measured again.
  void covered(TimeNs wait_ns);
  TimeNs margin_ns() const { return margin_; }

 private:
  TimeNs quantile_margin() const;

  TimeNs floor_, ceiling_, margin_;
  MarginRule rule_;
  double mean_ = 0, dev_ = 0;
  bool seen_ = false;
  // quantile: the window's wake-ups as bucket indices, oldest first from next_, and the
  // count of each bucket.
  double quantile_;
  std::vector<std::uint16_t> ring_;
  std::size_t next_ = 0, filled_ = 0;
  std::vector<std::uint32_t> counts_;
};

/// The pacer's clock and sleep (CLOCK_MONOTONIC, CLOCK_REALTIME, clock_nanosleep).
class PacerClock {
 public:
  virtual ~PacerClock() = default;
  virtual TimeNs monotonic_ns() = 0;
  virtual TimeNs realtime_ns() = 0;
  /// Sleeps until CLOCK_MONOTONIC reads `at_ns` (absolute); may wake late, never early.
  virtual void sleep_until(TimeNs at_ns) = 0;
  /// One turn of a spin wait (a pause instruction).
  virtual void relax() {}
  /// The calling thread's run-queue wait so far (/proc/thread-self/schedstat), ns; 0
  /// where the kernel does not say: a sleep's lateness then counts whole.
  virtual TimeNs run_delay_ns() { return 0; }
};
/// The system's clocks; every call checked (std::system_error with errno).
PacerClock& system_pacer_clock();

struct LatenessStats {
  std::uint64_t events = 0;
  double mean_ns = 0.0;   // mean of (wall time run - event time), wall ns
  TimeNs max_ns = 0;
  TimeNs max_at_ns = 0;        // the scheduler time of the latest event
  std::uint64_t late_1ms = 0;  // events run more than 1 ms late
  TimeNs window_max_ns = 0;    // the latest since take_window_max()
  // Hybrid wait: CLOCK_MONOTONIC ns spent spinning, the spins, the sleeps that woke
  // after the deadline they were a margin ahead of, and the margin now.
  TimeNs spin_ns = 0;
  std::uint64_t spins = 0;
  std::uint64_t overslept = 0;
  TimeNs margin_ns = 0;
  std::uint64_t spin_idle_calls = 0;  // calls of the idle handler while spinning
  // Every timed sleep's wake-up lateness (woke after the time it asked for) less this
  // thread's own run-queue wait during it: the host's timer latency, as any process's
  // timers suffer it, the firmware's included. The largest over the run and since
  // take_wake_window_max().
  TimeNs wake_max_ns = 0;
  TimeNs wake_window_max_ns = 0;
};

class RealtimePacer {
 public:
  /// Handles outside input while waiting; waits at most timeout_ms (0: do not block).
  using Idle = std::function<void(int timeout_ms)>;
  /// Told the lateness (wall ns) of every event as it runs (benchmarks/pacing).
  using Observer = std::function<void(TimeNs late_ns)>;

  /// `pace` > 0: scheduler ns per wall ns (1 = real time). Throws std::invalid_argument
  /// otherwise.
  explicit RealtimePacer(Scheduler& scheduler, double pace = 1.0, PacerOptions options = {},
                         PacerClock& clock = system_pacer_clock());

  /// Ties scheduler time now() to the current CLOCK_MONOTONIC reading.
  void start();
  /// Runs every event with time <= end_ns at its wall-clock time, then waits until
  /// end_ns itself; calls `idle` while waiting. Returns the number of events run.
  std::uint64_t run_until(TimeNs end_ns, const Idle& idle = {});
  /// Scheduler time the wall clock stands at now.
  TimeNs wall_now() const;
  /// The CLOCK_MONOTONIC reading at which scheduler time `t_ns` is due (after start()):
  /// the reference an event's lateness is measured against.
  TimeNs due_at(TimeNs t_ns) const { return origin_ns_ + to_wall(t_ns); }
  /// Scheduler time of a CLOCK_REALTIME reading (a kernel's receive timestamp), through
  /// the current offset between CLOCK_REALTIME and CLOCK_MONOTONIC.
  TimeNs scheduler_time_of_realtime(TimeNs realtime_ns) const;
  double pace() const { return pace_; }
  const PacerOptions& options() const { return options_; }

  const LatenessStats& stats() const { return stats_; }
  /// The latest event since the last call (the run's per-slice figure), and restarts it.
  TimeNs take_window_max() { return std::exchange(stats_.window_max_ns, 0); }
  /// The largest wake-up lateness since the last call, and restarts it.
  TimeNs take_wake_window_max() { return std::exchange(stats_.wake_window_max_ns, 0); }
  void observe(Observer observer) { observer_ = std::move(observer); }

 private:
  /// Waits until scheduler time `t_ns` is reached on the wall clock.
  void wait_until(TimeNs t_ns, const Idle& idle);
  /// Sleeps until `at_ns` (CLOCK_MONOTONIC) and measures how late it woke; returns the
  /// clock reading after it.
  TimeNs timed_sleep(TimeNs at_ns);
  /// Sleeps until `stop_ns` (CLOCK_MONOTONIC), at most to `deadline_ns`; the hybrid wait
  /// sleeps only to a margin before the deadline when that falls before `stop_ns`, and
  /// then returns true (the caller spins the rest).
  bool sleep_towards(TimeNs stop_ns, TimeNs deadline_ns);
  /// The hybrid wait's last stretch: spins from `now` to `deadline_ns` (CLOCK_MONOTONIC,
  /// scheduler time `t_ns`), serving outside input while far enough from it. Returns early
  /// when that input scheduled an event before `t_ns`.
  void spin_until(TimeNs now, TimeNs deadline_ns, TimeNs t_ns, const Idle& idle);
  /// The time the idle handler may be called while spinning: not within it of a deadline.
  TimeNs spin_idle_guard() const;
  /// Wall ns of a span of scheduler ns, and back.
  TimeNs to_wall(TimeNs scheduler_ns) const;
  TimeNs to_scheduler(TimeNs wall_ns) const;

  Scheduler& sched_;
  double pace_;
  PacerOptions options_;
  PacerClock& clock_;
  WakeMargin margin_;
  TimeNs origin_ns_ = 0;  // CLOCK_MONOTONIC at scheduler time 0
  bool started_ = false;
  LatenessStats stats_;
  TimeNs last_idle_ns_ = 0;  // wall time (scheduler clock) the idle handler was last called
  TimeNs idle_cost_ns_ = 0;  // the idle handler's longest call while spinning, decaying
  long double sum_ns_ = 0;
  Observer observer_;
};

}  // namespace hil::bench
