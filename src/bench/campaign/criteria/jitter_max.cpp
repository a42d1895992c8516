// The criterion jitter_max (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <map>
#include <optional>

#include <fmt/format.h>

#include "bench/campaign/criteria/periodic.hpp"
#include "bench/campaign/criteria/uncertainty.hpp"

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const setting::MessageLimits& limits, std::vector<Judgement>& out) {
  // Each message is judged with its own U (criteria/uncertainty.hpp); the verdict is the
  // worst, and the message reported is the one that gives it (the largest measured
  // value among those with that verdict).
  const double u_outside = uncertainty::jitter_ms(v.result.host);
  Judgement worst{"jitter_max", Verdict::pass, 0.0, limits.limits.begin()->second, "ms", "", 0.0};
  std::string worst_name = "-";
  int judged_n = 0;
  std::vector<std::string> named;  // the messages that did not pass
  auto rank = [](Verdict x) { return x == Verdict::fail ? 2 : x == Verdict::inconclusive ? 1 : 0; };
  for (const auto& msg : v.catalogue.db().messages) {
    const auto lim = limits.limit_for(msg.name);
    if (!lim || !periodic::judged(v, msg)) continue;
    const analyzer::IdMetrics* im = v.metrics.find(msg.id, msg.extended);
    if (!im || im->periods < 2) continue;
    ++judged_n;
    const int sender = v.catalogue.node_number(msg.sender);
    const bool outside = sender != 0 && v.scenario.played_outside(static_cast<std::size_t>(sender - 1));
    const double j = im->jitter_std_ns / 1e6;
    const double u = outside ? u_outside : 0.0;
    const Verdict verdict = hil::decide_at_most(j, u, *lim);
    if (verdict != Verdict::pass) named.push_back(msg.name);
    if (rank(verdict) > rank(worst.verdict) || (rank(verdict) == rank(worst.verdict) && j > worst.measured)) {
      worst = {"jitter_max", verdict, j, *lim, "ms", "", u};
      worst_name = msg.name;
    }
  }
  worst.evidence = fmt::format("worst period std-dev {} of {} periodic messages judged", worst_name, judged_n);
  if (worst.uncertainty > 0) {
    worst.evidence += fmt::format(" (U = sqrt 2 x host delay rms {} ms, over {} slices)",
                                  format_number(v.result.host.delay_rms_ms), v.result.host.slices);
  }
  worst.messages = std::move(named);
  out.push_back(std::move(worst));
}

std::optional<setting::MessageLimits> read(ReadContext& ctx, const YAML::Node& value, const std::string& path,
                                           const setting::MessageLimits* previous) {
  return setting::message_limits(ctx, value, path, previous);
}
std::string describe(const setting::MessageLimits& s) { return setting::text(s); }

const Unit<setting::MessageLimits> unit{"jitter_max_ms", "jitter_max", {true, false, false, true},
                     "`{MESSAGE: ms, \"*\": ms}`: period std-dev of each periodic message whose sender had no fault injected (supervisor messages only if the supervisor never changed).",
    {read, evaluate, describe}};

}  // namespace

extern const Criterion& jitter_max;
const Criterion& jitter_max = unit;

}  // namespace hil::bench::criteria
