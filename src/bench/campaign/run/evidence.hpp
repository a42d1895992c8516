#pragma once
// What report.html shows of a run beyond its figures: DBC signals decoded from the trace
// over time, and the trace excerpt around the moment that shows a failed or
// inconclusive verdict (the frames within +-0.5 s, decoded).

#include <string>
#include <utility>
#include <vector>

#include "bench/campaign/campaign.hpp"
#include "bench/campaign/results.hpp"
#include "bench/nodes/messages.hpp"
#include "can/frame.hpp"

namespace hil::bench::run {

/// The signals' values over the run, one series per signal, from every frame of its
/// message (times in s since the scenario's start, which is virtual time 0). A value
/// that does not change is kept only where it changes, so an hour of a flag stays small;
/// an integer signal (a task, a flag) holds to the end of the trace, a measured one ends
/// with its sender's last frame.
std::vector<SignalTrace> decode_signals(const Catalogue& catalogue, const std::vector<Scenario::PlotSignal>& signals,
                                        const std::vector<can::TimedFrame>& frames);

/// The frames with time in [at - half, at + half], decoded, one line each
/// ("  12.345678 s  0x020 TASK  Task=2 (Drive) IssuingNode=1 ..."); at most `max_lines`,
/// the nearest to `at` kept, and a line saying how many were left out.
std::vector<std::string> trace_excerpt(const Catalogue& catalogue, const std::vector<can::TimedFrame>& frames,
                                       TimeNs at_ns, TimeNs half_ns, std::size_t max_lines = 400);

/// Every period of message `message` over the run (data frames of its identifier, end of
/// frame to end of frame): (s since the start at the period's end, period in ms), of each
/// `bucket_ns` of the run only the shortest and the longest period kept, in time order,
/// so a plot of an hour stays small and still shows every outlier.
std::vector<std::pair<double, double>> period_series(const can::Message& message,
                                                     const std::vector<can::TimedFrame>& frames,
                                                     TimeNs bucket_ns = 100'000'000);

/// The moment that shows criterion `c` of scenario `s`: for a criterion that names the
/// messages that did not pass it, the end of the longest period (relative to the cycle
/// time) among them; else the first injected fault; else the end of the run. In s since
/// the start.
double evidence_moment(const Scenario& sc, const ScenarioResult& s, const CriterionResult& c);

}  // namespace hil::bench::run
