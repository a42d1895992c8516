#include "bench/scheduler.hpp"

#include <algorithm>
#include <climits>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::bench {

Scheduler::EventId Scheduler::schedule_at(TimeNs at_ns, Action action) {
  if (at_ns < now_ns_) {
    throw std::logic_error(
        fmt::format("event scheduled in the past: {} ns < now {} ns", at_ns, now_ns_));
  }
  const EventId id = next_id_++;
  std::uint32_t slot = 0;
  if (!free_slots_.empty()) {
    slot = free_slots_.back();
    free_slots_.pop_back();
    actions_[slot] = std::move(action);
  } else {
    slot = static_cast<std::uint32_t>(actions_.size());
    actions_.push_back(std::move(action));
  }
  queue_.push(Key{at_ns, id, slot});
  return id;
}

void Scheduler::cancel(EventId id) {
  auto it = std::lower_bound(cancelled_.begin(), cancelled_.end(), id);
  if (it == cancelled_.end() || *it != id) cancelled_.insert(it, id);
}

void Scheduler::drop_cancelled_head() {
  while (!queue_.empty() && !cancelled_.empty()) {
    auto it = std::lower_bound(cancelled_.begin(), cancelled_.end(), queue_.top().id);
    if (it == cancelled_.end() || *it != queue_.top().id) return;
    cancelled_.erase(it);
    pop_head();
  }
}

void Scheduler::pop_head() {
  const std::uint32_t slot = queue_.top().slot;
  queue_.pop();
  actions_[slot] = nullptr;  // a cancelled action's captures go now, as they did with the event
  free_slots_.push_back(slot);
}

TimeNs Scheduler::next_event_time() {
  drop_cancelled_head();
  return queue_.empty() ? INT64_MAX : queue_.top().at_ns;
}

bool Scheduler::step() {
  drop_cancelled_head();
  if (queue_.empty()) return false;
  // Move the action out and free its slot before running it: it may schedule new events.
  const Key key = queue_.top();
  queue_.pop();
  Action action = std::move(actions_[key.slot]);
  actions_[key.slot] = nullptr;
  free_slots_.push_back(key.slot);
  now_ns_ = key.at_ns;
  action();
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
