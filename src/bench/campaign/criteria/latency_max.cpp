// The criterion latency_max (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <map>
#include <optional>

#include <fmt/format.h>

#include "bench/campaign/criteria/periodic.hpp"

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const setting::MessageLimits& limits, std::vector<Judgement>& out) {
  double worst = 0;
  std::string worst_name = "-";
  bool ok = true;
  std::vector<std::string> named;  // the messages over their limit
  for (const auto& msg : v.catalogue.db().messages) {
    const auto lim = limits.limit_for(msg.name);
    if (!lim || !periodic::judged(v, msg)) continue;
    const analyzer::IdMetrics* im = v.metrics.find(msg.id, msg.extended);
    if (!im || im->latency.samples == 0) continue;
    const double l = static_cast<double>(im->latency.max_ns) / 1e6;
    if (l > *lim) {
      ok = false;
      named.push_back(msg.name);
    }
    if (l > worst) {
      worst = l;
      worst_name = msg.name;
    }
  }
  const double lim = limits.limit_for(worst_name).value_or(limits.limits.begin()->second);
  Judgement j = judge("latency_max", ok, worst, lim, "ms",
                      fmt::format("worst arbitration latency (TX buffer to SOF, exact) {}", worst_name));
  j.messages = std::move(named);
  out.push_back(std::move(j));
}

std::optional<setting::MessageLimits> read(ReadContext& ctx, const YAML::Node& value, const std::string& path,
                                           const setting::MessageLimits* previous) {
  return setting::message_limits(ctx, value, path, previous);
}
std::string describe(const setting::MessageLimits& s) { return setting::text(s); }

const Unit<setting::MessageLimits> unit{"latency_max_ms", "latency_max", {true, false, false, true},
                     "`{MESSAGE: ms, \"*\": ms}`: worst arbitration latency (TX buffer to SOF, exact), on the messages jitter_max_ms judges.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& latency_max;
const Criterion& latency_max = unit;

}  // namespace hil::bench::criteria
