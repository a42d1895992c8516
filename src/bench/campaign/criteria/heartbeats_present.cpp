// The criterion heartbeats_present (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>
#include "bench/campaign/criteria/uncertainty.hpp"
#include "bench/nodes/supervisor.hpp"

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  // Each node's longest gap with its own U: a node played outside the bench is stamped
  // late by the host's delay, so its gap is off by up to D_max (criteria/uncertainty.hpp);
  // an emulated node runs in bench time (U = 0). The verdict is the worst node's.
  const double lim = static_cast<double>(kHeartbeatTimeoutNs) / 1e6;
  const double u_outside = uncertainty::gap_ms(v.result.host);
  Judgement worst{"heartbeats_present", Verdict::pass, 0.0, lim, "ms", "", 0.0};
  int worst_node = 0;
  std::vector<std::string> named;  // the heartbeats that did not pass
  auto rank = [](Verdict x) { return x == Verdict::fail ? 2 : x == Verdict::inconclusive ? 1 : 0; };
  for (int n = 1; n <= kNodeCount; ++n) {
    if (v.ctrl[static_cast<std::size_t>(n - 1)] < 0 || v.faulted.count(n)) continue;
    const std::uint32_t id = v.catalogue.message(agv_names::heartbeat(n)).id;
    TimeNs last = 0, gap = 0;
    for (const auto& tf : v.trace.frames_all_) {
      if (tf.frame.id != id || tf.frame.is_error()) continue;
      gap = std::max(gap, tf.time_ns - last);
      last = tf.time_ns;
    }
    gap = std::max(gap, v.end_ns - last);
    const double ms = static_cast<double>(gap) / 1e6;
    const double u = v.scenario.played_outside(static_cast<std::size_t>(n - 1)) ? u_outside : 0.0;
    const Verdict verdict = hil::decide_at_most(ms, u, lim);
    if (verdict != Verdict::pass) named.push_back(agv_names::heartbeat(n));
    if (rank(verdict) > rank(worst.verdict) || (rank(verdict) == rank(worst.verdict) && ms > worst.measured)) {
      worst = {"heartbeats_present", verdict, ms, lim, "ms", "", u};
      worst_node = n;
    }
  }
  worst.evidence = fmt::format("longest heartbeat gap of any present node (start and end of run included): node {}",
                               worst_node);
  if (worst.uncertainty > 0) {
    worst.evidence += fmt::format(" (played outside the bench: U = host delay max {} ms)",
                                  format_number(v.result.host.delay_max_ms));
  }
  worst.messages = std::move(named);
  out.push_back(std::move(worst));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"heartbeats_present", "heartbeats_present", {true, false, false, false},
                     "`true`: every present node without a fault is heard at least every heartbeat timeout (600 ms), start and end of the run included.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& heartbeats_present;
const Criterion& heartbeats_present = unit;

}  // namespace hil::bench::criteria
