#include "bench/io/realtime.hpp"

#include <gtest/gtest.h>

#include <time.h>

#include <algorithm>
#include <deque>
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
// reads the clock (one step per reading, as a real reading costs time) or sleeps (to the
// target, plus the wake-up lateness the test chooses). Nothing is timed: the figures are
// those of the fake clock, exact.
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
    }
    t_ = std::max(t_, at_ns) + late;
    waited_ += std::min(late, queue_wait);
  }
  void relax() override { ++relaxes; }
  TimeNs run_delay_ns() override { return waited_; }

  TimeNs queue_wait = 0;       // of each sleep's lateness, the part spent on a run queue
  TimeNs default_late = 0;     // every sleep's wake-up lateness, unless `lates` says
  std::deque<TimeNs> lates;    // the next sleeps' lateness, in order
  std::vector<TimeNs> targets; // every sleep's target
  long relaxes = 0;

 private:
  TimeNs t_ = 5'000'000'000;  // an arbitrary boot time
  TimeNs step_;
  TimeNs waited_ = 0;
};

// A 1 kHz tick as in benchmarks/pacing; returns each event's lateness (the observer's).
std::vector<TimeNs> run_ticks(RealtimePacer& pacer, Scheduler& s, int events) {
  std::vector<TimeNs> late;
  pacer.observe([&](TimeNs l) { late.push_back(l); });
  for (int i = 1; i <= events; ++i) s.schedule_at(i * 1'000'000LL, [] {});
  pacer.start();
  pacer.run_until(events * 1'000'000LL);
  return late;
}

