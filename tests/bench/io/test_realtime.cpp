#include "bench/io/realtime.hpp"

#include <gtest/gtest.h>

#include <time.h>

#include <algorithm>
#include <deque>
#include <functional>
#include <stdexcept>
#include <vector>

namespace hil::bench {
namespace {

TimeNs mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Every event runs no earlier than its time on the wall clock, in order, and the
// lateness the pacer reports is what the events themselves observed. (No upper bound on
// time is asserted: a loaded machine may run them late.)
TEST(RealtimePacer, RunsNoEventBeforeItsWallClockTimeAndMeasuresLateness) {
  Scheduler s;
  RealtimePacer pacer(s);
  std::vector<TimeNs> event_ns, wall_ns;
  for (TimeNs t : {2'000'000LL, 5'000'000LL, 5'000'000LL, 12'000'000LL, 30'000'000LL}) {
    s.schedule_at(t, [&, t] {
      event_ns.push_back(t);
      wall_ns.push_back(mono_ns());
    });
  }
  const TimeNs origin = mono_ns();
  pacer.start();
  int idle_calls = 0;
  EXPECT_EQ(pacer.run_until(40'000'000, [&](int) { ++idle_calls; }), 5U);
  const TimeNs ended = mono_ns();
  ASSERT_EQ(event_ns.size(), 5U);
  double sum = 0;
  TimeNs max_late = 0;
  for (std::size_t i = 0; i < event_ns.size(); ++i) {
    // start() read the clock after `origin`, so wall - origin >= event time.
    EXPECT_GE(wall_ns[i] - origin, event_ns[i]) << i;
    if (i > 0) {
      EXPECT_GE(event_ns[i], event_ns[i - 1]);
    }
    const TimeNs late_upper = wall_ns[i] - origin - event_ns[i];  // >= the pacer's own figure
    sum += static_cast<double>(late_upper);
    max_late = std::max(max_late, late_upper);
  }
  EXPECT_EQ(pacer.stats().events, 5U);
  EXPECT_GE(pacer.stats().mean_ns, 0.0);
  EXPECT_LE(pacer.stats().mean_ns, sum / 5.0);
  EXPECT_LE(pacer.stats().max_ns, max_late);
  EXPECT_GE(ended - origin, 40'000'000);  // it waited for the end time too
  EXPECT_EQ(s.now(), 40'000'000);
  EXPECT_GT(idle_calls, 0);
}

// Input handled while waiting is stamped at the wall clock: now() has moved up to it,
// and an event the idle handler schedules at now() runs before the next planned one. The
// planned event is 200 ms away so that a loaded host (a test process descheduled for
// 20 ms was seen under the sanitizers) still calls the idle handler before it.
TEST(RealtimePacer, IdleInputSeesWallClockTimeAndItsEventsRunFirst) {
  Scheduler s;
  RealtimePacer pacer(s);
  std::vector<int> order;
  s.schedule_at(200'000'000, [&] { order.push_back(2); });
  bool injected = false;
  TimeNs stamped = -1;
  pacer.start();
  pacer.run_until(210'000'000, [&](int) {
    if (!injected && s.now() >= 5'000'000) {
      injected = true;
      stamped = s.now();
      s.schedule_at(s.now(), [&] { order.push_back(1); });
    }
  });
  ASSERT_TRUE(injected);
  EXPECT_GE(stamped, 5'000'000);
  EXPECT_LT(stamped, 200'000'000);  // the idle handler ran before the planned event
  EXPECT_EQ(order, (std::vector<int>{1, 2}));
}

// At pace 5 the scheduler's 50 ms pass in no less than 10 ms of the wall clock, every
// event no earlier than its time / 5, and the observer is told each event's lateness.
TEST(RealtimePacer, APaceRunsSchedulerTimeFasterThanTheWallClockAndNeverEarly) {
  Scheduler s;
  RealtimePacer pacer(s, 5.0);
  std::vector<TimeNs> event_ns, wall_ns, observed;
  for (TimeNs t = 5'000'000; t <= 50'000'000; t += 5'000'000) {
    s.schedule_at(t, [&, t] {
      event_ns.push_back(t);
      wall_ns.push_back(mono_ns());
    });
  }
  pacer.observe([&](TimeNs late) { observed.push_back(late); });
  const TimeNs origin = mono_ns();
  pacer.start();
  EXPECT_EQ(pacer.run_until(50'000'000), 10U);
  ASSERT_EQ(event_ns.size(), 10U);
  for (std::size_t i = 0; i < event_ns.size(); ++i) {
    EXPECT_GE(5 * (wall_ns[i] - origin), event_ns[i]) << i;  // wall >= scheduler time / pace
  }
  ASSERT_EQ(observed.size(), 10U);
  TimeNs max_late = 0;
  for (std::size_t i = 0; i < observed.size(); ++i) {
    EXPECT_GE(observed[i], 0);
    EXPECT_LE(observed[i], wall_ns[i] - origin) << i;  // no more than the time since the start
    max_late = std::max(max_late, observed[i]);
  }
  EXPECT_EQ(pacer.stats().max_ns, max_late);
  EXPECT_DOUBLE_EQ(pacer.pace(), 5.0);
}

TEST(RealtimePacer, RefusesAPaceThatIsNotPositive) {
  Scheduler s;
  EXPECT_THROW(RealtimePacer(s, 0.0), std::invalid_argument);
  EXPECT_THROW(RealtimePacer(s, -1.0), std::invalid_argument);
}

// A kernel stamp (CLOCK_REALTIME) maps onto the scheduler's clock: a reading taken now
// lands between the scheduler times the wall clock stood at just before and after.
TEST(RealtimePacer, MapsARealtimeStampOntoTheSchedulersClock) {
  Scheduler s;
  RealtimePacer pacer(s);
  pacer.start();
  const TimeNs before = pacer.wall_now();
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  const TimeNs after = pacer.wall_now();
  const TimeNs mapped = pacer.scheduler_time_of_realtime(static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec);
  // The mapping reads both clocks side by side (the tightest of three): at most a
  // millisecond of slack for a preemption between two of its readings.
  EXPECT_GE(mapped, before - 1'000'000);
  EXPECT_LE(mapped, after + 1'000'000);
}

// The pacer's waits against a fake clock (PacerClock): time moves only when the pacer
// reads the clock (one step per reading, as a real reading costs time), sleeps (to the
// target, plus the wake-up lateness the test chooses) or a test's idle handler says it
// took time. Nothing is timed: the figures are those of the fake clock, exact.
class FakeClock final : public PacerClock {
 public:
  explicit FakeClock(TimeNs read_step_ns = 100) : step_(read_step_ns) {}
  TimeNs monotonic_ns() override { return t_ += step_; }
  TimeNs realtime_ns() override { return t_ + 1'000'000'000'000; }
  void sleep_until(TimeNs at_ns) override {
    targets.push_back(at_ns);
    TimeNs late = default_late;
    if (!lates.empty()) {
      late = lates.front();
      lates.pop_front();
    } else if (late_of) {
      late = late_of(sleeps_);
    }
    ++sleeps_;
    t_ = std::max(t_, at_ns) + late;
    waited_ += std::min(late, queue_wait);
  }
  void relax() override { ++relaxes; }
  TimeNs run_delay_ns() override { return waited_; }
  /// The time now, without a reading's step; and time passing in a test's handler.
  TimeNs peek() const { return t_; }
  void advance(TimeNs ns) { t_ += ns; }

