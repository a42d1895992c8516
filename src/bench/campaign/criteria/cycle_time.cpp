// The criterion cycle_time (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>

#include "bench/campaign/criteria/uncertainty.hpp"

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const double& limit, std::vector<Judgement>& out) {
  double worst = 0, worst_u = 0;
  Verdict verdict = Verdict::pass;
  std::string detail;
  std::vector<std::string> named;  // the messages that did not pass
  int judged_n = 0;
  for (const auto& msg : v.catalogue.db().messages) {
    const int sender = v.catalogue.node_number(msg.sender);
    if (sender == 0 || !msg.cycle_time_ms || !v.scenario.played_outside(static_cast<std::size_t>(sender - 1))) continue;
    const analyzer::IdMetrics* im = v.metrics.find(msg.id, msg.extended);
    const double cycle_ms = *msg.cycle_time_ms;
    ++judged_n;
    if (!im || im->periods < 2) {
      worst = kInf;
      verdict = Verdict::fail;
      detail += fmt::format("{}{}: not seen", detail.empty() ? "" : "; ", msg.name);
      named.push_back(msg.name);
      continue;
    }
    const double mean_ms = im->period_mean_ns / 1e6;
    const double dev = 100.0 * std::abs(mean_ms / cycle_ms - 1.0);
    const double u = uncertainty::cycle_pct(v.result.host, static_cast<long>(im->periods), cycle_ms);
    const Verdict own = hil::decide_at_most(dev, u, limit);
    verdict = hil::worst(verdict, own);
    if (own != Verdict::pass) named.push_back(msg.name);
    if (dev >= worst) {
      worst = dev;
      worst_u = u;
    }
    detail += fmt::format("{}{}: mean period {:.3f} ms over {} periods vs cycle {} ms ({:+.2f} % ± {} %)",
                          detail.empty() ? "" : "; ", msg.name, mean_ms, im->periods, cycle_ms,
                          100.0 * (mean_ms / cycle_ms - 1.0), format_number(u));
  }
  if (judged_n == 0) {
    worst = kInf;
    verdict = Verdict::fail;
  }
  out.push_back({"cycle_time", verdict, worst, limit, "%",
                 judged_n == 0 ? "no external node sends a periodic message" : detail, worst == kInf ? 0.0 : worst_u,
                 std::move(named)});
}

std::optional<double> read(ReadContext& ctx, const YAML::Node& value, const std::string& path, const double*) {
  return setting::number(ctx, value, path, 0, 100);
}
std::string describe(const double& s) { return setting::text(s); }

const Unit<double> unit{"cycle_time_tolerance_pct", "cycle_time", {true, false, false, false},
                     "percent: each periodic message an external node sends keeps its mean period within this of GenMsgCycleTime.",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& cycle_time;
const Criterion& cycle_time = unit;

}  // namespace hil::bench::criteria
