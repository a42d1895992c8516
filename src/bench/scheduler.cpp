#include "bench/scheduler.hpp"

#include <algorithm>
#include <climits>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench {

Scheduler::~Scheduler() {
  for (std::uint32_t i = 0; i < slots_; ++i) {
    Slot& s = chunks_[i / kChunkSlots][i % kChunkSlots];
    if (s.ops != nullptr) s.ops(s.storage, Op::destroy);  // still pending
  }
}

Scheduler::Slot& Scheduler::acquire_slow(TimeNs at_ns) {
  if (at_ns < now_ns_) {
    throw std::logic_error(
        fmt::format("event scheduled in the past: {} ns < now {} ns", at_ns, now_ns_));
  }
  if ((next_seq_ + 1) >> (64 - kSlotBits) != 0) throw std::length_error("2^40 - 1 events scheduled");
  if (free_head_ == kNoFree) {
    // Index kSlotMask is never made: its id field would read as kRunning.
    if (slots_ >= kSlotMask) throw std::length_error("more than 2^24 - 1 events waiting at once");
    if (slots_ == chunks_.size() * kChunkSlots) chunks_.push_back(std::make_unique<Slot[]>(kChunkSlots));
    Slot& s = chunks_[slots_ / kChunkSlots][slots_ % kChunkSlots];
    s.id = kNoFree;
    free_head_ = slots_++;
  }
  return take(free_head_);
}

void Scheduler::cancel(EventId id) {
  const EventId index = id & kSlotMask;
  if (index >= slots_) return;
  Slot& s = slot_of(id);
  if (s.id != id || s.ops == nullptr) return;
  auto* ops = s.ops;
  s.ops = nullptr;  // cancelled: its entry stays in the queue until it comes to the front
  ops(s.storage, Op::destroy);
  --pending_;
}

void Scheduler::push_other(TimeNs at_ns, EventId id, TimeNs delay) {
  // A delay whose entries overlap gets a lane (lane_for()); the others go to the heap.
  // Nothing waiting: nothing to overlap with.
  if (pending_ != 0) {
    const std::size_t h = seen_index(delay);
    if (seen_delay_[h] == delay && seen_at_ns_[h] > now_ns_) {
      push_slow(at_ns, id);
      return;
    }
    seen_delay_[h] = delay;
    seen_at_ns_[h] = at_ns;
  }
  try {
    heap_.push_back(Entry{at_ns, id});
  } catch (...) {
    release(slot_of(id), index_of(id));
    throw;
  }
  std::push_heap(heap_.begin(), heap_.end(), Later{});
  ++pending_;
}

void Scheduler::push_slow(TimeNs at_ns, EventId id) {
  try {
    const int k = lane_for(at_ns - now_ns_, at_ns);
    if (k < 0) {
      heap_.push_back(Entry{at_ns, id});
      std::push_heap(heap_.begin(), heap_.end(), Later{});
    } else {
      Lane& l = lanes_[k];
      l.ring[(l.head + l.count) & (l.ring.size() - 1)] = Entry{at_ns, id};
      if (l.count++ == 0) heads_[k] = Entry{at_ns, id};
      l.tail_at_ns = at_ns;
      lane_used_at_[k] = next_seq_;
    }
  } catch (...) {
    release(slot_of(id), index_of(id));
    throw;
  }
  ++pending_;
}

int Scheduler::lane_for(TimeNs delay, TimeNs at_ns) {
  int k = 0;
  while (k < lanes_used_ && lane_delay_[k] != delay) ++k;
  if (k == lanes_used_) {
    // A lane pays only for a delay whose entries overlap: given when an entry comes while
    // the last one with its delay (as far as this small table knows) still waits. Others,
    // such as the bus's one frame end at a time, stay in the heap.
    const std::size_t h = seen_index(delay);
    const bool overlaps = seen_delay_[h] == delay && seen_at_ns_[h] > now_ns_;
    seen_delay_[h] = delay;
    seen_at_ns_[h] = at_ns;
    if (!overlaps) return -1;
    if (lanes_used_ < kLanes) {
      k = lanes_used_++;
    } else {
      // The empty lane pushed to longest ago, if any.
      k = -1;
      for (int j = 0; j < kLanes; ++j) {
        if (lanes_[j].count == 0 && (k < 0 || lane_used_at_[j] < lane_used_at_[k])) k = j;
      }
      if (k < 0) return -1;
    }
    lane_delay_[k] = delay;
    lanes_[k].head = 0;
    lanes_[k].tail_at_ns = INT64_MIN;
  }
  Lane& l = lanes_[k];
  if (at_ns < l.tail_at_ns) return -1;  // not after the lane's last: the heap keeps order
  if (l.count == l.ring.size()) {
    std::vector<Entry> grown(l.ring.empty() ? 16 : 2 * l.ring.size());
    for (std::uint32_t i = 0; i < l.count; ++i) grown[i] = l.ring[(l.head + i) & (l.ring.size() - 1)];
    l.ring.swap(grown);
    l.head = 0;
  }
  return k;
}

int Scheduler::front_slow(int from) {
  for (;;) {
    const EventId id = entry_of(from).id;
    pop(from);
    release(slot_of(id), index_of(id));
    from = earliest();
    if (from == -2 || slot_of(entry_of(from).id).ops != nullptr) return from;
  }
}

TimeNs Scheduler::next_event_time() {
  const int from = front();
  return from == -2 ? INT64_MAX : entry_of(from).at_ns;
}

bool Scheduler::step() {
  const int from = front();
  if (from == -2) return false;
  run_front(from);
  return true;
}

std::uint64_t Scheduler::run_until(TimeNs end_ns) {
  std::uint64_t count = 0;
  for (int from = front(); from != -2 && entry_of(from).at_ns <= end_ns; from = front()) {
    run_front(from);
    ++count;
  }
  if (end_ns > now_ns_) now_ns_ = end_ns;
  return count;
}

}  // namespace hil::bench
