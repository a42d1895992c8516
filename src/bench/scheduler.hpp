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
// action of the bench does: a pointer and a few numbers), on the heap otherwise. A slot is
// one cache line: the action, one function that runs it (and destroys it after) or destroys
// it, and the id; free slots are linked through their id field, so neither scheduling nor
// running an event touches a line beside its slot's and the queue's. The
// queue orders only 16-byte entries (time, id); the id is the scheduling order in its high
// bits and the slot in its low bits, so cancel() finds its slot at once and marks it, and
// the entry is dropped when it comes to the front (lazy deletion).
//
// Where the entries wait: most of a simulation's events are timers that a periodic task
// or a fixed latency sets the same delay after now (a buffer reloaded one period after
// its frame, the plant's next step, an ISR's read): events scheduled with one delay come
// in nondecreasing time and increasing scheduling order, already sorted. Each such delay
// gets a lane, a FIFO ring (kLanes of them, given to a delay when a second entry with it
// comes while the first still waits); the other events go into the standard library's binary heap. The next
// event is the lowest (time, id) of the heap's top and the lanes' heads, so equal times
// still run in scheduling order, and a lane's timer costs no sift at all. A lane is given
// to another delay only while it is empty.
//
// The slot part was written by hand: std::function allocates for captures above 16 bytes
// and moves its callable on every sift of the heap, and std::move_only_function is C++23.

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
  /// Entries (cancelled ones not yet dropped included) waiting in lanes, not in the heap.
  std::size_t lane_entries() const {
    std::size_t n = 0;
    for (int k = 0; k < lanes_used_; ++k) n += lanes_[k].count;
    return n;
  }

 private:
  static constexpr unsigned kSlotBits = 24;  // up to 16.7 M events waiting at once
  static constexpr EventId kSlotMask = (EventId{1} << kSlotBits) - 1;
  static constexpr std::size_t kChunkSlots = 256;

  // What ops(storage, op) does with the slot's action: run it, then destroy it (even if it
  // throws); or only destroy it.
  enum class Op : std::uint8_t { run, destroy };
  // A slot's state follows from its two fields:
  //   pending    ops set, id the event's;
  //   cancelled  ops null, id the event's (its entry still waits in the queue);
  //   running    ops null, id kRunning (a cancel() of its own id finds no match);
  //   free       ops null, id the index of the next free slot (or kNoFree).
  // Real ids are at least 1 << kSlotBits (scheduling orders start at 1), so none of the
  // last two is ever a real id.
  struct alignas(64) Slot {
    alignas(std::max_align_t) unsigned char storage[kInlineBytes];
    void (*ops)(void*, Op) = nullptr;
    EventId id = 0;
  };
  static_assert(sizeof(Slot) == 64, "a slot is one cache line");
  static constexpr EventId kRunning = kSlotMask;
  static constexpr std::uint32_t kNoFree = UINT32_MAX;
  struct Entry {
    TimeNs at_ns;
    EventId id;  // also the tie-breaker: scheduling order (high bits)
  };
  static bool earlier(const Entry& a, const Entry& b) {
    return a.at_ns != b.at_ns ? a.at_ns < b.at_ns : a.id < b.id;
  }
  struct Later {
    bool operator()(const Entry& a, const Entry& b) const { return earlier(b, a); }
  };
  // Past every real entry: an id of all ones is never made (acquire() stops one short of
  // 2^40 scheduling orders).
  static constexpr Entry kNoEntry{INT64_MAX, ~EventId{0}};

  // A FIFO of entries scheduled with one delay, in (time, id) order.
  static constexpr int kLanes = 8;
  struct Lane {
    std::vector<Entry> ring;  // capacity a power of two (or 0)
    std::uint32_t head = 0;   // index of the first entry
    std::uint32_t count = 0;
    TimeNs tail_at_ns = INT64_MIN;  // time of the last entry pushed
  };

  Slot& slot_of(EventId id) { return chunks_[(id & kSlotMask) / kChunkSlots][(id & kSlotMask) % kChunkSlots]; }
  /// A free slot with a new id (state pending, no action yet).
  Slot& acquire(TimeNs at_ns) {
    if (at_ns < now_ns_ || free_head_ == kNoFree || ((next_seq_ + 1) >> (64 - kSlotBits)) != 0) {
      return acquire_slow(at_ns);
    }
    return take(free_head_);
  }
  /// acquire() that checks the time, makes slots and throws.
  Slot& acquire_slow(TimeNs at_ns);
  /// The free slot `index` (the head of the free list) taken, with a new id.
  Slot& take(std::uint32_t index) {
    Slot& s = chunks_[index / kChunkSlots][index % kChunkSlots];
    free_head_ = static_cast<std::uint32_t>(s.id);
    s.id = (next_seq_++ << kSlotBits) | index;
    return s;
  }
  /// The slot's action (if any) destroyed, the slot (number `index`) back on the free list.
  void release(Slot& s, std::uint32_t index) {
    if (s.ops != nullptr) {
      auto* ops = s.ops;
      s.ops = nullptr;
      ops(s.storage, Op::destroy);
    }
    s.id = free_head_;
    free_head_ = index;
  }
  static std::uint32_t index_of(EventId id) { return static_cast<std::uint32_t>(id & kSlotMask); }
  /// Queues the entry of a slot whose action is in place: into the lane of its delay, or
  /// the heap. On failure (no memory) the slot is released and the exception passed on.
  void push(TimeNs at_ns, EventId id) {
    const TimeNs delay = at_ns - now_ns_;
    for (int k = 0; k < lanes_used_; ++k) {
      if (lane_delay_[k] == delay) {
        Lane& l = lanes_[k];
        if (l.count != l.ring.size() && at_ns >= l.tail_at_ns) {
          l.ring[(l.head + l.count) & (l.ring.size() - 1)] = Entry{at_ns, id};
          if (l.count++ == 0) heads_[k] = Entry{at_ns, id};
          l.tail_at_ns = at_ns;
          lane_used_at_[k] = next_seq_;
          ++pending_;
          return;
        }
        break;
      }
    }
    push_other(at_ns, id, delay);
  }
  /// push() for an entry that its delay's lane does not take (out of line, so that a
  /// lane's timer is queued inline where it is scheduled).
  void push_other(TimeNs at_ns, EventId id, TimeNs delay);
  static std::size_t seen_index(TimeNs delay) {
    return static_cast<std::size_t>((static_cast<std::uint64_t>(delay) * 0x9E3779B97F4A7C15ULL) >> 60);
  }
  /// push() for a delay that may get a lane, or whose lane's ring is full.
  void push_slow(TimeNs at_ns, EventId id);
  /// The lane for `delay` with room for one more entry, or -1 (use the heap).
  int lane_for(TimeNs delay, TimeNs at_ns);
  /// The earliest entry not cancelled (cancelled ones in front are dropped on the way):
  /// -1 the heap's top, k lane k's head, -2 none.
  int front() {
    const int from = earliest();
    if (from == -2 || slot_of(entry_of(from).id).ops != nullptr) return from;
    return front_slow(from);
  }
  /// The least (time, id) of the heap's top and the lanes' heads, cancelled or not:
  /// -1 the heap's top, k lane k's head, -2 none.
  int earliest() const {
    int from = -2;
    Entry best = kNoEntry;
    if (!heap_.empty()) {
      best = heap_.front();
      from = -1;
    }
    for (int k = 0; k < lanes_used_; ++k) {
      if (earlier(heads_[k], best)) {
        best = heads_[k];
        from = k;
      }
    }
    return from;
  }
  /// front() whose earliest entry `from` was cancelled.
  int front_slow(int from);
  Entry entry_of(int from) const { return from < 0 ? heap_.front() : heads_[from]; }
  void pop(int from) {
    if (from < 0) {
      std::pop_heap(heap_.begin(), heap_.end(), Later{});
      heap_.pop_back();
      return;
    }
    Lane& l = lanes_[from];
    l.head = (l.head + 1) & static_cast<std::uint32_t>(l.ring.size() - 1);
    if (--l.count == 0) {
      heads_[from] = kNoEntry;
    } else {
      heads_[from] = l.ring[l.head];
      // The lane's next event runs a little later: its slot is fetched meanwhile.
      __builtin_prefetch(&slot_of(heads_[from].id));
    }
  }
  /// Runs the entry front() returned.
  void run_front(int from) {
    const Entry top = entry_of(from);
    pop(from);
    Slot& s = slot_of(top.id);
    auto* ops = s.ops;
    s.ops = nullptr;   // ops runs and then destroys the action
    s.id = kRunning;   // cancel() of its own id is a no-op now
    --pending_;
    now_ns_ = top.at_ns;
    // The slot does not move while its action runs, even if the action schedules events.
    struct Done {
      Scheduler& self;
      Slot& slot;
      std::uint32_t index;
      ~Done() { self.release(slot, index); }
    } done{*this, s, index_of(top.id)};
    ops(s.storage, Op::run);
  }

  std::vector<Entry> heap_;                      // std::push_heap order, by Later
  Lane lanes_[kLanes];
  Entry heads_[kLanes] = {kNoEntry, kNoEntry, kNoEntry, kNoEntry, kNoEntry, kNoEntry, kNoEntry, kNoEntry};
  TimeNs lane_delay_[kLanes] = {};               // the delay of lane k's entries
  EventId lane_used_at_[kLanes] = {};            // next_seq_ at its last push
  int lanes_used_ = 0;                           // lanes given a delay so far
  // Delays seen without a lane and the time of the last entry with each (lane_for()).
  TimeNs seen_delay_[16] = {-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1};
  TimeNs seen_at_ns_[16] = {};
  std::vector<std::unique_ptr<Slot[]>> chunks_;  // kChunkSlots slots each; never move
  std::uint32_t free_head_ = kNoFree;            // the first free slot (linked by their ids)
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
    s.ops = [](void* p, Op op) {
      Fn* f = std::launder(static_cast<Fn*>(p));
      if constexpr (std::is_trivially_destructible_v<Fn>) {
        if (op == Op::run) (*f)();
      } else if (op == Op::run) {
        struct Destroy {
          Fn* f;
          ~Destroy() { f->~Fn(); }
        } destroy{f};
        (*f)();
      } else {
        f->~Fn();
      }
    };
  } else {
    Fn* held = nullptr;
    try {
      held = new Fn(std::forward<F>(action));
    } catch (...) {
      release(s, index_of(s.id));
      throw;
    }
    ::new (static_cast<void*>(s.storage)) Fn*(held);
    s.ops = [](void* p, Op op) {
      Fn* f = *std::launder(static_cast<Fn**>(p));
      if (op == Op::run) {
        const std::unique_ptr<Fn> owned(f);  // deleted after the run, even if it throws
        (*f)();
      } else {
        delete f;
      }
    };
  }
  push(at_ns, s.id);
  return s.id;
}

}  // namespace hil::bench
