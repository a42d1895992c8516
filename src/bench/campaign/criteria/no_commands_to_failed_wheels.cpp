// The criterion no_commands_to_failed_wheels (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>
#include "bench/nodes/supervisor.hpp"

namespace hil::bench::criteria {

namespace {

/// The wheel nodes that must get no command once their fault is seen, with where each was
/// written.
struct Wheels {
  std::vector<int> nodes;
  std::vector<yaml_input::Place> at;
};

void evaluate(const RunView& v, const Wheels& wheels, std::vector<Judgement>& out) {
  std::size_t after = 0, before = 0;
  std::string detail;
  TimeNs from_any = INT64_MAX;
  for (int w : wheels.nodes) {
    TimeNs from = INT64_MAX;
    for (const Fault& f : v.scenario.faults) {
      if ((f.kind == Fault::Kind::bus_off || f.kind == Fault::Kind::node_crash) && f.node == w) {
        from = std::min(from, f.at_ns);
      }
    }
    // The supervisor needs the heartbeat timeout (600 ms) plus one 25 ms cycle to see it.
    const TimeNs grace = from == INT64_MAX ? 0 : from + kHeartbeatTimeoutNs + 100 * kMs;
    from_any = std::min(from_any, grace);
    const auto& times = v.trace.cmd_times_[static_cast<std::size_t>(w - 1)];
    const auto n_after = static_cast<std::size_t>(std::count_if(times.begin(), times.end(), [&](TimeNs t) { return t >= grace; }));
    after += n_after;
    before += times.size() - n_after;
    detail += fmt::format("{}{}: {} after {:.2f} s", detail.empty() ? "" : "; ", agv_names::wheel_command(w), n_after,
                          to_s(grace));
  }
  out.push_back(judge("no_commands_to_failed_wheels", after == 0, static_cast<double>(after), 0, "frames",
                      fmt::format("{} ({} before the fault was seen)", detail, before)));
}

std::optional<Wheels> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const Wheels*) {
  Wheels wheels;
  if (!value.IsSequence()) {
    ctx.errors.error(value, path, "expected a list of wheel nodes 1..4");
    return std::nullopt;
  }
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (auto id = ctx.errors.integer_value(value[i], fmt::format("{}[{}]", path, i), 1, 4)) {
      wheels.nodes.push_back(static_cast<int>(*id));
      wheels.at.push_back(yaml_input::place_of(value[i]));
    }
  }
  if (wheels.nodes.empty()) return std::nullopt;  // `[]`: nothing to judge
  return wheels;
}

// A wheel node without a fault of its own gets commands all along: the criterion would
// fail at run time for a mistake of the campaign, so it is one of `hilbench check`.
void check(const Scenario& scenario, const Wheels& wheels, const std::string& path, yaml_input::Collector& errors) {
  for (std::size_t i = 0; i < wheels.nodes.size(); ++i) {
    const int w = wheels.nodes[i];
    const bool faulted = std::any_of(scenario.faults.begin(), scenario.faults.end(), [&](const Fault& f) {
      return (f.kind == Fault::Kind::bus_off || f.kind == Fault::Kind::node_crash) && f.node == w;
    });
    if (!faulted) {
      errors.error(wheels.at[i], fmt::format("{}.no_commands_to[{}]", path, i),
                   fmt::format("node {} has no node_crash or bus_off fault in this scenario, so it is not a failed wheel", w));
    }
  }
}

std::string describe(const Wheels& wheels) {
  std::string s;
  for (int w : wheels.nodes) s += fmt::format("{}{}", s.empty() ? "" : ", ", w);
  return "[" + s + "]";
}

const Unit<Wheels> unit{"no_commands_to", "no_commands_to_failed_wheels", {true, false, false, true},
                     "`[wheel nodes]`: no WHEELn_CMD once the supervisor has seen the wheel node's fault (heartbeat timeout + 100 ms).",
    {read, evaluate, describe, check}};

}  // namespace

extern const Criterion& no_commands_to_failed_wheels;
const Criterion& no_commands_to_failed_wheels = unit;

}  // namespace hil::bench::criteria
