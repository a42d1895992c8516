#pragma once
// The bench's one event queue. Everything simulated (plant steps, node tasks, sensor
// samples, bus events) is an event at an int64 nanosecond time. Events at equal times run
// in the order they were scheduled, so a run is deterministic.
//
// In virtual time run_until() runs events as fast as the machine allows. Real-time pacing
// against CLOCK_MONOTONIC is layered on top (see realtime.hpp when present): the queue
// itself knows nothing of wall-clock time.
//
// Cost: an event's action lives in a slot that does not move while it waits (slots are
// allocated in chunks and reused), constructed in place when it fits kInlineBytes (every
// action of the bench does: a pointer and a few numbers), on the heap otherwise. The
// queue orders only 16-byte entries (time, id) with the standard library's binary heap;
// the id is the scheduling order in its high bits and the slot in its low bits, so
// cancel() finds its slot at once and marks it, and the entry is dropped when it comes to
// the top. The slot part was written by hand: std::function allocates for captures above
// 16 bytes and moves its callable on every sift of the heap, and std::move_only_function
// is C++23.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "can/frame.hpp"

namespace hil::bench {

using can::TimeNs;

class Scheduler {
 public:
  using EventId = std::uint64_t;
  /// Actions up to this size (and alignment up to max_align_t) are stored in place.
  static constexpr std::size_t kInlineBytes = 48;

  Scheduler() = default;
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;
  ~Scheduler();

  /// Current simulated time: the time of the event being run, or of the last one run.
  TimeNs now() const { return now_ns_; }

  /// Schedules `action` (anything callable as action()) at absolute time `at_ns` (not
  /// before now()); returns an id that cancel() accepts. Throws std::logic_error for a
  /// time in the past.
  template <class F>
  EventId schedule_at(TimeNs at_ns, F&& action);
  template <class F>
  EventId schedule_after(TimeNs delay_ns, F&& action) {
    return schedule_at(now_ns_ + delay_ns, std::forward<F>(action));
  }
  /// Cancels a pending event (its action is destroyed at once); a no-op if it already
  /// ran, is running or was cancelled.
  void cancel(EventId id);

  /// Runs every event with time <= end_ns, then sets now() to end_ns.
  /// Returns the number of events run.
  std::uint64_t run_until(TimeNs end_ns);
  /// Runs the single next event, if any; returns false when the queue is empty.
  bool step();
  /// Time of the next pending event, or INT64_MAX when none.
  TimeNs next_event_time();

  bool empty() { return next_event_time() == INT64_MAX; }
  /// Events scheduled and neither run nor cancelled.
  std::size_t pending() const { return pending_; }

 private:
  static constexpr unsigned kSlotBits = 24;  // up to 16.7 M events waiting at once
  static constexpr EventId kSlotMask = (EventId{1} << kSlotBits) - 1;
  static constexpr std::size_t kChunkSlots = 256;

  enum class State : std::uint8_t { free, pending, cancelled, running };
  struct Slot {
    EventId id = 0;
    void (*invoke)(void*) = nullptr;
    void (*destroy)(void*) = nullptr;  // null: nothing to destroy
    State state = State::free;
    alignas(std::max_align_t) unsigned char storage[kInlineBytes];
  };
  struct Entry {
    TimeNs at_ns;
    EventId id;  // also the tie-breaker: scheduling order (high bits)
  };
  struct Later {
    bool operator()(const Entry& a, const Entry& b) const {
      return a.at_ns != b.at_ns ? a.at_ns > b.at_ns : a.id > b.id;
    }
  };

  Slot& slot_of(EventId id) { return chunks_[(id & kSlotMask) / kChunkSlots][(id & kSlotMask) % kChunkSlots]; }
  /// A free slot with a new id (state pending, no action yet).
  Slot& acquire(TimeNs at_ns) {
    if (at_ns < now_ns_ || free_.empty() || (next_seq_ >> (64 - kSlotBits)) != 0) return acquire_slow(at_ns);
    const std::uint32_t index = free_.back();
    free_.pop_back();
    return take(index);
  }
  /// acquire() that checks the time, makes slots and throws.
  Slot& acquire_slow(TimeNs at_ns);
  Slot& take(std::uint32_t index) {
    Slot& s = chunks_[index / kChunkSlots][index % kChunkSlots];
    s.id = (next_seq_++ << kSlotBits) | index;
    s.state = State::pending;
    return s;
  }
  /// The slot's action destroyed, the slot back on the free list.
  void release(Slot& s);
  void push(TimeNs at_ns, EventId id) {
    try {
      heap_.push_back(Entry{at_ns, id});
    } catch (...) {
      release(slot_of(id));
      throw;
    }
    std::push_heap(heap_.begin(), heap_.end(), Later{});
    ++pending_;
  }
  void drop_cancelled_head();

  std::vector<Entry> heap_;                      // std::push_heap order, by Later
  std::vector<std::unique_ptr<Slot[]>> chunks_;  // kChunkSlots slots each; never move
  std::vector<std::uint32_t> free_;              // free slot indices
  std::uint32_t slots_ = 0;                      // slots made so far
  std::size_t pending_ = 0;
  EventId next_seq_ = 1;
  TimeNs now_ns_ = 0;
};

template <class F>
Scheduler::EventId Scheduler::schedule_at(TimeNs at_ns, F&& action) {
  using Fn = std::decay_t<F>;
  static_assert(std::is_invocable_v<Fn&>, "an event's action is called with no arguments");
  Slot& s = acquire(at_ns);
  constexpr bool in_place = sizeof(Fn) <= kInlineBytes && alignof(Fn) <= alignof(std::max_align_t) &&
                            std::is_nothrow_constructible_v<Fn, F&&>;
  if constexpr (in_place) {
    ::new (static_cast<void*>(s.storage)) Fn(std::forward<F>(action));
    s.invoke = [](void* p) { (*std::launder(static_cast<Fn*>(p)))(); };
    if constexpr (!std::is_trivially_destructible_v<Fn>) {
      s.destroy = [](void* p) { std::launder(static_cast<Fn*>(p))->~Fn(); };
    }
  } else {
    Fn* held = nullptr;
    try {
      held = new Fn(std::forward<F>(action));
    } catch (...) {
      release(s);
      throw;
    }
    ::new (static_cast<void*>(s.storage)) Fn*(held);
    s.invoke = [](void* p) { (**std::launder(static_cast<Fn**>(p)))(); };
    s.destroy = [](void* p) { delete *std::launder(static_cast<Fn**>(p)); };
  }
  push(at_ns, s.id);
  return s.id;
}

}  // namespace hil::bench
