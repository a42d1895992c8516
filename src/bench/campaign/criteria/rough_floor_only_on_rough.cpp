// The criterion rough_floor_only_on_rough (bench/campaign/criteria/criterion.hpp): node 5
// raises RoughFloor only where a wheel is on rough floor. A false rise makes the
// supervisor stop and lower the normal wheels on smooth floor (a rough detector that
// judged a change of course at an unchanged speed as bumps did so twice per homing).
#include "bench/campaign/criteria/rough_floor_only_on_rough.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "bench/campaign/criteria/criterion.hpp"

namespace hil::bench::criteria {

FalseRough measure_false_rough(const std::vector<std::int64_t>& rough_frames, const std::vector<run::Truth>& truth) {
  FalseRough r;
  std::int64_t last = -1;
  for (const std::int64_t t : rough_frames) {
    const bool rise = last < 0 || t - last > kRoughGapNs;
    last = t;
    if (!rise) continue;
    ++r.rises;
    auto it = std::lower_bound(truth.begin(), truth.end(), t - kRoughLookbackNs,
                               [](const run::Truth& tr, std::int64_t at) { return tr.t_ns < at; });
    bool on_rough = false;
    for (; it != truth.end() && it->t_ns <= t && !on_rough; ++it) on_rough = it->rough_wheels > 0;
    if (on_rough) continue;
    if (r.false_rises++ == 0) r.first_false_ns = t;
  }
  return r;
}

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  const FalseRough r = measure_false_rough(v.trace.rough_times_, v.truth);
  using agv_names::kImuMotion, agv_names::kRoughFloor;
  std::string evidence =
      r.rises == 0 ? fmt::format("no {} {}=1 on the bus", kImuMotion, kRoughFloor)
                   : fmt::format("{} rise{} of {} {}=1", r.rises, r.rises == 1 ? "" : "s", kImuMotion, kRoughFloor);
  if (r.false_rises > 0)
    evidence += fmt::format("; {} with no wheel on rough floor in the {:.1f} s before, the first at {:.2f} s",
                            r.false_rises, static_cast<double>(kRoughLookbackNs) / 1e9, to_s(r.first_false_ns));
  out.push_back(found_at(judge("rough_floor_only_on_rough", r.false_rises == 0, r.false_rises, 0, "rises", evidence),
                         r.first_false_ns));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"rough_floor_only_on_rough", "rough_floor_only_on_rough", {true, true, false, false},
    "`true`: every rise of IMU_MOTION RoughFloor=1 (frames more than 100 ms apart begin a new one) comes with a "
    "wheel on rough floor in the plant's ground truth within the 0.5 s before it (the detector's 0.4 s window "
    "and four frame periods); measured: the rises without. Node 5 not on the bus (down, or no rough floor): no "
    "rise, passed.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& rough_floor_only_on_rough;
const Criterion& rough_floor_only_on_rough = unit;

}  // namespace hil::bench::criteria
