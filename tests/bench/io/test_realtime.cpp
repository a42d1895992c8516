#include "bench/io/realtime.hpp"

#include <gtest/gtest.h>

#include <time.h>

#include <algorithm>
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

}  // namespace
}  // namespace hil::bench
