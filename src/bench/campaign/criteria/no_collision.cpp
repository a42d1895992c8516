// The criterion no_collision (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "bench/campaign/criteria/uncertainty.hpp"

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const bool& /*on*/, std::vector<Judgement>& out) {
  Judgement j = judge("no_collision", v.collisions == 0, static_cast<double>(v.collisions), 0, "contacts",
                      v.collisions == 0 ? "the chassis touched no obstacle"
                                       : fmt::format("{} contact episodes with obstacles", v.collisions));
  // Validity bound (criteria/uncertainty.hpp): with a node played outside the bench, a
  // contact while the host lagged the control loop by more than kContactToleranceM of
  // travel may be the host's, not the firmware's.
  if (v.collisions > 0 && v.any_outside()) {
    double vmax = 0;
    for (const Truth& tr : v.truth) vmax = std::max(vmax, tr.speed);
    const double lag_m = vmax * uncertainty::loop_lag_s(v.result.host);
    if (lag_m > uncertainty::kContactToleranceM) {
      j.verdict = Verdict::inconclusive;
      j.evidence += fmt::format("; the host lagged the control loop by {} m of travel (2 x host delay max {} ms at {} "
                                "m/s), beyond the {} m a contact is judged within",
                                format_number(lag_m), format_number(v.result.host.delay_max_ms), format_number(vmax),
                                format_number(uncertainty::kContactToleranceM));
    }
  }
  out.push_back(std::move(j));
}

std::optional<bool> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous) {
  return setting::flag(ctx, value, path, previous);
}
std::string describe(const bool& s) { return setting::text(s); }

const Unit<bool> unit{"no_collision", "no_collision", {false, false, false, true},
                     "`true`: the chassis touches no obstacle; measured: contact episodes.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& no_collision;
const Criterion& no_collision = unit;

}  // namespace hil::bench::criteria
