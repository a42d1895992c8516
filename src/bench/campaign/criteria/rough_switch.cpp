// The criterion rough_switch (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const double& limit, std::vector<Judgement>& out) {
  // Entering: the first ground-truth sample with a wheel on rough floor.
  TimeNs entered = -1;
  for (const Truth& tr : v.truth) {
    if (tr.rough_wheels > 0) {
      entered = tr.t_ns;
      break;
    }
  }
  using agv_names::kRequestedWheelSet, agv_names::kWheelModeCmd;
  if (entered < 0) {
    out.push_back(judge("rough_switch", false, kInf, limit, "s",
                        "the vehicle never drove onto rough floor"));
    return;
  }
  // The switch: the WHEEL_MODE_CMD in force at the entry, if it asked for the normal
  // wheels (0 s), else the first one after it that does.
  TimeNs switched = -1;
  bool normal_at_entry = false;
  for (const auto& m : v.trace.wheel_mode_cmds_) {
    if (m.t_ns <= entered) {
      normal_at_entry = m.normal;
    } else if (m.normal) {
      switched = m.t_ns;
      break;
    }
  }
  if (normal_at_entry) switched = entered;
  const double dt = switched >= 0 ? to_s(switched - entered) : kInf;
  const bool ok = switched >= 0 && dt <= limit;
  out.push_back(found_at(judge(
      "rough_switch", ok, dt, limit, "s",
      switched < 0 ? fmt::format("on rough floor at {:.2f} s; no {} {}=1 after it", to_s(entered), kWheelModeCmd,
                                 kRequestedWheelSet)
      : normal_at_entry
          ? fmt::format("on rough floor at {:.2f} s with the normal wheels already requested", to_s(entered))
          : fmt::format("on rough floor at {:.2f} s; {} {}=1 at {:.2f} s", to_s(entered), kWheelModeCmd,
                        kRequestedWheelSet, to_s(switched))),
      entered));
}

std::optional<double> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const double*) {
  return setting::number(ctx, value, path, 0.001, 1e6);
}
std::string describe(const double& s) { return setting::text(s); }

const Unit<double> unit{"rough_switch_within_s", "rough_switch", {true, true, false, false},
                             "seconds: from the first wheel on rough floor to WHEEL_MODE_CMD RequestedWheelSet=1 "
                             "(normal wheels) on the bus (0 when they were requested before).",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& rough_switch;
const Criterion& rough_switch = unit;

}  // namespace hil::bench::criteria
