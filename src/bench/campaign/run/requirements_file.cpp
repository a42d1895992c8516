#include "bench/campaign/run/requirements_file.hpp"

#include <map>
#include <optional>
#include <utility>

#include <fmt/format.h>

#include "bench/campaign/criteria/periodic.hpp"

namespace hil::bench::run {

namespace {

// A limit as YAML reads it back to the same double.
std::string number(double v) { return fmt::format("{}", v); }

}  // namespace

std::string requirements_file(const criteria::RunView& v) {
  const Criteria& c = v.scenario.criteria;
  // Per message: the limits the bench judged it against (jitter, latency) in us.
  std::map<std::pair<bool, std::uint32_t>, std::pair<std::string, std::pair<std::optional<double>, std::optional<double>>>> ids;
  for (const auto& msg : v.catalogue.db().messages) {
    if (!criteria::periodic::judged(v, msg)) continue;
    const analyzer::IdMetrics* im = v.metrics.find(msg.id, msg.extended);
    if (im == nullptr) continue;
    auto& entry = ids[{msg.extended, msg.id}];
    entry.first = msg.name;
    if (const auto lim = criteria::periodic::limit_for(c.jitter_max_ms, msg.name); lim && im->periods >= 2)
      entry.second.first = *lim * 1000.0;
    if (const auto lim = criteria::periodic::limit_for(c.latency_max_ms, msg.name); lim && im->latency.samples > 0)
      entry.second.second = *lim * 1000.0;
  }
  std::string ids_text;
  for (const auto& [key, entry] : ids) {
    const auto& [jitter_us, latency_us] = entry.second;
    if (!jitter_us && !latency_us) continue;
    ids_text += fmt::format("  - {{id: 0x{:03X}{}", key.second, key.first ? ", extended: true" : "");
    if (jitter_us) ids_text += fmt::format(", jitter_std_max_us: {}", number(*jitter_us));
    if (latency_us) ids_text += fmt::format(", latency_max_us: {}", number(*latency_us));
    ids_text += fmt::format("}}  # {}\n", entry.first);
  }
  if (!c.bus_load_max_pct && ids_text.empty()) return {};

  std::string s = fmt::format(
      "# The bus criteria of scenario {} as cananalyze requirements, written by hilbench after the run:\n"
      "#   cananalyze trace.bench --requirements requirements.yaml --out DIR\n"
      "# gives the pass/fail the bench gave each criterion (docs/bench.md):\n"
      "#   bus_load_max  -> bus.load_peak_max over 1000 ms windows\n"
      "#   jitter_max    -> jitter_std_max_us of each message the bench judged\n"
      "#   latency_max   -> latency_max_us (queue to start of frame, exact) of each message the bench judged\n"
      "# (a message whose sender had a fault, a supervisor message after a change of supervisor, or\n"
      "# one with fewer than two periods or no latency sample was not judged, and is not listed).\n"
      "# The other criteria read the vehicle's ground truth, the fault schedule or the host's timing,\n"
      "# which a bus trace does not hold.\n",
      v.scenario.name);
  if (c.bus_load_max_pct) {
    s += fmt::format("bus:\n  load_peak_max:\n    - {{window_ms: 1000, max: {}}}  # bus_load_max_pct: {}\n",
                     number(*c.bus_load_max_pct / 100.0), number(*c.bus_load_max_pct));
  }
  if (!ids_text.empty()) s += "ids:\n" + ids_text;
  return s;
}

}  // namespace hil::bench::run
