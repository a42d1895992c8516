// The criterion stopped_while_blind (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>

#include "bench/nodes/supervisor.hpp"

namespace hil::bench::criteria {

namespace {

/// The speed the vehicle stays below while it cannot see.
struct Stop {
  double max_speed_m_s = 0.02;
};

void evaluate(const RunView& v, const Stop& stop, std::vector<Judgement>& out) {
  // Both obstacle nodes down: from the later failure (+ detection and braking) to the
  // earlier recovery.
  TimeNs down6 = -1, up6 = INT64_MAX, down8 = -1, up8 = INT64_MAX;
  for (const Fault& f : v.scenario.faults) {
    const bool sensor6 = f.kind == Fault::Kind::sensor_failure && f.sensor == Sensor::laser;
    const bool sensor8 = f.kind == Fault::Kind::sensor_failure && f.sensor == Sensor::ultrasonic;
    const bool node_fault = f.kind == Fault::Kind::node_crash || f.kind == Fault::Kind::bus_off;
    if ((node_fault && f.node == 6) || sensor6) {
      down6 = f.at_ns;
      up6 = f.until_ns.value_or(INT64_MAX);
    }
    if ((node_fault && f.node == 8) || sensor8) {
      down8 = f.at_ns;
      up8 = f.until_ns.value_or(INT64_MAX);
    }
  }
  if (down6 < 0 || down8 < 0) {
    out.push_back(judge("stopped_while_blind", false, kInf, stop.max_speed_m_s, "m/s",
                        "the scenario does not take both obstacle sensors down"));
  } else {
    const TimeNs from = std::max(down6, down8) + kHeartbeatTimeoutNs + 1000 * kMs;
    const TimeNs to = std::min(up6, up8);
    double vmax = 0;
    TimeNs moved_again = -1;
    for (const Truth& tr : v.truth) {
      if (tr.t_ns >= from && tr.t_ns < to) vmax = std::max(vmax, tr.speed);
      if (tr.t_ns >= to && moved_again < 0 && tr.speed > 0.05) moved_again = tr.t_ns;
    }
    const bool ok = vmax <= stop.max_speed_m_s;
    out.push_back(judge("stopped_while_blind", ok, vmax, stop.max_speed_m_s, "m/s",
                        fmt::format("max speed from {:.2f} s to {:.2f} s (both obstacle nodes down); moving again {}",
                                    to_s(from), to_s(std::min(to, v.end_ns)),
                                    moved_again >= 0 ? fmt::format("at {:.2f} s", to_s(moved_again)) : "never")));
  }
}

std::optional<Stop> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const Stop*) {
  if (!ctx.errors.map(value, path, {"max_speed_m_s"})) return std::nullopt;
  Stop stop;
  stop.max_speed_m_s = ctx.errors.number(value, "max_speed_m_s", path, 0, 10).value_or(stop.max_speed_m_s);
  return stop;
}

std::string describe(const Stop& s) { return fmt::format("{{max_speed_m_s: {}}}", format_number(s.max_speed_m_s)); }

const Unit<Stop> unit{"stopped_while_blind", "stopped_while_blind", {false, true, false, true},
                     "`{max_speed_m_s}`: while both obstacle nodes (laser, ultrasonic) are down, the vehicle stays below this speed.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& stopped_while_blind;
const Criterion& stopped_while_blind = unit;

}  // namespace hil::bench::criteria
