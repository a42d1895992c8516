// The criterion normal_wheels_on_rough (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

// Time the detection (0.4 s window and the first bumps), the standing switch (0.6 s) and
// the cylinders may take from the first wheel on rough floor.
constexpr TimeNs kGraceNs = 2 * kS;

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  // Seconds with a wheel on rough floor on the Mecanum wheels, beyond kGraceNs after
  // each arrival on it (ground truth every 10 ms; the plant's wheel sets).
  TimeNs on_since = -1, last = -1, worst_at = -1;
  double mecanum_s = 0.0, rough_s = 0.0;
  for (const Truth& tr : v.truth) {
    const double dt = last >= 0 ? to_s(tr.t_ns - last) : 0.0;
    last = tr.t_ns;
    if (tr.rough_wheels == 0) {
      on_since = -1;
      continue;
    }
    if (on_since < 0) on_since = tr.t_ns;
    rough_s += dt;
    if (!tr.normal && tr.t_ns - on_since > kGraceNs) {
      mecanum_s += dt;
      if (worst_at < 0) worst_at = tr.t_ns;
    }
  }
  if (rough_s == 0.0) {
    out.push_back(judge("normal_wheels_on_rough", false, kInf, 0, "s", "the vehicle never drove onto rough floor"));
    return;
  }
  out.push_back(found_at(judge("normal_wheels_on_rough", mecanum_s == 0.0, mecanum_s, 0, "s",
                      worst_at < 0 ? fmt::format("{:.1f} s on rough floor, on the normal wheels from at most {:.0f} s "
                                                 "after each arrival",
                                                 rough_s, to_s(kGraceNs))
                                   : fmt::format("{:.1f} s on rough floor; on the Mecanum wheels from {:.2f} s",
                                                 rough_s, to_s(worst_at))),
                         worst_at));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"normal_wheels_on_rough", "normal_wheels_on_rough", {false, true, false, false},
    "`true`: from 2 s after a wheel first touches rough floor until none does, the plant's normal wheels carry "
    "the vehicle; measured: seconds on rough floor on the Mecanum wheels beyond that.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& normal_wheels_on_rough;
const Criterion& normal_wheels_on_rough = unit;

}  // namespace hil::bench::criteria
