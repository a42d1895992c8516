// The criterion no_error_passive (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  // Injected error bursts raise every receiver's REC too: transitions inside an
  // injection window (a bus-off fault until its node has gone bus-off, + 1 s; frame
  // corruption while it lasts, + 1 s) count as injected.
  std::vector<std::pair<TimeNs, TimeNs>> windows;
  for (const Fault& f : v.scenario.faults) {
    if (f.kind == Fault::Kind::frame_corruption) {
      windows.push_back({f.at_ns, f.until_ns.value_or(INT64_MAX - kS) + kS});
    } else if (f.kind == Fault::Kind::bus_off) {
      const int ci = v.ctrl[static_cast<std::size_t>(f.node - 1)];
      TimeNs off = f.until_ns.value_or(INT64_MAX - kS);
      for (const auto& tr : v.trace.transitions_) {
        if (tr.ctrl == ci && tr.to == static_cast<int>(can::ControllerState::bus_off) && tr.t_ns >= f.at_ns) {
          off = std::min(off, tr.t_ns);
          break;
        }
      }
      windows.push_back({f.at_ns, off + kS});
    }
  }
  std::set<int> bad;
  int injected = 0;
  for (const auto& tr : v.trace.transitions_) {
    if (tr.to < static_cast<int>(can::ControllerState::error_passive)) continue;
    int node = 0;
    for (int n = 1; n <= kNodeCount; ++n)
      if (v.ctrl[static_cast<std::size_t>(n - 1)] == tr.ctrl) node = n;
    const bool in_window = std::any_of(windows.begin(), windows.end(), [&](const auto& w) {
      return tr.t_ns >= w.first && tr.t_ns <= w.second;
    });
    if (v.faulted.count(node) || in_window || v.corruption_everywhere) {
      ++injected;
      continue;
    }
    bad.insert(node);
  }
  std::string who;
  for (int n : bad) who += fmt::format(" {}", n);
  out.push_back(judge("no_error_passive", bad.empty(), static_cast<double>(bad.size()), 0, "nodes",
                      bad.empty() ? fmt::format("no node went error-passive or bus-off outside an injected fault "
                                                "({} transitions inside injection windows)", injected)
                                  : "error-passive or bus-off without an injected fault: nodes" + who));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"no_error_passive", "no_error_passive", {true, false, false, true},
                     "`true`: no controller goes error-passive or bus-off outside an injected fault (its window + 1 s).",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& no_error_passive;
const Criterion& no_error_passive = unit;

}  // namespace hil::bench::criteria
