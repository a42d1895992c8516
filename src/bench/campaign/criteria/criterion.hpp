#pragma once
// One criterion, one unit: its campaign key (under a scenario's `criteria:`), the name its
// verdict has in the reports, what it needs from the run, its documentation, and its
// evaluation into a Judgement (measured value, limit, unit, evidence, verdict). Every
// criterion is registered in the one table of criteria/table.cpp, which the campaign
// reader (the keys `hilbench check` accepts), the run (the order verdicts are judged and
// reported in) and docs/bench.md (tests/bench/campaign/test_criteria.cpp checks that the
// doc lists every key) all use.
//
// Adding a criterion: a file criteria/NAME.cpp defining `const Criterion NAME`, its line
// in the table, and its setting in Criteria (campaign.hpp) with its reading in
// read_criteria (campaign.cpp).

#include <array>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "analyzer/metrics.hpp"
#include "analyzer/verdict.hpp"
#include "bench/campaign/campaign.hpp"
#include "bench/campaign/criteria/table.hpp"
#include "bench/campaign/results.hpp"
#include "bench/campaign/run/common.hpp"
#include "bench/campaign/run/recorder.hpp"
#include "bench/campaign/runner.hpp"
#include "bench/nodes/messages.hpp"
#include "plant/plant.hpp"

namespace hil::bench::criteria {

using run::kInf;
using run::Truth;
using run::kMs;
using run::kS;
using run::to_s;

/// A criterion's verdict (analyzer/verdict.hpp): inconclusive when the measurement's
/// uncertainty straddles the limit.
using hil::Verdict;

/// What a criterion found.
struct Judgement {
  std::string name;
  Verdict verdict = Verdict::fail;
  double measured = 0.0;
  double limit = 0.0;
  std::string unit;
  std::string evidence;     // one line a person reads
  double uncertainty = 0.0; // expanded uncertainty U of `measured`, in `unit` (0: not timing)
};

/// A criterion whose measurement is not timing: U = 0, pass or fail.
inline Judgement judge(std::string name, bool ok, double measured, double limit, std::string unit,
                       std::string evidence) {
  return {std::move(name), ok ? Verdict::pass : Verdict::fail, measured, limit, std::move(unit), std::move(evidence), 0.0};
}

/// A timing criterion, measured <= limit with expanded uncertainty U, by the guard-band
/// rule of analyzer/verdict.hpp (docs/verdicts.md).
inline Judgement judge_at_most(std::string name, double measured, double u, double limit, std::string unit,
                               std::string evidence) {
  return {std::move(name), hil::decide_at_most(measured, u, limit), measured, limit, std::move(unit),
          std::move(evidence), u};
}

/// The verdict line of the reports.
inline CriterionResult to_result(const Judgement& j) {
  return {j.name, j.verdict, j.measured, j.limit, j.unit, j.evidence, j.uncertainty, -1, {}};
}

/// What a criterion reads of the run.
struct Needs {
  bool trace = false;  // the bus: frames, metrics, controller states, TASK timeline
  bool truth = false;  // the vehicle's ground truth (pose and speed every 10 ms)
  bool plant = false;  // the plant's model (the chassis)
  bool events = false; // the run's events: faults, collisions, external nodes, pacing
};

/// An external node at the end of the run.
struct ExternalOutcome {
  int node = 0;
  bool failed = false;
  std::string failure;  // why, when failed
  std::string report;   // what it did, when it ran to the end
};

/// Everything a criterion may read of a finished run.
struct RunView {
  const Scenario& scenario;
  const Catalogue& catalogue;
  const RunOptions& options;
  const ScenarioResult& result;  // the real-time figures
  const run::Recorder& trace;
  const analyzer::Metrics& metrics;
  const std::vector<run::Truth>& truth;
  const plant::Plant& plant;
  std::array<int, kNodeCount> ctrl{};  // controller index per node, -1 absent
  int collisions = 0;
  TimeNs patch_entry_ns = -1;  // first time on a low-friction patch
  TimeNs end_ns = 0;
  std::vector<ExternalOutcome> externals;
  std::set<int> faulted;               // nodes with an injected fault of their own
  bool corruption_everywhere = false;  // any-node corruption: every node is a target
};

struct Criterion {
  std::string_view key;   // under `criteria:` in a campaign; "" when set elsewhere
  std::string_view name;  // of its verdict in the reports
  Needs needs;
  std::string_view doc;   // what it judges, for docs/bench.md
  /// Appends its judgements (none when the scenario does not ask for it).
  void (*evaluate)(const RunView& run, std::vector<Judgement>& out);
};

}  // namespace hil::bench::criteria
