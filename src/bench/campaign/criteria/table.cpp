// The table of criteria: the one list the campaign reader, the run and the docs use
// (bench/campaign/criteria/criterion.hpp). Its order is the order of the verdicts in every
// report and of the list in docs/bench.md.
#include <fmt/format.h>

#include "bench/campaign/criteria/criterion.hpp"

namespace hil::bench::criteria {

extern const Criterion& realtime_kept;
extern const Criterion& goal_reached;
extern const Criterion& no_collision;
extern const Criterion& min_obstacle_clearance;
extern const Criterion& bus_load_max;
extern const Criterion& jitter_max;
extern const Criterion& latency_max;
extern const Criterion& no_error_passive;
extern const Criterion& no_commands_to_failed_wheels;
extern const Criterion& stopped_while_blind;
extern const Criterion& rf_guidance;
extern const Criterion& slip_detected;
extern const Criterion& external_node_running;
extern const Criterion& cycle_time;
extern const Criterion& heartbeats_present;
extern const Criterion& single_supervisor;
extern const Criterion& response_within_rta;
extern const Criterion& normal_wheels_on_rough;
extern const Criterion& rough_switch;
extern const Criterion& no_lateral_on_normal_wheels;
extern const Criterion& switch_back_on_smooth;
extern const Criterion& rough_floor_only_on_rough;

const std::vector<const Criterion*>& table() {
  static const std::vector<const Criterion*> kTable = {
      &realtime_kept,
      &goal_reached,
      &no_collision,
      &min_obstacle_clearance,
      &bus_load_max,
      &jitter_max,
      &latency_max,
      &no_error_passive,
      &no_commands_to_failed_wheels,
      &stopped_while_blind,
      &rf_guidance,
      &slip_detected,
      &external_node_running,
      &cycle_time,
      &heartbeats_present,
      &single_supervisor,
      &response_within_rta,
      &normal_wheels_on_rough,
      &rough_switch,
      &no_lateral_on_normal_wheels,
      &switch_back_on_smooth,
      &rough_floor_only_on_rough,
  };
  return kTable;
}

const Criterion* find(std::string_view key) {
  for (const Criterion* c : table()) {
    if (!c->key.empty() && c->key == key) return c;
  }
  return nullptr;
}

std::vector<std::string> campaign_keys() {
  std::vector<std::string> keys;
  for (const Criterion* c : table()) {
    if (!c->key.empty()) keys.emplace_back(c->key);
  }
  return keys;
}

std::string describe(const Scenario& scenario) {
  std::string out;
  for (const Criterion* c : table()) {
    if (c->key.empty()) continue;
    const std::string setting = c->describe(scenario);
    if (!setting.empty()) out += fmt::format("{}{} {}", out.empty() ? "" : ", ", c->key, setting);
  }
  return out.empty() ? "none" : out;
}

std::string doc_list() {
  std::string out;
  for (const Criterion* c : table()) {
    std::string reads;
    const auto add = [&](bool need, const char* what) {
      if (need) reads += fmt::format("{}{}", reads.empty() ? "" : ", ", what);
    };
    add(c->needs.trace, "trace");
    add(c->needs.truth, "truth");
    add(c->needs.plant, "plant");
    add(c->needs.events, "events");
    const std::string about = fmt::format("reads {}{}", reads, c->on_by_default() && !c->key.empty() ? "; on by default" : "");
    if (c->key.empty()) out += fmt::format("- `{}` ({}): {}\n", c->name, about, c->doc);
    else out += fmt::format("- `{}` (verdict `{}`; {}): {}\n", c->key, c->name, about, c->doc);
  }
  return out;
}

}  // namespace hil::bench::criteria
