#pragma once
// One criterion, one unit: its campaign key (under a scenario's `criteria:`), the name its
// verdict has in the reports, what it needs from the run, its documentation, the reading
// and checking of its setting (type, range, default, the names it uses resolved against
// the DBC), and its evaluation into a Judgement (measured value, limit, unit, evidence,
// verdict). Every criterion is registered in the one table of criteria/table.cpp, which
// the campaign reader (the keys `hilbench check` accepts, each read by its unit), the run
// (the order verdicts are judged and reported in) and docs/bench.md (generated from the
// table: criteria::doc_list(), checked by tests/bench/campaign/test_criteria.cpp) all use.
//
// Adding a criterion: one file criteria/NAME.cpp with its setting type, its read /
// evaluate (and, when it needs the whole scenario, check) functions and
//   const Unit<Setting> unit{"key", "verdict", {needs}, "doc", {read, evaluate, describe}};
//   extern const Criterion& NAME; const Criterion& NAME = unit;
// and its line in the table (criteria/table.cpp). Nothing else: the campaign model holds
// the setting without knowing its type (Criteria, campaign.hpp).

#include <any>
#include <array>
#include <functional>
#include <optional>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <map>
#include <vector>

#include <fmt/format.h>

#include "analyzer/metrics.hpp"
#include "analyzer/verdict.hpp"
#include "bench/campaign/campaign.hpp"
#include "bench/campaign/criteria/table.hpp"
#include "bench/campaign/criteria/uncertainty.hpp"
#include "bench/campaign/results.hpp"
#include "bench/campaign/run/common.hpp"
#include "bench/campaign/run/recorder.hpp"
#include "bench/campaign/runner.hpp"
#include "bench/nodes/messages.hpp"
#include "plant/plant.hpp"
#include "yaml_input/reader.hpp"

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
  /// The catalogue messages that did not pass it (a per-message criterion: cycle_time,
  /// jitter_max, latency_max, heartbeats_present, response_within_rta): report.html marks
  /// their rows and takes the verdict's moment from them.
  std::vector<std::string> messages = {};
  /// When the criterion found what fails it (s since the start; < 0: it does not say):
  /// the moment report.html shows. Else the moment is taken from `messages`, the first
  /// injected fault or the end of the run (run/evidence.hpp).
  double at_s = -1;
};

/// `j` with the moment it found (`at_ns` < 0: none).
inline Judgement found_at(Judgement j, std::int64_t at_ns) {
  j.at_s = at_ns < 0 ? -1.0 : static_cast<double>(at_ns) / 1e9;
  return j;
}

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

/// A criterion measured >= limit with expanded uncertainty U (a clearance).
inline Judgement judge_at_least(std::string name, double measured, double u, double limit, std::string unit,
                                std::string evidence) {
  return {std::move(name), hil::decide_at_least(measured, u, limit), measured, limit, std::move(unit),
          std::move(evidence), u};
}

/// The verdict line of the reports.
inline CriterionResult to_result(const Judgement& j) {
  return {j.name, j.verdict, j.measured, j.limit, j.unit, j.evidence, j.uncertainty, j.at_s, {}, j.messages};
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

  /// A node is played outside the bench (a process or a real node): only then does the
  /// host's delay reach what the criteria measure (criteria/uncertainty.hpp).
  bool any_outside() const {
    for (std::size_t i = 0; i < kNodeCount; ++i)
      if (scenario.played_outside(i)) return true;
    return false;
  }
};

/// The loop-lag model's validity bound (criteria/uncertainty.hpp): with a node played
/// outside the bench and the host lagging the control loop beyond kLoopLagToleranceS, a
/// FAIL of an outcome judged on that loop (goal_reached, min_obstacle_clearance) says
/// nothing of the firmware and becomes INCONCLUSIVE, with the lag in its evidence.
inline void inconclusive_beyond_loop_lag(Judgement& j, const RunView& v) {
  if (j.verdict != Verdict::fail || !v.any_outside() || uncertainty::loop_lag_valid(v.result.host)) return;
  j.verdict = Verdict::inconclusive;
  j.evidence += fmt::format("; the host lagged the control loop by {} ms, beyond the {} ms the outcome is judged within",
                            format_number(1e3 * uncertainty::loop_lag_s(v.result.host)),
                            format_number(1e3 * uncertainty::kLoopLagToleranceS));
}

/// What a criterion's reader has beside the document: the errors of the file and the
/// catalogue the run will use (names are resolved against it; nullptr: not resolved, a
/// reader without DBC such as the fuzz target).
struct ReadContext {
  yaml_input::Collector& errors;
  const Catalogue* catalogue = nullptr;
};

/// A criterion of the table. Its setting, once read, lives in the scenario's Criteria under
/// its key with a type only its unit knows (Unit<Setting> below).
class Criterion {
 public:
  Criterion(std::string_view key_, std::string_view name_, Needs needs_, std::string_view doc_)
      : key(key_), name(name_), needs(needs_), doc(doc_) {}
  virtual ~Criterion() = default;
  Criterion(const Criterion&) = delete;
  Criterion& operator=(const Criterion&) = delete;

