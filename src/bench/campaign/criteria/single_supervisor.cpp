// The criterion single_supervisor (bench/campaign/criteria/criterion.hpp): one node in
// charge at a time, measured from the TASK frames of the bus trace.
#include "bench/campaign/criteria/single_supervisor.hpp"

#include <algorithm>
#include <set>

#include <fmt/format.h>

#include "bench/campaign/criteria/criterion.hpp"

namespace hil::bench::criteria {

SupervisorOverlap measure_supervisors(const std::vector<TaskIssue>& tasks, std::int64_t period_ns) {
  struct Span {
    int node;
    std::int64_t from, to;
  };
  std::vector<Span> spans;
  std::vector<std::size_t> open(16, SIZE_MAX);  // per IssuingNode (4 bits): its current span
  SupervisorOverlap o;
  std::set<int> issuers;
  int prev = -1;
  for (const TaskIssue& t : tasks) {
    issuers.insert(t.issuer);
    if (prev >= 0 && t.issuer != prev) ++o.changes;
    prev = t.issuer;
    const auto k = static_cast<std::size_t>(t.issuer & 15);
    if (open[k] != SIZE_MAX && t.t_ns - spans[open[k]].to <= 3 * period_ns) {
      spans[open[k]].to = t.t_ns;
    } else {
      open[k] = spans.size();
      spans.push_back({t.issuer, t.t_ns, t.t_ns});
    }
  }
  o.issuers = static_cast<int>(issuers.size());
  for (std::size_t i = 0; i < spans.size(); ++i) {
    for (std::size_t j = i + 1; j < spans.size(); ++j) {
      const Span& a = spans[i];  // spans are in order of their start
      const Span& b = spans[j];
      if (a.node == b.node || b.from > a.to) continue;
      const std::int64_t both = b.to <= a.to ? (b.to - b.from) + period_ns : a.to - b.from;
      if (both > o.longest_ns) {
        o.longest_ns = both;
        o.first = a.node;
        o.second = b.node;
        o.at_ns = b.from;
      }
    }
  }
  return o;
}

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  const can::Message& task = v.catalogue.message(agv_names::kTask);
  std::vector<TaskIssue> tasks;
  Decoded d;
  for (const auto& tf : v.trace.frames_all_) {
    if (tf.frame.is_error() || tf.frame.id != task.id || !v.catalogue.decode(tf.frame, d)) continue;
    tasks.push_back({tf.time_ns, static_cast<int>(d.get(agv_names::kIssuingNode))});
  }
  const std::int64_t period = static_cast<std::int64_t>(task.cycle_time_ms.value_or(100)) * kMs;
  const SupervisorOverlap o = measure_supervisors(tasks, period);
  const double ms = static_cast<double>(o.longest_ns) / 1e6;
  const double lim = static_cast<double>(kHandoverWindowNs) / 1e6;
  std::string evidence = fmt::format("{} TASK frames from {} issuer{}, {} issuer change{}", tasks.size(), o.issuers,
                                     o.issuers == 1 ? "" : "s", o.changes, o.changes == 1 ? "" : "s");
  if (o.longest_ns > 0) {
    evidence += fmt::format("; nodes {} and {} both issued TASK from {:.3f} s", o.first, o.second, to_s(o.at_ns));
  }
  out.push_back(found_at(judge("single_supervisor", ms <= lim, ms, lim, "ms", evidence), o.longest_ns > 0 ? o.at_ns : -1));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"single_supervisor", "single_supervisor", {true, false, false, false},
                     "`true` (the default; `false` turns it off): at most one node issues TASK at a time, measured from the trace's TASK frames (IssuingNode); at a handover both may issue for at most 50 ms (the new node issues at once, the old one stops at its next 25 ms supervise cycle after hearing it). A node issues from its first to its last TASK of a run with gaps of at most three TASK periods; a run inside another node's run (no handover) counts its length plus one period, so one stray TASK fails.",
    {read, evaluate, describe, nullptr, true}};

}  // namespace

extern const Criterion& single_supervisor;
const Criterion& single_supervisor = unit;

}  // namespace hil::bench::criteria
