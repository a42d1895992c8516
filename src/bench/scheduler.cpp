#include "bench/scheduler.hpp"

#include <algorithm>
#include <climits>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench {

Scheduler::~Scheduler() {
  for (std::uint32_t i = 0; i < slots_; ++i) {
    Slot& s = chunks_[i / kChunkSlots][i % kChunkSlots];
    if (s.destroy != nullptr) s.destroy(s.storage);
  }
}

Scheduler::Slot& Scheduler::acquire_slow(TimeNs at_ns) {
  if (at_ns < now_ns_) {
    throw std::logic_error(
        fmt::format("event scheduled in the past: {} ns < now {} ns", at_ns, now_ns_));
  }
  if (next_seq_ >> (64 - kSlotBits) != 0) throw std::length_error("more than 2^40 events scheduled");
  std::uint32_t index;
  if (!free_.empty()) {
    index = free_.back();
    free_.pop_back();
  } else {
    if (slots_ > kSlotMask) throw std::length_error("more than 2^24 events waiting at once");
    if (slots_ == chunks_.size() * kChunkSlots) {
      chunks_.push_back(std::make_unique<Slot[]>(kChunkSlots));
      free_.reserve(chunks_.size() * kChunkSlots);  // release() never allocates
    }
    index = slots_++;
  }
  return take(index);
}

void Scheduler::release(Slot& s) {
  if (s.destroy != nullptr) s.destroy(s.storage);
  s.invoke = nullptr;
  s.destroy = nullptr;
  s.state = State::free;
  free_.push_back(static_cast<std::uint32_t>(s.id & kSlotMask));
  s.id = 0;
}

void Scheduler::cancel(EventId id) {
  const EventId index = id & kSlotMask;
  if (index >= slots_) return;
  Slot& s = slot_of(id);
  if (s.id != id || s.state != State::pending) return;
  if (s.destroy != nullptr) s.destroy(s.storage);
  s.destroy = nullptr;
  s.invoke = nullptr;
  s.state = State::cancelled;  // its entry stays in the heap until it comes to the top
  --pending_;
}

void Scheduler::drop_cancelled_head() {
  while (!heap_.empty()) {
    Slot& s = slot_of(heap_.front().id);
    if (s.state != State::cancelled) return;
    std::pop_heap(heap_.begin(), heap_.end(), Later{});
    heap_.pop_back();
    release(s);
  }
}

TimeNs Scheduler::next_event_time() {
  drop_cancelled_head();
  return heap_.empty() ? INT64_MAX : heap_.front().at_ns;
}

bool Scheduler::step() {
  drop_cancelled_head();
  if (heap_.empty()) return false;
  const Entry top = heap_.front();
  std::pop_heap(heap_.begin(), heap_.end(), Later{});
  heap_.pop_back();
  Slot& s = slot_of(top.id);
  s.state = State::running;  // cancel() of its own id is a no-op now
  --pending_;
  now_ns_ = top.at_ns;
  // The slot does not move while its action runs, even if the action schedules events.
  struct Done {
    Scheduler& self;
    Slot& slot;
    ~Done() { self.release(slot); }
  } done{*this, s};
  s.invoke(s.storage);
  return true;
}

std::uint64_t Scheduler::run_until(TimeNs end_ns) {
  std::uint64_t count = 0;
  while (next_event_time() <= end_ns) {
    step();
    ++count;
  }
  if (end_ns > now_ns_) now_ns_ = end_ns;
  return count;
}

}  // namespace hil::bench