TEST(PacerWait, SleepRunsEveryEventLateByTheWakeUpLatency) {
  FakeClock clock;
  clock.default_late = 150'000;
  Scheduler s;
  RealtimePacer pacer(s, 1.0, PacerOptions{}, clock);  // sleep: the default
  const std::vector<TimeNs> late = run_ticks(pacer, s, 20);
  ASSERT_EQ(late.size(), 20U);
  for (const TimeNs l : late) {
    EXPECT_GE(l, 150'000);
    EXPECT_LE(l, 150'000 + 1'000);  // a few clock readings
  }
  EXPECT_EQ(pacer.stats().spins, 0U);
  EXPECT_EQ(clock.relaxes, 0);
}

TEST(PacerWait, HybridSleepsToItsMarginAndSpinsToTheDeadline) {
  FakeClock clock;
  clock.default_late = 150'000;
  Scheduler s;
  PacerOptions o;
  o.wait = PacerWait::hybrid;
  o.adaptive = false;
  o.margin_ns = 200'000;
  RealtimePacer pacer(s, 1.0, o, clock);
  const std::vector<TimeNs> late = run_ticks(pacer, s, 20);
  ASSERT_EQ(late.size(), 20U);
  for (const TimeNs l : late) EXPECT_LE(l, 1'000);  // within a few readings, not 150 us
  // Every sleep ended a margin before a deadline (whole ms of scheduler time).
  const TimeNs origin = clock.targets.front() + 200'000 - 1'000'000;
  for (const TimeNs t : clock.targets) EXPECT_EQ((t - origin + 200'000) % 1'000'000, 0) << t - origin;
  EXPECT_EQ(pacer.stats().spins, 20U);
  EXPECT_GT(clock.relaxes, 0);
  // The spin is the margin less the wake-up lateness: 50 us per event.
  EXPECT_GE(pacer.stats().spin_ns, 20 * 49'000);
  EXPECT_LE(pacer.stats().spin_ns, 20 * 51'000);
  EXPECT_EQ(pacer.stats().overslept, 0U);
  EXPECT_EQ(pacer.stats().margin_ns, 200'000);
}

TEST(PacerWait, HybridWithAMarginShorterThanTheWakeUpIsLateByTheDifference) {
  FakeClock clock;
  clock.default_late = 300'000;
  Scheduler s;
  PacerOptions o;
  o.wait = PacerWait::hybrid;
  o.adaptive = false;
  o.margin_ns = 100'000;
  RealtimePacer pacer(s, 1.0, o, clock);
  const std::vector<TimeNs> late = run_ticks(pacer, s, 10);
  ASSERT_EQ(late.size(), 10U);
  for (const TimeNs l : late) {
    EXPECT_GE(l, 200'000);
    EXPECT_LE(l, 201'000);
  }
  EXPECT_EQ(pacer.stats().overslept, 10U);
  EXPECT_EQ(pacer.stats().spins, 0U);
}

TEST(PacerWait, TheAdaptiveMarginGrowsToTheWakeUpLatencyAndTheEventsComeOnTime) {
  FakeClock clock;
  clock.default_late = 150'000;
  Scheduler s;
  PacerOptions o;
  o.wait = PacerWait::hybrid;
  o.margin_ns = 30'000;  // starts below the wake-up latency: the first events are late
  RealtimePacer pacer(s, 1.0, o, clock);
  const std::vector<TimeNs> late = run_ticks(pacer, s, 50);
  ASSERT_EQ(late.size(), 50U);
  EXPECT_GE(late.front(), 100'000);
  for (std::size_t i = 10; i < late.size(); ++i) EXPECT_LE(late[i], 1'000) << i;
  EXPECT_GE(pacer.stats().margin_ns, 150'000);
  EXPECT_LE(pacer.stats().margin_ns, o.max_margin_ns);
}

TEST(PacerWait, OneLongWakeUpRaisesTheMarginToItsCeilingAndItComesBack) {
  FakeClock clock;
  clock.default_late = 60'000;
  Scheduler s;
  PacerOptions o;
  o.wait = PacerWait::hybrid;
  RealtimePacer pacer(s, 1.0, o, clock);
  run_ticks(pacer, s, 100);
  const TimeNs settled = pacer.stats().margin_ns;
  EXPECT_GE(settled, 60'000);
  EXPECT_LT(settled, 100'000);
  clock.lates = {5'000'000};  // one wake-up 5 ms late (a preemption)
  Scheduler s2;
  RealtimePacer again(s2, 1.0, o, clock);
  std::vector<TimeNs> late;
  again.observe([&](TimeNs l) { late.push_back(l); });
  for (int i = 1; i <= 200; ++i) s2.schedule_at(i * 1'000'000LL, [] {});
  again.start();
  again.run_until(1'000'000);
  EXPECT_EQ(again.stats().margin_ns, o.max_margin_ns);  // the ceiling, not 5 ms
  again.run_until(200'000'000);
  EXPECT_LT(again.stats().margin_ns, 100'000);  // back near the wake-up latency
}

// The wake-up lateness the pacer reports for U (LatenessStats::wake_max_ns) is the timer's
// share: a sleep 150 us late of which 100 us were spent on a run queue counts 50 us.
TEST(PacerWait, TheTimersWakeUpLatencyLeavesOutTheThreadsOwnRunQueueWait) {
  for (const PacerWait wait : {PacerWait::sleep, PacerWait::hybrid}) {
    FakeClock clock;
    clock.default_late = 150'000;
    clock.queue_wait = 100'000;
    Scheduler s;
    PacerOptions o;
    o.wait = wait;
    RealtimePacer pacer(s, 1.0, o, clock);
    run_ticks(pacer, s, 10);
    EXPECT_EQ(pacer.stats().wake_max_ns, 50'000 + 100) << pacer_wait_name(wait);  // + one clock reading
    EXPECT_EQ(pacer.take_wake_window_max(), 50'000 + 100);
    EXPECT_EQ(pacer.take_wake_window_max(), 0);  // restarted
    FakeClock all_timer;
    all_timer.default_late = 150'000;
    Scheduler s2;
    RealtimePacer p2(s2, 1.0, o, all_timer);
    run_ticks(p2, s2, 10);
    EXPECT_EQ(p2.stats().wake_max_ns, 150'000 + 100) << pacer_wait_name(wait);
  }
}

TEST(WakeMargin, ConvergesToASteadyLatenessWithinItsBounds) {
  WakeMargin m(200'000, 30'000, 1'000'000);
  EXPECT_EQ(m.margin_ns(), 200'000);
  for (int i = 0; i < 200; ++i) m.observe(80'000);
  EXPECT_GE(m.margin_ns(), 80'000);
  EXPECT_LE(m.margin_ns(), 81'000);  // no deviation left: the mean
  WakeMargin low(200'000, 30'000, 1'000'000);
  for (int i = 0; i < 200; ++i) low.observe(1'000);
  EXPECT_EQ(low.margin_ns(), 30'000);  // the floor
  WakeMargin high(200'000, 30'000, 1'000'000);
  high.observe(9'000'000);
  EXPECT_EQ(high.margin_ns(), 1'000'000);  // the ceiling
  WakeMargin spread(200'000, 0, 10'000'000);
  for (int i = 0; i < 400; ++i) spread.observe(i % 2 ? 100'000 : 50'000);
  EXPECT_GT(spread.margin_ns(), 100'000);  // mean 75 us + 4 x deviation 25 us
  EXPECT_LT(spread.margin_ns(), 200'000);
}

TEST(PacerWait, ParsesItsNamesAndRefusesOthers) {
  EXPECT_EQ(parse_pacer_wait("sleep"), PacerWait::sleep);
  EXPECT_EQ(parse_pacer_wait("hybrid"), PacerWait::hybrid);
  EXPECT_EQ(pacer_wait_name(PacerWait::hybrid), "hybrid");
  EXPECT_THROW(parse_pacer_wait("spin"), std::invalid_argument);
  Scheduler s;
  PacerOptions bad;
  bad.min_margin_ns = 10;
  bad.max_margin_ns = 5;
  EXPECT_THROW(RealtimePacer(s, 1.0, bad), std::invalid_argument);
}

}  // namespace
}  // namespace hil::bench
