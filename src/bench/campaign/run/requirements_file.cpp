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
  // The settings as their units read them (criteria/bus_load_max.cpp, jitter_max.cpp,
  // latency_max.cpp); nullptr when the scenario does not judge them.
  const Criteria& c = v.scenario.criteria;
  const double* bus_load_max_pct = c.find<double>("bus_load_max_pct");
  const criteria::setting::MessageLimits* jitter = c.find<criteria::setting::MessageLimits>("jitter_max_ms");
  const criteria::setting::MessageLimits* latency = c.find<criteria::setting::MessageLimits>("latency_max_ms");
  // Per message: the limits the bench judged it against (jitter, latency) in us.
  std::map<std::pair<bool, std::uint32_t>, std::pair<std::string, std::pair<std::optional<double>, std::optional<double>>>> ids;
  for (const auto& msg : v.catalogue.db().messages) {
    if (!criteria::periodic::judged(v, msg)) continue;
    const analyzer::IdMetrics* im = v.metrics.find(msg.id, msg.extended);
    if (im == nullptr) continue;
    auto& entry = ids[{msg.extended, msg.id}];
    entry.first = msg.name;
    if (const auto lim = jitter ? jitter->limit_for(msg.name) : std::nullopt; lim && im->periods >= 2)
      entry.second.first = *lim * 1000.0;
    if (const auto lim = latency ? latency->limit_for(msg.name) : std::nullopt; lim && im->latency.samples > 0)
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
  if (bus_load_max_pct == nullptr && ids_text.empty()) return {};

  std::string s = fmt::format(
      "# The bus criteria of scenario {} as cananalyze requirements, written by hilbench after the run:\n"
      "#   cananalyze trace.bench --dbc DBC --requirements requirements.yaml --out DIR\n"
      "# gives the pass/fail the bench gave each criterion (docs/bench.md):\n"
      "#   bus_load_max  -> bus.load_peak_max over 1000 ms windows\n"
      "#   jitter_max    -> jitter_std_max_us of each message the bench judged\n"
      "#   latency_max   -> latency_max_us (queue to start of frame, exact) of each message the bench judged\n"
      "# (a message whose sender had a fault, a supervisor message after a change of supervisor, or\n"
      "# one with fewer than two periods or no latency sample was not judged, and is not listed).\n"
      "# The other criteria read the vehicle's ground truth, the fault schedule or the host's timing,\n"
      "# which a bus trace does not hold.\n",
      v.scenario.name);
  if (bus_load_max_pct != nullptr) {
    s += fmt::format("bus:\n  load_peak_max:\n    - {{window_ms: 1000, max: {}}}  # bus_load_max_pct: {}\n",
                     number(*bus_load_max_pct / 100.0), number(*bus_load_max_pct));
  }
  if (!ids_text.empty()) s += "ids:\n" + ids_text;
  // The signals the scenario names for its plots (the campaign's plot_signals), so that
  // cananalyze's report.html plots what the bench's does; without them both plot the same
  // defaults (analyzer/signals.hpp) and the file needs no DBC.
  if (!v.scenario.plot_signals.empty()) {
    s += "# The signals the bench's report.html plots for this scenario (names resolved with --dbc).\nplot_signals:\n";
    for (const Scenario::PlotSignal& ps : v.scenario.plot_signals) s += fmt::format("  - {}.{}\n", ps.message, ps.signal);
  }
  return s;
}

}  // namespace hil::bench::run
