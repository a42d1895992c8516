#pragma once
// The requirements file of a scenario (OUT/scenarios/NAME/requirements.yaml): the bus
// criteria of the scenario in cananalyze's requirement format (docs/analyzer.md), so that
//   cananalyze trace.bench --dbc DBC --requirements requirements.yaml
// judges the run's own exact trace as the bench judged it (docs/bench.md, "The bench and
// the analyzer agree") and plots the signals the bench's report plots for it: the
// scenario's own plot_signals, written as the file's `plot_signals` (which then need the
// DBC), or, without them, the defaults both tools share. Criteria and what they become:
//   bus_load_max  ->  bus.load_peak_max over 1000 ms windows, max = the percentage / 100
//   jitter_max    ->  ids[].jitter_std_max_us of every message the bench judged
//   latency_max   ->  ids[].latency_max_us of every message the bench judged
// "Judged" is a fact of the run (a sender with a fault, a change of supervisor, a message
// with fewer than two periods or no latency sample leave a message out), so the file is
// written after the run. The other criteria read the vehicle's ground truth or the fault
// schedule, which a trace does not hold; the file says so.

#include <string>

#include "bench/campaign/criteria/criterion.hpp"

namespace hil::bench::run {

/// The requirements text of a judged run; empty when none of the three criteria is set.
std::string requirements_file(const criteria::RunView& v);

}  // namespace hil::bench::run
