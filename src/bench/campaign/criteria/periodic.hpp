#pragma once
// What jitter_max and latency_max judge: the periodic messages whose sender had no fault
// injected (a crashed sender's gap is the fault, not jitter); supervisor messages only
// when the supervisor never changed, wheel commands only to wheels without a fault.

#include <string>

#include "bench/campaign/criteria/criterion.hpp"

namespace hil::bench::criteria::periodic {

inline bool judged(const RunView& v, const can::Message& msg) {
  if (!msg.cycle_time_ms) return false;
  if (msg.name == agv_names::kTask) return !v.trace.leader_changed_;
  for (int w = 1; w <= 4; ++w) {
    if (msg.name == agv_names::wheel_command(w)) return !v.trace.leader_changed_ && !v.faulted.count(w);
  }
  const int sender = v.catalogue.node_number(msg.sender);
  const auto si = static_cast<std::size_t>(sender - 1);
  return sender != 0 && !v.faulted.count(sender) &&
         (v.scenario.nodes[si] == NodeMode::emulated || (v.scenario.nodes[si] == NodeMode::external && v.scenario.played_outside(si)));
}

}  // namespace hil::bench::criteria::periodic