  std::string_view key;   // under `criteria:` in a campaign; "" when set elsewhere
  std::string_view name;  // of its verdict in the reports
  Needs needs;
  std::string_view doc;   // what it judges and how its setting is written, for docs/bench.md

  /// Reads the setting written at `value` (`path` names it in messages) into `into`, over
  /// what `into` holds already (the campaign's defaults). Errors go to ctx.errors.
  virtual void read(ReadContext& ctx, const YAML::Node& value, const std::string& path, Criteria& into) const = 0;
  /// Checks the scenario's setting against the rest of the scenario (its faults, its
  /// nodes) once the whole scenario is read; `path` is the scenario's criteria.
  virtual void check(const Scenario& scenario, const std::string& path, yaml_input::Collector& errors) const = 0;
  /// Appends its judgements (none when the scenario does not ask for it).
  virtual void evaluate(const RunView& run, std::vector<Judgement>& out) const = 0;
  /// Judged in a scenario that does not mention its key.
  virtual bool on_by_default() const = 0;
  /// The scenario's setting as text ("" when not judged), for `hilbench check`.
  virtual std::string describe(const Scenario& scenario) const = 0;
};

/// A criterion whose setting is a `Setting`. A read that returns nullopt turns the
/// criterion off for the scenario (`single_supervisor: false`, or an error reported).
template <class Setting>
class Unit final : public Criterion {
 public:
  struct Parts {
    std::optional<Setting> (*read)(ReadContext& ctx, const YAML::Node& value, const std::string& path,
                                   const Setting* previous) = nullptr;
    void (*evaluate)(const RunView& run, const Setting& setting, std::vector<Judgement>& out) = nullptr;
    std::string (*describe)(const Setting& setting) = nullptr;
    void (*check)(const Scenario& scenario, const Setting& setting, const std::string& path,
                  yaml_input::Collector& errors) = nullptr;
    std::optional<Setting> default_setting = std::nullopt;  // judged when not mentioned
  };

  Unit(std::string_view key_, std::string_view name_, Needs needs_, std::string_view doc_, Parts parts)
      : Criterion(key_, name_, needs_, doc_), parts_(std::move(parts)) {}

  void read(ReadContext& ctx, const YAML::Node& value, const std::string& path, Criteria& into) const override {
    std::optional<Setting> s = parts_.read(ctx, value, path, into.find<Setting>(key));
    if (s) into.set(std::string(key), std::move(*s));
    else into.turn_off(std::string(key));
  }
  void check(const Scenario& scenario, const std::string& path, yaml_input::Collector& errors) const override {
    if (parts_.check == nullptr) return;
    if (const Setting* s = setting(scenario)) parts_.check(scenario, *s, path, errors);
  }
  void evaluate(const RunView& run, std::vector<Judgement>& out) const override {
    if (const Setting* s = setting(run.scenario)) parts_.evaluate(run, *s, out);
  }
  bool on_by_default() const override { return parts_.default_setting.has_value(); }
  std::string describe(const Scenario& scenario) const override {
    const Setting* s = setting(scenario);
    return s == nullptr || parts_.describe == nullptr ? std::string() : parts_.describe(*s);
  }

 private:
  /// The scenario's setting, its default when the scenario does not mention the key,
  /// nullptr when the criterion is not judged.
  const Setting* setting(const Scenario& scenario) const {
    if (scenario.criteria.mentions(key)) return scenario.criteria.find<Setting>(key);
    return parts_.default_setting ? &*parts_.default_setting : nullptr;
  }

  Parts parts_;
};

/// The setting of criteria that are always judged when they apply (realtime_kept,
/// external_node_N_running): they have no key.
struct Always {};

// Readers and texts of the settings many criteria share.
namespace setting {

/// `true` turns the criterion on, `false` off.
std::optional<bool> flag(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* previous);
/// A number within [lo, hi].
std::optional<double> number(ReadContext& ctx, const YAML::Node& value, const std::string& path, double lo,
                             double hi);

/// Per-message limits `{MESSAGE: value, "*": value}`, every name a message of the catalogue.
struct MessageLimits {
  std::map<std::string, double> limits;  // message name -> limit ("*" for all)
  /// The limit for `name`: its own, else "*", else none.
  std::optional<double> limit_for(const std::string& name) const;
};
std::optional<MessageLimits> message_limits(ReadContext& ctx, const YAML::Node& value, const std::string& path,
                                            const MessageLimits* previous);

/// "FILE:LINE:COL: error: PATH: unknown message 'NAME' (did you mean NEAR?)" unless the
/// catalogue (when there is one) has a message `name`; true when it has.
bool known_message(ReadContext& ctx, const YAML::Node& at, const std::string& path, const std::string& name);

std::string text(bool v);
std::string text(double v);
std::string text(const MessageLimits& v);

}  // namespace setting

}  // namespace hil::bench::criteria

namespace hil::bench {
/// A point `[x_m, y_m]` or `{x_m, y_m}` of a campaign file (campaign.cpp).
Vec2 read_point(yaml_input::Collector& r, const YAML::Node& n, const std::string& path);
}  // namespace hil::bench
