// The criterion switch_back_on_smooth (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  // Every WHEEL_MODE_CMD back to the Mecanum wheels after the normal ones: how many of
  // the vehicle's wheels were on rough floor then (the last ground-truth sample at or
  // before it). There must be one, and none may leave a wheel on rough floor.
  bool was_normal = false;
  int backs = 0;
  int worst = 0;
  TimeNs worst_at = -1, first_back = -1;
  for (const auto& m : v.trace.wheel_mode_cmds_) {
    if (m.normal) {
      was_normal = true;
      continue;
    }
    if (!was_normal) continue;
    was_normal = false;
    ++backs;
    if (first_back < 0) first_back = m.t_ns;
    const auto it = std::upper_bound(v.truth.begin(), v.truth.end(), m.t_ns,
                                     [](TimeNs t, const Truth& tr) { return t < tr.t_ns; });
    const int on = it == v.truth.begin() ? 0 : std::prev(it)->rough_wheels;
    if (on > worst || worst_at < 0) {
      worst = std::max(worst, on);
      worst_at = m.t_ns;
    }
  }
  using agv_names::kRequestedWheelSet, agv_names::kWheelModeCmd;
  if (backs == 0) {
    out.push_back(judge("switch_back_on_smooth", false, kInf, 0, "wheels on rough",
                        fmt::format("no {} {}=0 after the normal wheels", kWheelModeCmd, kRequestedWheelSet)));
    return;
  }
  out.push_back(judge("switch_back_on_smooth", worst == 0, worst, 0, "wheels on rough",
                      fmt::format("{} switch(es) back to the Mecanum wheels, the first at {:.2f} s; at worst {} "
                                  "wheel(s) on rough floor",
                                  backs, to_s(first_back), worst)));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"switch_back_on_smooth", "switch_back_on_smooth", {true, true, false, false},
    "`true`: after the normal wheels, WHEEL_MODE_CMD RequestedWheelSet=0 comes, and every such command finds no "
    "wheel on rough floor; measured: the most wheels on rough floor at one.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& switch_back_on_smooth;
const Criterion& switch_back_on_smooth = unit;

}  // namespace hil::bench::criteria
