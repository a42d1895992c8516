// The criterion realtime_kept (bench/campaign/criteria/criterion.hpp).
#include "bench/campaign/criteria/criterion.hpp"

#include <fmt/format.h>

namespace hil::bench::criteria {

namespace {

void evaluate(const RunView& v, const Always&, std::vector<Judgement>& out) {
  if (v.result.realtime && v.options.max_lateness_ms > 0) {
    // A bench that fell behind real time cannot judge the firmware's timing: the run is
    // inconclusive, never a failure of the firmware (docs/verdicts.md).
    const bool kept = v.result.lateness_max_ms <= v.options.max_lateness_ms;
    out.push_back({"realtime_kept", kept ? Verdict::pass : Verdict::inconclusive, v.result.lateness_max_ms,
                   v.options.max_lateness_ms, "ms",
                   fmt::format("{}latest event against CLOCK_MONOTONIC, at {:.3f} s (mean {:.3f} ms, {} of {} events > 1 ms late)",
                               kept ? "" : "the bench fell behind real time, the run judges nothing: ",
                               v.result.lateness_max_at_s, v.result.lateness_mean_ms, v.result.late_events_1ms,
                               v.result.paced_events),
                   0.0});
  }
}

const Unit<Always> unit{"", "realtime_kept", {false, false, false, true},
                     "Real-time runs with `hilbench run --max-lateness-ms L` (and every certify run): the latest event against CLOCK_MONOTONIC, in ms, must stay within L; beyond it the run is inconclusive (the bench, not the firmware, fell behind).",
    {nullptr, evaluate, nullptr, nullptr, Always{}}};

}  // namespace

extern const Criterion& realtime_kept;
const Criterion& realtime_kept = unit;

}  // namespace hil::bench::criteria
