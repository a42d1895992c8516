// The criterion bus_load_max (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const double& limit, std::vector<Judgement>& out) {
  double peak = 0;
  for (const auto& ws : v.metrics.bus.windows)
    if (ws.window_ns == kS) peak = 100.0 * ws.peak;
  out.push_back(judge("bus_load_max", peak <= limit, peak, limit, "%",
                      fmt::format("peak of 1 s windows at 125 kbit/s (mean {:.1f}%, {} frames, {} error frames)",
                                  100.0 * v.metrics.bus.load_mean, v.metrics.bus.frames, v.metrics.bus.error_frames)));
}

std::optional<double> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const double*) {
  return setting::number(ctx, value, path, 0, 100);
}
std::string describe(const double& s) { return setting::text(s); }

const Unit<double> unit{"bus_load_max_pct", "bus_load_max", {true, false, false, false},
                     "percent: peak bus load over 1 s windows at 125 kbit/s.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& bus_load_max;
const Criterion& bus_load_max = unit;

}  // namespace hil::bench::criteria