  TimeNs queue_wait = 0;       // of each sleep's lateness, the part spent on a run queue
  TimeNs default_late = 0;     // every sleep's wake-up lateness, unless `lates` or `late_of` says
  std::deque<TimeNs> lates;    // the next sleeps' lateness, in order
  std::function<TimeNs(long)> late_of;  // else the lateness of the n-th sleep
  std::vector<TimeNs> targets; // every sleep's target
  long relaxes = 0;

 private:
  TimeNs t_ = 5'000'000'000;  // an arbitrary boot time
  TimeNs step_;
  TimeNs waited_ = 0;
  long sleeps_ = 0;
};

/// The hybrid wait with a margin that starts at `margin_ns`, adapted unless told.
PacerOptions hybrid(TimeNs margin_ns = 200'000, bool adaptive = true) {
  PacerOptions o;
  o.wait = PacerWait::hybrid;
  o.margin_ns = margin_ns;
  o.adaptive = adaptive;
  return o;
}

// A pacer on a fake clock whose sleeps wake `late_ns` late: the setup of every test below.
struct Paced {
  explicit Paced(TimeNs late_ns, PacerOptions options = {}) : pacer(s, 1.0, options, clock) {
    clock.default_late = late_ns;
  }
  /// A 1 kHz tick as in benchmarks/pacing, `events` of them, with `idle` served while
  /// waiting; returns each event's lateness (the observer's).
  std::vector<TimeNs> ticks(int events, const RealtimePacer::Idle& idle = {}) {
    std::vector<TimeNs> late;
    pacer.observe([&](TimeNs l) { late.push_back(l); });
    for (int i = 1; i <= events; ++i) s.schedule_at(i * 1'000'000LL, [] {});
    pacer.start();
    pacer.run_until(events * 1'000'000LL, idle);
    pacer.observe({});
    return late;
  }
  FakeClock clock;
  Scheduler s;
  RealtimePacer pacer;
};

TEST(PacerWait, SleepRunsEveryEventLateByTheWakeUpLatency) {
  Paced p(150'000);  // sleep: the default
  const std::vector<TimeNs> late = p.ticks(20);
  ASSERT_EQ(late.size(), 20U);
  for (const TimeNs l : late) {
    EXPECT_GE(l, 150'000);
    EXPECT_LE(l, 150'000 + 1'000);  // a few clock readings
  }
  EXPECT_EQ(p.pacer.stats().spins, 0U);
  EXPECT_EQ(p.clock.relaxes, 0);
}

TEST(PacerWait, HybridSleepsToItsMarginAndSpinsToTheDeadline) {
  Paced p(150'000, hybrid(200'000, false));
  const std::vector<TimeNs> late = p.ticks(20);
  ASSERT_EQ(late.size(), 20U);
  for (const TimeNs l : late) EXPECT_LE(l, 1'000);  // within a few readings, not 150 us
  // Every sleep ended a margin before a deadline (whole ms of scheduler time).
  const TimeNs origin = p.clock.targets.front() + 200'000 - 1'000'000;
  for (const TimeNs t : p.clock.targets) EXPECT_EQ((t - origin + 200'000) % 1'000'000, 0) << t - origin;
  const LatenessStats& st = p.pacer.stats();
  EXPECT_EQ(st.spins, 20U);
  EXPECT_GT(p.clock.relaxes, 0);
  // The spin is the margin less the wake-up lateness: 50 us per event.
  EXPECT_GE(st.spin_ns, 20 * 49'000);
  EXPECT_LE(st.spin_ns, 20 * 51'000);
  EXPECT_EQ(st.overslept, 0U);
  EXPECT_EQ(st.margin_ns, 200'000);
}

TEST(PacerWait, HybridWithAMarginShorterThanTheWakeUpIsLateByTheDifference) {
  Paced p(300'000, hybrid(100'000, false));
  const std::vector<TimeNs> late = p.ticks(10);
  ASSERT_EQ(late.size(), 10U);
  for (const TimeNs l : late) {
    EXPECT_GE(l, 200'000);
    EXPECT_LE(l, 201'000);
  }
  EXPECT_EQ(p.pacer.stats().overslept, 10U);
  EXPECT_EQ(p.pacer.stats().spins, 0U);
}

TEST(PacerWait, TheAdaptiveMarginGrowsToTheWakeUpLatencyAndTheEventsComeOnTime) {
  for (const MarginRule rule : {MarginRule::quantile, MarginRule::mean_deviation}) {
    PacerOptions o = hybrid(30'000);  // starts below the wake-up latency: the first events are late
    o.margin_rule = rule;
    Paced p(150'000, o);
    const std::vector<TimeNs> late = p.ticks(50);
    ASSERT_EQ(late.size(), 50U);
    EXPECT_GE(late.front(), 100'000) << margin_rule_name(rule);
    for (std::size_t i = 10; i < late.size(); ++i) EXPECT_LE(late[i], 1'000) << margin_rule_name(rule) << " " << i;
    EXPECT_GE(p.pacer.stats().margin_ns, 150'000) << margin_rule_name(rule);
    EXPECT_LE(p.pacer.stats().margin_ns, o.max_margin_ns);
  }
}

TEST(PacerWait, OneLongWakeUpRaisesTheMarginToItsCeilingAndItComesBack) {
  PacerOptions o = hybrid();
  o.margin_rule = MarginRule::mean_deviation;
  Paced p(60'000, o);
  p.ticks(100);
  const TimeNs settled = p.pacer.stats().margin_ns;
  EXPECT_GE(settled, 60'000);
  EXPECT_LT(settled, 100'000);
  Paced again(60'000, o);
  again.clock.lates = {5'000'000};  // one wake-up 5 ms late (a preemption)
  for (int i = 1; i <= 200; ++i) again.s.schedule_at(i * 1'000'000LL, [] {});
  again.pacer.start();
  again.pacer.run_until(1'000'000);
  EXPECT_EQ(again.pacer.stats().margin_ns, o.max_margin_ns);  // the ceiling, not 5 ms
  again.pacer.run_until(200'000'000);
  EXPECT_LT(again.pacer.stats().margin_ns, 100'000);  // back near the wake-up latency
}

// A wake-up lateness with a long tail, as on a loaded VM: 49 in 50 sleeps wake 20 us late,
// one 400 us. The 99th percentile is 400 us: the quantile margin covers it and every
// event after the first window's worth is on time. Mean + 4 deviations (about 120 us)
// leaves the tail beyond the margin: 2 % of the events are late by about 280 us.
TEST(PacerWait, TheQuantileMarginCoversALongTailThatMeanAndDeviationLeaveOut) {
  const auto tail = [](long n) -> TimeNs { return n % 50 == 49 ? 400'000 : 20'000; };
  const auto late_share = [](const std::vector<TimeNs>& late, std::size_t from) {
    const auto n = std::count_if(late.begin() + static_cast<std::ptrdiff_t>(from), late.end(),
                                 [](TimeNs l) { return l > 50'000; });
    return static_cast<double>(n) / static_cast<double>(late.size() - from);
  };
  PacerOptions o = hybrid(30'000);
  Paced quantile(0, o);
  quantile.clock.late_of = tail;
  const std::vector<TimeNs> q = quantile.ticks(3000);
  EXPECT_EQ(late_share(q, 1000), 0.0);  // PASS: none of the last 2000 is more than 50 us late
  EXPECT_GE(quantile.pacer.stats().margin_ns, 400'000);
  EXPECT_LE(quantile.pacer.stats().margin_ns, 402'000);  // the next step up: a reading beyond it
  o.margin_rule = MarginRule::mean_deviation;
  Paced mean_dev(0, o);
  mean_dev.clock.late_of = tail;
  const std::vector<TimeNs> m = mean_dev.ticks(3000);
  EXPECT_GT(late_share(m, 1000), 0.015);  // FAIL: the tail's 2 %, beyond the margin
  EXPECT_LT(mean_dev.pacer.stats().margin_ns, 400'000);
  // The price of covering it: the spin is about margin less wake-up per event.
  EXPECT_GT(quantile.pacer.stats().spin_ns, mean_dev.pacer.stats().spin_ns);
}

// The time from the fake clock's now to the next event's due time (none pending: as far
// as time goes; due_at of the empty queue's INT64_MAX would overflow).
TimeNs time_left(Paced& p) {
  if (p.s.empty()) return INT64_MAX;
  return p.pacer.due_at(p.s.next_event_time()) - p.clock.peek();
}

// While it spins, the pacer serves outside input: the idle handler is called (timeout 0)
// until the deadline is within the guard, never nearer, and the events stay on time.
// Without serving, the idle handler is not called in the spin: its last call of a
// period comes before the sleep to the margin.
TEST(PacerWait, TheSpinServesInputUntilTheGuardBeforeTheDeadline) {
  for (const bool serve : {true, false}) {
    PacerOptions o = hybrid(200'000, false);
    o.serve_while_spinning = serve;
    Paced p(100'000, o);  // the spin starts 100 us before each deadline
    TimeNs nearest = 1'000'000;
    const std::vector<TimeNs> late = p.ticks(20, [&](int) { nearest = std::min(nearest, time_left(p)); });
    ASSERT_EQ(late.size(), 20U);
    for (const TimeNs l : late) EXPECT_LE(l, 1'000) << serve;
    if (serve) {
      EXPECT_GT(p.pacer.stats().spin_idle_calls, 20U * 100);
      EXPECT_GT(nearest, o.spin_idle_guard_ns);  // PASS: served up to the guard, never within it
      EXPECT_LT(nearest, o.spin_idle_guard_ns + 1'000);
    } else {
      EXPECT_EQ(p.pacer.stats().spin_idle_calls, 0U);
      EXPECT_GT(nearest, 199'000);  // FAIL to serve: nothing nearer than the margin
    }
  }
}

// A frame arrives 50 us before each deadline, inside the spin. Served while spinning, it
// is stamped within a clock reading or two of its arrival and its event runs at once, the
// planned ones still on time; without serving it waits out the spin, 50 us.
TEST(PacerWait, InputArrivingInTheSpinIsStampedAsItArrives) {
  for (const bool serve : {true, false}) {
    PacerOptions o = hybrid(200'000, false);
    o.serve_while_spinning = serve;
    Paced p(100'000, o);
    TimeNs worst_stamp_delay = 0;
    long frame = 1;  // the next frame: it arrives 50 us before event `frame` is due
    const std::vector<TimeNs> late = p.ticks(20, [&](int) {
      const TimeNs arrival = p.pacer.due_at(frame * 1'000'000) - 50'000;
      const TimeNs now = p.clock.peek();
      if (frame > 20 || now < arrival) return;
      ++frame;
      worst_stamp_delay = std::max(worst_stamp_delay, now - arrival);
      p.s.schedule_at(p.s.now(), [] {});  // the frame's event, at the wall clock
    });
    ASSERT_GE(late.size(), 20U + 19U) << serve;  // the last frame may come after the end
    if (serve) {
      EXPECT_LE(worst_stamp_delay, 1'000);  // PASS
      for (const TimeNs l : late) EXPECT_LE(l, 1'000);
    } else {
      EXPECT_GE(worst_stamp_delay, 50'000);  // FAIL: seen only after the deadline
    }
  }
}

// An idle handler that takes 150 us, longer than the spin's 100 us, makes the first
// event of the spin late (FAIL: about 50 us); the guard then widens to twice the call,
// beyond the margin, so every later event is on time (PASS).
TEST(PacerWait, ASlowIdleHandlerWidensTheGuardSoTheEventsStayOnTime) {
  PacerOptions o = hybrid(200'000, false);
  o.serve_while_spinning = true;
  Paced p(100'000, o);
  bool in_spin = false;
  const std::vector<TimeNs> late = p.ticks(20, [&](int timeout_ms) {
    in_spin = timeout_ms == 0 && time_left(p) < 150'000;
    if (in_spin) p.clock.advance(150'000);
  });
  ASSERT_EQ(late.size(), 20U);
  EXPECT_GE(late[0], 49'000);
  EXPECT_LE(late[0], 52'000);
  for (std::size_t i = 1; i < late.size(); ++i) EXPECT_LE(late[i], 1'000) << i;
  EXPECT_EQ(p.pacer.stats().spin_idle_calls, 1U);
}

// Input the idle handler takes in before a sleep (a frame that came while the pacer
// waited) schedules its event at the wall clock: the event runs then, not after the sleep
// that followed the handler (which made it up to 1 ms late).
TEST(PacerWait, AnEventTheIdleHandlerSchedulesRunsBeforeTheNextSleep) {
  for (const PacerWait wait : {PacerWait::sleep, PacerWait::hybrid}) {
    PacerOptions o;
    o.wait = wait;
    Paced p(0, o);
    bool injected = false;
    const std::vector<TimeNs> late = p.ticks(5, [&](int) {
      if (injected || p.s.now() < 2'300'000) return;
      injected = true;
      p.s.schedule_at(p.s.now(), [] {});
    });
    ASSERT_TRUE(injected);
    ASSERT_EQ(late.size(), 6U);
    for (const TimeNs l : late) EXPECT_LE(l, 1'000) << pacer_wait_name(wait);
  }
}

// The margin as a quantile of the last wake-ups: the smallest that covers the share asked
// for, within its bounds, and forgetting what left the window.
TEST(WakeMargin, TheQuantileIsTheSmallestMarginThatCoversTheShare) {
  WakeMargin steady(200'000, 0, 1'000'000);
  EXPECT_EQ(steady.margin_ns(), 200'000);  // before any wake-up
  for (int i = 0; i < 50; ++i) steady.observe(80'000);
  EXPECT_EQ(steady.margin_ns(), 80'000);
  steady.observe(80'001);  // fewer than 100 wake-ups: none may be beyond; up to its 2 us step
  EXPECT_EQ(steady.margin_ns(), 82'000);
  WakeMargin share(0, 0, 1'000'000, MarginRule::quantile, 0.99, 1000);
  for (int i = 0; i < 1000; ++i) share.observe(i < 10 ? 500'000 : 20'000);
  EXPECT_EQ(share.margin_ns(), 20'000);  // PASS: 10 in 1000 beyond it, the 1 % allowed
  WakeMargin eleven(0, 0, 1'000'000, MarginRule::quantile, 0.99, 1000);
  for (int i = 0; i < 1000; ++i) eleven.observe(i < 11 ? 500'000 : 20'000);
  EXPECT_EQ(eleven.margin_ns(), 500'000);  // FAIL of 20 us: 11 in 1000 beyond, the margin covers them
  for (int i = 0; i < 11; ++i) eleven.observe(20'000);  // they leave the window
  EXPECT_EQ(eleven.margin_ns(), 20'000);
  WakeMargin bounded(0, 30'000, 1'000'000);
  for (int i = 0; i < 100; ++i) bounded.observe(1'000);
  EXPECT_EQ(bounded.margin_ns(), 30'000);  // the floor
  bounded.observe(9'000'000);
  EXPECT_EQ(bounded.margin_ns(), 30'000);  // one in 101 may be beyond
  bounded.observe(9'000'000);
  EXPECT_EQ(bounded.margin_ns(), 1'000'000);  // two may not: the ceiling, not 9 ms
  EXPECT_THROW(WakeMargin(0, 0, 1'000'000, MarginRule::quantile, 1.5, 10), std::invalid_argument);
  EXPECT_THROW(WakeMargin(0, 0, 1'000'000, MarginRule::quantile, 0.99, 0), std::invalid_argument);
}

// The wake-up lateness the pacer reports for U (LatenessStats::wake_max_ns) is the timer's
// share: a sleep 150 us late of which 100 us were spent on a run queue counts 50 us.
TEST(PacerWait, TheTimersWakeUpLatencyLeavesOutTheThreadsOwnRunQueueWait) {
  for (const PacerWait wait : {PacerWait::sleep, PacerWait::hybrid}) {
    PacerOptions o;
    o.wait = wait;
    Paced queued(150'000, o);
    queued.clock.queue_wait = 100'000;
    queued.ticks(10);
    EXPECT_EQ(queued.pacer.stats().wake_max_ns, 50'000 + 100) << pacer_wait_name(wait);  // + one clock reading
    EXPECT_EQ(queued.pacer.take_wake_window_max(), 50'000 + 100);
    EXPECT_EQ(queued.pacer.take_wake_window_max(), 0);  // restarted
    Paced all_timer(150'000, o);
    all_timer.ticks(10);
    EXPECT_EQ(all_timer.pacer.stats().wake_max_ns, 150'000 + 100) << pacer_wait_name(wait);
  }
}

TEST(WakeMargin, MeanAndDeviationConvergeToASteadyLatenessWithinItsBounds) {
  constexpr MarginRule kRule = MarginRule::mean_deviation;
  WakeMargin m(200'000, 30'000, 1'000'000, kRule);
  EXPECT_EQ(m.margin_ns(), 200'000);
  for (int i = 0; i < 200; ++i) m.observe(80'000);
  EXPECT_GE(m.margin_ns(), 80'000);
  EXPECT_LE(m.margin_ns(), 81'000);  // no deviation left: the mean
  WakeMargin low(200'000, 30'000, 1'000'000, kRule);
  for (int i = 0; i < 200; ++i) low.observe(1'000);
  EXPECT_EQ(low.margin_ns(), 30'000);  // the floor
  WakeMargin high(200'000, 30'000, 1'000'000, kRule);
  high.observe(9'000'000);
  EXPECT_EQ(high.margin_ns(), 1'000'000);  // the ceiling
  WakeMargin spread(200'000, 0, 10'000'000, kRule);
  for (int i = 0; i < 400; ++i) spread.observe(i % 2 ? 100'000 : 50'000);
  EXPECT_GT(spread.margin_ns(), 100'000);  // mean 75 us + 4 x deviation 25 us
  EXPECT_LT(spread.margin_ns(), 200'000);
}

TEST(PacerWait, ParsesItsNamesAndRefusesOthers) {
  EXPECT_EQ(parse_pacer_wait("sleep"), PacerWait::sleep);
  EXPECT_EQ(parse_pacer_wait("hybrid"), PacerWait::hybrid);
  EXPECT_EQ(pacer_wait_name(PacerWait::hybrid), "hybrid");
  EXPECT_THROW(parse_pacer_wait("spin"), std::invalid_argument);
  EXPECT_EQ(parse_margin_rule("quantile"), MarginRule::quantile);
  EXPECT_EQ(parse_margin_rule("mean-deviation"), MarginRule::mean_deviation);
  EXPECT_EQ(margin_rule_name(MarginRule::mean_deviation), "mean-deviation");
  EXPECT_THROW(parse_margin_rule("mean"), std::invalid_argument);
  Scheduler s;
  PacerOptions bad;
  bad.min_margin_ns = 10;
  bad.max_margin_ns = 5;
  EXPECT_THROW(RealtimePacer(s, 1.0, bad), std::invalid_argument);
  PacerOptions no_share;
  no_share.margin_quantile = 0;
  EXPECT_THROW(RealtimePacer(s, 1.0, no_share), std::invalid_argument);
  PacerOptions no_window;
  no_window.margin_window = 0;
  EXPECT_THROW(RealtimePacer(s, 1.0, no_window), std::invalid_argument);
}

}  // namespace
}  // namespace hil::bench
