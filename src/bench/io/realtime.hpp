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

#include <cstdint>
#include <functional>
#include <utility>

#include "bench/scheduler.hpp"

namespace hil::bench {

struct LatenessStats {
  std::uint64_t events = 0;
  double mean_ns = 0.0;   // mean of (wall time run - event time), wall ns
  TimeNs max_ns = 0;
  std::uint64_t late_1ms = 0;  // events run more than 1 ms late
  TimeNs window_max_ns = 0;    // the latest since take_window_max()
};

class RealtimePacer {
 public:
  /// Handles outside input while waiting; waits at most timeout_ms (0: do not block).
  using Idle = std::function<void(int timeout_ms)>;
  /// Told the lateness (wall ns) of every event as it runs (benchmarks/pacing).
  using Observer = std::function<void(TimeNs late_ns)>;

  /// `pace` > 0: scheduler ns per wall ns (1 = real time). Throws std::invalid_argument
  /// otherwise.
  explicit RealtimePacer(Scheduler& scheduler, double pace = 1.0);

  /// Ties scheduler time now() to the current CLOCK_MONOTONIC reading.
  void start();
  /// Runs every event with time <= end_ns at its wall-clock time, then waits until
  /// end_ns itself; calls `idle` while waiting. Returns the number of events run.
  std::uint64_t run_until(TimeNs end_ns, const Idle& idle = {});
  /// Scheduler time the wall clock stands at now.
  TimeNs wall_now() const;
  /// Scheduler time of a CLOCK_REALTIME reading (a kernel's receive timestamp), through
  /// the current offset between CLOCK_REALTIME and CLOCK_MONOTONIC.
  TimeNs scheduler_time_of_realtime(TimeNs realtime_ns) const;
  double pace() const { return pace_; }

  const LatenessStats& stats() const { return stats_; }
  /// The latest event since the last call (the run's per-slice figure), and restarts it.
  TimeNs take_window_max() { return std::exchange(stats_.window_max_ns, 0); }
  void observe(Observer observer) { observer_ = std::move(observer); }

 private:
  /// Waits until scheduler time `t_ns` is reached on the wall clock.
  void wait_until(TimeNs t_ns, const Idle& idle);
  /// Wall ns of a span of scheduler ns, and back.
  TimeNs to_wall(TimeNs scheduler_ns) const;
  TimeNs to_scheduler(TimeNs wall_ns) const;

  Scheduler& sched_;
  double pace_;
  TimeNs origin_ns_ = 0;  // CLOCK_MONOTONIC at scheduler time 0
  bool started_ = false;
  LatenessStats stats_;
  TimeNs last_idle_ns_ = 0;  // wall time (scheduler clock) the idle handler was last called
  long double sum_ns_ = 0;
  Observer observer_;
};

}  // namespace hil::bench
