#include "bench/scheduler.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <random>
#include <utility>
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

// A plain reference: pending events in a map ordered by (time, scheduling order).
class ReferenceQueue {
 public:
  std::uint64_t add(TimeNs at, int tag) {
    pending_.emplace(std::make_pair(at, next_), tag);
    return next_++;
  }
  void cancel(std::uint64_t id) {
    for (auto it = pending_.begin(); it != pending_.end(); ++it) {
      if (it->first.second == id) {
        pending_.erase(it);
        return;
      }
    }
  }
  // The tags of the events up to `end`, in the order they run.
  std::vector<std::pair<TimeNs, int>> run_until(TimeNs end) {
    std::vector<std::pair<TimeNs, int>> out;
    while (!pending_.empty() && pending_.begin()->first.first <= end) {
      out.emplace_back(pending_.begin()->first.first, pending_.begin()->second);
      pending_.erase(pending_.begin());
    }
    return out;
  }

 private:
  std::map<std::pair<TimeNs, std::uint64_t>, int> pending_;
  std::uint64_t next_ = 1;
};

TEST(Scheduler, RunsWhatAPlainOrderedQueueRunsUnderRandomSchedulingAndCancelling) {
  std::mt19937_64 rng(20261215);
  Scheduler s;
  ReferenceQueue ref;
  std::vector<std::pair<TimeNs, int>> ran;
  std::vector<Scheduler::EventId> ids;
  int tag = 0;
  TimeNs end = 0;
  for (int round = 0; round < 2000; ++round) {
    const int adds = static_cast<int>(rng() % 6);
    for (int k = 0; k < adds; ++k) {
      // Equal times are common: the tie-break by scheduling order is exercised.
      const TimeNs at = s.now() + static_cast<TimeNs>(rng() % 50);
      const int t = tag++;
      // Some actions carry more than std::function keeps in place (a heap-held capture).
      auto big = std::make_shared<std::vector<int>>(static_cast<std::size_t>(t % 3), t);
      const auto id = s.schedule_at(at, [&ran, &s, t, big] { ran.emplace_back(s.now(), t + 0 * static_cast<int>(big->size())); });
      EXPECT_EQ(ref.add(at, t), id);
      ids.push_back(id);
    }
    if (!ids.empty() && rng() % 3 == 0) {
      const auto id = ids[rng() % ids.size()];  // may have run or been cancelled already
      s.cancel(id);
      ref.cancel(id);
    }
    end += static_cast<TimeNs>(rng() % 30);
    ran.clear();
    s.run_until(end);
    ASSERT_EQ(ran, ref.run_until(end)) << "round " << round;
  }
  EXPECT_GT(tag, 4000);
}

TEST(Scheduler, AnActionsCapturesAreReleasedWhenItRunsOrItsCancelledEventIsDropped) {
  Scheduler s;
  auto held = std::make_shared<int>(0);
  s.schedule_at(10, [held] { ++*held; });
  const auto id = s.schedule_at(20, [held] { ++*held; });
  EXPECT_EQ(held.use_count(), 3);
  s.run_until(10);
  EXPECT_EQ(held.use_count(), 2);  // the run action is gone, the pending one stays
  s.cancel(id);
  EXPECT_EQ(s.next_event_time(), INT64_MAX);
  EXPECT_EQ(held.use_count(), 1);
  EXPECT_EQ(*held, 1);
}

}  // namespace
}  // namespace hil::bench
