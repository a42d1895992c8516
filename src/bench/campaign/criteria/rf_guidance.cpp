// The criterion rf_guidance (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>
#include "bench/nodes/supervisor.hpp"

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  // From the trigger (inertial node down, or homing) and once on the wire, the vehicle
  // must stay within the wire's detection range.
  TimeNs trigger = -1;
  for (const Fault& f : v.scenario.faults) {
    if ((f.kind == Fault::Kind::node_crash || f.kind == Fault::Kind::bus_off) && f.node == 5) trigger = f.at_ns;
    if (f.kind == Fault::Kind::sensor_failure && f.sensor == Sensor::imu) trigger = f.at_ns;
  }
  if (trigger < 0) trigger = v.trace.home_ns_;
  if (trigger < 0) {
    out.push_back(judge("rf_guidance", false, kInf, v.scenario.world.rf_range_m, "m",
                        "no RF guidance phase: neither inertial failure nor homing happened"));
  } else {
    TimeNs on = -1;
    double worst = 0;
    for (const Truth& tr : v.truth) {
      if (tr.t_ns < trigger) continue;
      const double d = nearest_on_wire(v.scenario.world.rf_wire, {tr.x, tr.y}).distance_m;
      if (on < 0 && d <= v.scenario.world.rf_range_m * 0.5) on = tr.t_ns;
      if (on >= 0) worst = std::max(worst, d);
    }
    const bool ok = on >= 0 && worst <= v.scenario.world.rf_range_m;
    out.push_back(judge("rf_guidance", ok, on >= 0 ? worst : kInf, v.scenario.world.rf_range_m, "m",
                        on >= 0 ? fmt::format("on the wire from {:.2f} s (trigger {:.2f} s); largest distance from it after",
                                              to_s(on), to_s(trigger))
                                : fmt::format("never reached the wire after {:.2f} s", to_s(trigger))));
  }
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"rf_guidance", "rf_guidance", {true, true, false, true},
                     "`true`: after the inertial node fails (or homing starts) the vehicle reaches the guide wire and stays within `rf_range_m` of it.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& rf_guidance;
const Criterion& rf_guidance = unit;

}  // namespace hil::bench::criteria
