#pragma once
// The bench's one event queue. Everything simulated (plant steps, node tasks, sensor
// samples, bus events) is an event at an int64 nanosecond time. Events at equal times run
// in the order they were scheduled, so a run is deterministic.
//
// In virtual time run_until() runs events as fast as the machine allows. Real-time pacing
// against CLOCK_MONOTONIC is layered on top (see realtime.hpp when present): the queue
// itself knows nothing of wall-clock time.

#include <cstdint>
#include <functional>
#include <queue>
#include <vector>

#include "can/frame.hpp"

namespace hil::bench {

using can::TimeNs;

class Scheduler {
 public:
  using Action = std::function<void()>;
  using EventId = std::uint64_t;

  /// Current simulated time: the time of the event being run, or of the last one run.
  TimeNs now() const { return now_ns_; }

  /// Schedules `action` at absolute time `at_ns` (not before now()); returns an id
  /// that cancel() accepts.
  EventId schedule_at(TimeNs at_ns, Action action);
  EventId schedule_after(TimeNs delay_ns, Action action) {
    return schedule_at(now_ns_ + delay_ns, std::move(action));
  }
  /// Cancels a pending event; a no-op if it already ran or was cancelled.
  void cancel(EventId id);

  /// Runs every event with time <= end_ns, then sets now() to end_ns.
  /// Returns the number of events run.
  std::uint64_t run_until(TimeNs end_ns);
  /// Runs the single next event, if any; returns false when the queue is empty.
  bool step();
  /// Time of the next pending event, or INT64_MAX when none.
  TimeNs next_event_time();

  bool empty() { return next_event_time() == INT64_MAX; }
  std::size_t pending() const { return queue_.size(); }

 private:
  // The heap holds small keys; the actions wait in slots (reused through a free list), so
  // reordering the heap moves 24 bytes per entry and never a std::function.
  struct Key {
    TimeNs at_ns;
    EventId id;  // also the tie-breaker: scheduling order
    std::uint32_t slot;
  };
  struct Later {
    bool operator()(const Key& a, const Key& b) const {
      return a.at_ns != b.at_ns ? a.at_ns > b.at_ns : a.id > b.id;
    }
  };
  void drop_cancelled_head();
  void pop_head();

  std::priority_queue<Key, std::vector<Key>, Later> queue_;
  std::vector<Action> actions_;
  std::vector<std::uint32_t> free_slots_;
  std::vector<EventId> cancelled_;  // sorted ids of pending cancelled events
  EventId next_id_ = 1;
  TimeNs now_ns_ = 0;
};

}  // namespace hil::bench
