#include "bench/scheduler.hpp"

#include <gtest/gtest.h>

#include <functional>

#include <algorithm>
#include <array>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

namespace hil::bench {
namespace {

TEST(Scheduler, RunsInTimeOrderThenSchedulingOrder) {
  Scheduler s;
  std::vector<int> order;
  s.schedule_at(200, [&] { order.push_back(3); });
  s.schedule_at(100, [&] { order.push_back(1); });
  s.schedule_at(100, [&] { order.push_back(2); });
  EXPECT_EQ(s.run_until(1000), 3U);
  EXPECT_EQ(order, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(s.now(), 1000);
}

TEST(Scheduler, CancelledEventsDoNotRunAndEventsMayScheduleEvents) {
  Scheduler s;
  int runs = 0;
  const auto id = s.schedule_at(50, [&] { runs += 100; });
  s.schedule_at(10, [&] {
    ++runs;
    s.schedule_after(5, [&] { runs += 10; });
  });
  s.cancel(id);
  s.run_until(100);
  EXPECT_EQ(runs, 11);
  EXPECT_THROW(s.schedule_at(99, [] {}), std::logic_error);
}

TEST(Scheduler, RunUntilStopsAtTheBoundary) {
  Scheduler s;
  int runs = 0;
  s.schedule_at(100, [&] { ++runs; });
  s.schedule_at(101, [&] { ++runs; });
  s.run_until(100);
  EXPECT_EQ(runs, 1);
  EXPECT_EQ(s.next_event_time(), 101);
}

// A plain reference queue: every event in a list, the next one found by a full scan for
// the lowest (time, scheduling order). What the scheduler's heap and slots must match.
class PlainQueue {
 public:
  using Id = std::size_t;
  bool reverse_ties = false;  // a planted defect: equal times run last scheduled first
  // A planted defect: equal times run the event scheduled with the shorter delay first
  // (what merging FIFOs of one delay each by time alone would do).
  bool ties_by_delay = false;
  TimeNs now() const { return now_; }
  template <class F>
  Id schedule_at(TimeNs at, F f) {
    if (at < now_) throw std::logic_error("past");
    events_.push_back(Event{at, events_.size(), true, std::move(f), at - now_});
    return events_.size() - 1;
  }
  void cancel(Id id) { events_[id].live = false; }
  bool step() {
    Event* next = nullptr;
    for (Event& e : events_) {
      if (e.live && (next == nullptr || e.at < next->at || (reverse_ties && e.at == next->at) ||
                     (ties_by_delay && e.at == next->at && e.delay < next->delay))) {
        next = &e;  // the first of equal times, unless reverse_ties
      }
    }
    if (next == nullptr) return false;
    next->live = false;
    now_ = next->at;
    auto action = std::move(next->action);
    action();
    return true;
  }

 private:
  struct Event {
    TimeNs at;
    std::size_t order;
    bool live;
    std::function<void()> action;
    TimeNs delay;
  };
  std::vector<Event> events_;
  TimeNs now_ = 0;
};

// Drives a queue with a random mix: events at few distinct times (many ties) that, when
// they run, log themselves, schedule more events (some with large captures) and cancel
// earlier ones (pending, already run, or running themselves). Returns the log.
template <class Queue>
std::vector<int> random_run(Queue& q, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int> log;
  std::vector<typename Queue::Id> ids;
  int next_label = 0;
  std::function<void(int)> add;
  auto rand_below = [&rng](std::uint64_t n) { return static_cast<std::uint64_t>(rng() % n); };
  auto act = [&](int label) {
    log.push_back(label);
    const auto children = rand_below(4);
    for (std::uint64_t k = 0; k < children && next_label < 4000; ++k) add(next_label++);
    if (!ids.empty() && rand_below(3) == 0) q.cancel(ids[rand_below(ids.size())]);
    if (rand_below(16) == 0) q.cancel(ids[static_cast<std::size_t>(label)]);  // itself: no-op
  };
  add = [&](int label) {
    const TimeNs at = q.now() + static_cast<TimeNs>(rand_below(4)) * 1000;
    if (rand_below(5) == 0) {
      std::array<std::uint64_t, 12> big{};  // above the in-place size
      big[11] = static_cast<std::uint64_t>(label);
      ids.push_back(q.schedule_at(at, [&act, big] { act(static_cast<int>(big[11])); }));
    } else {
      ids.push_back(q.schedule_at(at, [&act, label] { act(label); }));
    }
  };
  for (int k = 0; k < 40; ++k) add(next_label++);
  while (q.step()) {
  }
  return log;
}

// Periodic timers as a bench has them: 48 timers over 12 periods (some shared, more
// periods than the scheduler has lanes), each rescheduling itself one period on; beside
// them one-off events at short random delays, one at a time like a bus's frame end, and
// cancels of any waiting event (in the middle of a lane too). Times are multiples of
// 250 ns, so events of different delays often fall on one instant. Returns the log of
// (label, time) as ints.
template <class Queue>
std::vector<std::int64_t> timer_run(Queue& q, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::int64_t> log;
  std::vector<typename Queue::Id> ids;
  auto rand_below = [&rng](std::uint64_t n) { return static_cast<std::uint64_t>(rng() % n); };
  static constexpr TimeNs kPeriods[12] = {1000, 1000, 1500, 2000, 2000, 2500, 3000, 4000, 5000, 6000, 7500, 10000};
  std::function<void(int)> tick;
  bool one_off_waiting = false;
  tick = [&](int timer) {
    log.push_back(timer);
    log.push_back(q.now());
    if (log.size() > 40000) return;
    ids.push_back(q.schedule_at(q.now() + kPeriods[timer % 12], [&tick, timer] { tick(timer); }));
    if (!one_off_waiting && rand_below(2) == 0) {
      one_off_waiting = true;
      const int label = 1000 + static_cast<int>(rand_below(100));
      ids.push_back(q.schedule_at(q.now() + static_cast<TimeNs>(rand_below(12)) * 250, [&, label] {
        one_off_waiting = false;
        log.push_back(label);
        log.push_back(q.now());
      }));
    }
    if (rand_below(50) == 0) q.cancel(ids[rand_below(ids.size())]);
  };
  for (int t = 0; t < 48; ++t) {
    ids.push_back(q.schedule_at(static_cast<TimeNs>(rand_below(40)) * 250, [&tick, t] { tick(t); }));
  }
  while (q.step()) {
  }
  return log;
}

struct SchedulerIds : Scheduler {
  using Id = EventId;
};

TEST(Scheduler, PeriodicTimersInLanesRunInTheOrderOfAPlainReference) {
  for (std::uint64_t seed : {1U, 2U, 3U, 4U}) {
    SchedulerIds fast;
    PlainQueue plain;
    const std::vector<std::int64_t> a = timer_run(fast, seed);
    const std::vector<std::int64_t> b = timer_run(plain, seed);
    EXPECT_GT(a.size(), 40000U) << "seed " << seed;
    EXPECT_EQ(a, b) << "seed " << seed;
    EXPECT_EQ(fast.pending(), 0U);
  }
}

TEST(Scheduler, TheLaneComparisonSeesTiesBrokenByDelay) {
  // The failing case of the comparison above: a queue that runs equal times by delay
  // (shorter first), as FIFOs merged by time alone would, gives another log.
  for (std::uint64_t seed : {1U, 2U}) {
    SchedulerIds fast;
    PlainQueue by_delay;
    by_delay.ties_by_delay = true;
    EXPECT_NE(timer_run(fast, seed), timer_run(by_delay, seed)) << "seed " << seed;
  }
}

TEST(Scheduler, OverlappingTimersOfOneDelayWaitInALaneAndOneAtATimeInTheHeap) {
  Scheduler s;
  constexpr TimeNs kPeriod = 64 * 1000;
  std::vector<int> order;
  std::function<void(int)> reload = [&](int n) {
    order.push_back(n);
    if (order.size() <= 1000 - 64) s.schedule_after(kPeriod, [&reload, n] { reload(n); });
  };
  for (int n = 0; n < 64; ++n) s.schedule_at(n * 1000, [&reload, n] { reload(n); });
  // A frame end: one waits at a time, each scheduled when the last one ran.
  int frames = 0;
  std::function<void()> frame_end = [&] {
    if (++frames < 500) s.schedule_after(1000 + (frames % 3) * 8, [&frame_end] { frame_end(); });
  };
  s.schedule_at(0, [&frame_end] { frame_end(); });
  s.run_until(2 * kPeriod);
  // 64 timers wait, all but the first few in the lane of their delay; the frame end does
  // not take a lane.
  EXPECT_EQ(s.pending(), 65U);
  EXPECT_GE(s.lane_entries(), 60U);
  EXPECT_LE(s.lane_entries(), 64U);
  s.run_until(INT64_MAX - 1);
  ASSERT_EQ(order.size(), 1000U);
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], static_cast<int>(i % 64)) << i;
  EXPECT_EQ(s.lane_entries(), 0U);
}

TEST(Scheduler, RunsEventsInTheOrderOfAPlainReferenceWithCancelsAndNestedEvents) {
  for (std::uint64_t seed : {1U, 2U, 3U, 4U, 5U, 6U}) {
    SchedulerIds fast;
    PlainQueue plain;
    const std::vector<int> a = random_run(fast, seed);
    const std::vector<int> b = random_run(plain, seed);
    EXPECT_GT(a.size(), 1000U) << "seed " << seed;
    EXPECT_EQ(a, b) << "seed " << seed;
    EXPECT_EQ(fast.pending(), 0U);
  }
}

TEST(Scheduler, TheReferenceComparisonSeesTiesRunInAnotherOrder) {
  // The failing case of the comparison above: a queue that runs equal times in the
  // reverse order of scheduling gives another log on every seed.
  for (std::uint64_t seed : {1U, 2U, 3U}) {
    SchedulerIds fast;
    PlainQueue reversed;
    reversed.reverse_ties = true;
    EXPECT_NE(random_run(fast, seed), random_run(reversed, seed)) << "seed " << seed;
  }
}

TEST(Scheduler, EqualTimesRunInSchedulingOrderWhenSlotsAreReused) {
  Scheduler s;
  std::vector<int> order;
  // Slots 0 and 1 taken, slot 0 freed first: the later event takes the lower slot.
  const auto a = s.schedule_at(10, [&] { order.push_back(0); });
  s.schedule_at(20, [&] { order.push_back(1); });
  s.cancel(a);
  s.step();  // runs the event at 20, frees both slots (the cancelled one on the way)
  s.schedule_at(30, [&] { order.push_back(2); });
  s.schedule_at(30, [&] { order.push_back(3); });
  s.schedule_at(30, [&] { order.push_back(4); });
  s.run_until(100);
  EXPECT_EQ(order, (std::vector<int>{1, 2, 3, 4}));
}

TEST(Scheduler, EveryActionIsDestroyedOnceWhetherRunCancelledOrLeftWaiting) {
  auto token = std::make_shared<int>(0);
  {
    Scheduler s;
    std::array<std::uint64_t, 16> big{};  // held on the heap
    const auto small_id = s.schedule_at(10, [token] { ++*token; });
    const auto big_id = s.schedule_at(10, [token, big] { *token += static_cast<int>(big[0]) + 10; });
    s.schedule_at(20, [token] { ++*token; });
    s.schedule_at(30, [token, big] { ++*token; });  // left waiting
    EXPECT_EQ(token.use_count(), 5);
    s.cancel(big_id);
    EXPECT_EQ(token.use_count(), 4);  // a cancelled action is destroyed at once
    s.cancel(big_id);                 // twice: a no-op
    s.run_until(20);
    EXPECT_EQ(*token, 2);
    EXPECT_EQ(token.use_count(), 2);
    s.cancel(small_id);  // already run: a no-op
    EXPECT_EQ(s.pending(), 1U);
  }
  EXPECT_EQ(token.use_count(), 1);
}

TEST(Scheduler, AThrowingActionLeavesTheQueueUsable) {
  Scheduler s;
  int runs = 0;
  s.schedule_at(10, [] { throw std::runtime_error("boom"); });
  s.schedule_at(10, [&] { ++runs; });
  EXPECT_THROW(s.step(), std::runtime_error);
  EXPECT_EQ(s.now(), 10);
  EXPECT_TRUE(s.step());
  EXPECT_EQ(runs, 1);
  EXPECT_FALSE(s.step());
  EXPECT_EQ(s.pending(), 0U);
}

TEST(Scheduler, AnActionIsDestroyedOnceAfterItRunsEvenIfItThrowsInPlaceOrOnTheHeap) {
  // One function both runs and destroys an action: it must destroy it after the run, also
  // when the run throws, and a cancel of its own id while it runs must do nothing.
  auto token = std::make_shared<int>(0);
  Scheduler s;
  std::array<std::uint64_t, 16> big{};  // too big for the slot: held on the heap
  Scheduler::EventId self_small = 0, self_big = 0;
  self_small = s.schedule_at(10, [&s, &self_small, token] {
    s.cancel(self_small);  // itself, running: a no-op
    EXPECT_EQ(token.use_count(), 5);  // still alive while it runs
    ++*token;
  });
  self_big = s.schedule_at(10, [&s, &self_big, token, big] {
    s.cancel(self_big);
    *token += 1 + static_cast<int>(big[0]);
  });
  s.schedule_at(20, [token] { throw std::runtime_error("small"); });
  s.schedule_at(20, [token, big] { throw std::runtime_error("big"); });
  EXPECT_EQ(token.use_count(), 5);
  s.run_until(10);
  EXPECT_EQ(*token, 2);
  EXPECT_EQ(token.use_count(), 3);  // both run and destroyed
  EXPECT_THROW(s.step(), std::runtime_error);
  EXPECT_EQ(token.use_count(), 2);
  EXPECT_THROW(s.step(), std::runtime_error);
  EXPECT_EQ(token.use_count(), 1);
  EXPECT_EQ(s.pending(), 0U);
  // The slots freed by runs, throws and cancels serve new events, in scheduling order.
  std::vector<int> order;
  for (int i = 0; i < 6; ++i) s.schedule_at(30, [&order, i] { order.push_back(i); });
  s.cancel(s.schedule_at(30, [&order] { order.push_back(99); }));
  s.run_until(40);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4, 5}));
}

}  // namespace
}  // namespace hil::bench
