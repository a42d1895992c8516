#pragma once
// A scenario's outcome and the campaign reports written from it: summary.json (machines,
// and the input of `hilbench merge`), junit.xml (one testcase per scenario, for CI
// servers) and report.html (a self-contained page, report_page.cpp: verdicts with links to
// their evidence, the path over the floor plan, bus load, DBC signals and per-message
// timing over time). Every file is written to a temporary beside it and renamed, so it
// is whole or absent.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "analyzer/verdict.hpp"
#include "bench/campaign/campaign.hpp"

namespace hil::bench {

using hil::Verdict;

struct CriterionResult {
  std::string name;
  Verdict verdict = Verdict::fail;
  double measured = 0.0;
  double limit = 0.0;
  std::string unit;
  std::string evidence;     // one line a person reads
  double uncertainty = 0.0; // expanded uncertainty U of `measured` (docs/verdicts.md); 0: not timing
  bool passed() const { return verdict == Verdict::pass; }
  // Evidence of a failed or inconclusive verdict, for report.html (kept in summary.json,
  // so a merged page has it): the moment it shows (s since the scenario's start, < 0:
  // none) and the frames within +-0.5 s of it, decoded, one line each.
  double at_s = -1;
  std::vector<std::string> excerpt;
  /// The catalogue messages that did not pass it (per-message criteria; kept in
  /// summary.json): their rows of the timing table are the failing ones.
  std::vector<std::string> messages = {};
};

/// What an event of a scenario's timeline is. report.html draws the faults (an injected
/// fault, a node that failed or crashed, a collision, a controller's state change) as red
/// markers and the rest as grey ones on every time axis.
enum class EventKind : std::uint8_t {
  fault,       // an injected fault starts
  node_failed, // an external node failed, its firmware ended, its client was dropped
  collision,   // the chassis touches an obstacle
  controller,  // a controller's error state changed (error-passive, bus-off, back)
  supervisor,  // another node issues TASK
  task,        // the task changed
  wheel_set,   // the supervisor commanded the other wheel set
  floor,       // the inertial node reports a rough floor
  note,        // anything else: an external node started, a link, telemetry
};
std::string_view to_string(EventKind kind);
/// The kind named `name` (to_string's text); nullopt for any other text.
std::optional<EventKind> event_kind_from(std::string_view name);
/// A fault marker (red) rather than a state change (grey).
bool is_fault(EventKind kind);

struct Event {
  double t_s = 0;  // s since the scenario's start
  EventKind kind = EventKind::note;
  std::string what;  // "fault: node 3 crashes", "task Drive"
  /// The timeline's line: "   12.300 s  what".
  std::string line() const;
};

struct PathSample {
  double t_s = 0, x_m = 0, y_m = 0, yaw_rad = 0;
};

struct LoadSample {
  double t_s = 0;    // start of the window
  double load_pct = 0;
};

/// The analyzer's figures for one catalogue message seen on the bus during a scenario.
struct MessageFigures {
  std::string name;
  std::uint32_t id = 0;
  std::string sender;
  std::uint64_t count = 0;
  double period_mean_ms = 0, period_max_ms = 0, jitter_std_ms = 0;
  double cycle_ms = 0;  // GenMsgCycleTime, 0 when not periodic
  double response_max_ms = 0;  // longest response, queue to end of frame (exact), 0 when none
  double longest_gap_at_s = 0;  // when the longest period ended, s since the start
  /// Histograms for report.html: bin i covers [low + i width, low + (i + 1) width) ms.
  struct Bins {
    double low_ms = 0, width_ms = 0;
    std::vector<std::uint64_t> counts;
  };
  Bins periods, latencies;  // period; latency queue to SOF (exact on the virtual bus)
  /// Messages of a node played outside the bench (the firmware under test): each period
  /// over the run, (s since the start at the period's end, period in ms), the shortest and
  /// the longest of every 100 ms kept (run/evidence.hpp); empty for the others.
  std::vector<std::pair<double, double>> period_series = {};
};

/// A DBC signal decoded from the trace over the run, for the report's signal plots.
struct SignalTrace {
  std::string message, signal, unit;
  bool step = false;  // an integer signal (a task, a flag): drawn as held steps
  std::vector<std::pair<double, double>> points;  // (s since the start, physical value)
  std::string name() const { return message + "." + signal; }
};

/// The timing error the host inflicted on a real-time run with external processes,
/// measured per 100 ms slice (docs/verdicts.md): d = the firmware processes' growth of
/// run-queue wait (/proc/PID/schedstat) + the bench's latest event (pacer lateness).
struct HostTiming {
  int slices = 0;                 // slices measured (0: not measured)
  double delay_rms_ms = 0;        // root mean square of d over the slices
  double delay_max_ms = 0;        // largest d
  double fw_wait_ms = 0;          // the firmware's run-queue wait over the run
  double fw_wait_slice_max_ms = 0;
  double bench_late_slice_max_ms = 0;
  double timer_wake_slice_max_ms = 0;  // the host's timer wake-up latency per slice at most
  std::string bench_scheduling;   // what the kernel gave the bench (io/schedstat.hpp)
  std::string fw_scheduling;      // and the firmware process
  std::string scheduling_requested;             // io/rt_scheduling.hpp; "" = nothing asked
  std::vector<std::string> scheduling_refused;  // what the kernel refused, and why
  // Frames of firmware processes: from the kernel's receive stamp (SO_TIMESTAMPNS) to the
  // bench's stamp, the largest; and how many frames had a kernel stamp or had none.
  double stamp_delay_max_ms = 0;
  std::uint64_t frames_kernel_stamped = 0;
  std::uint64_t frames_unstamped = 0;
  // The pacer's wait (io/realtime.hpp): "sleep" or "hybrid"; the CPU its spins took over
  // the run and the hybrid wait's margin at its end (0 for sleep).
  std::string pacer_wait;
  double pacer_spin_ms = 0;
  double pacer_margin_us = 0;
};

/// A change of wheel set the supervisor commanded (WHEEL_MODE_CMD on the bus), where the
/// vehicle was then.
struct WheelSwitch {
  double t_s = 0;
  double x_m = 0, y_m = 0;
  bool normal = false;  // to the normal wheels (else back to the Mecanum wheels)
};

class DetailStore;  // detail_store.hpp

/// Where a DetailStore holds a scenario's details (move_details).
struct StoredDetails {
  std::shared_ptr<const DetailStore> store;
  std::uint64_t offset = 0, size = 0;  // of its record in the store's file
  double bus_load_max_pct = 0;  // the largest value of its bus load series (bus_load_series_max_pct)
};

struct ScenarioResult {
  int index = 0;  // position in the campaign file
  std::string name;
  std::string description;
  Verdict verdict = Verdict::fail;  // the worst of its criteria's (analyzer/verdict.hpp)
  std::string error;  // set when the scenario could not run; then the verdict is fail
  bool passed() const { return !not_run && verdict == Verdict::pass; }
  bool not_run = false;  // the campaign was interrupted before this scenario started
  std::vector<CriterionResult> criteria;
  double sim_s = 0;   // simulated time run
  double wall_s = 0;  // wall-clock time it took
  std::uint64_t frames = 0, error_frames = 0;
  double bus_load_mean_pct = 0, bus_load_peak_pct = 0;
  std::vector<PathSample> path;   // ground truth, every 100 ms
  std::vector<LoadSample> bus_load;  // 100 ms windows
  std::vector<Event> events;         // the timeline, in time order
  // Real-time runs (bench/realtime.hpp): how late events ran against CLOCK_MONOTONIC.
  bool realtime = false;
  double lateness_mean_ms = 0, lateness_max_ms = 0;
  double lateness_max_at_s = 0;  // the scheduler time of the latest event
  std::uint64_t late_events_1ms = 0, paced_events = 0;
  HostTiming host;
  std::vector<MessageFigures> messages;  // report.html's timing per message
  std::vector<SignalTrace> signals;      // report.html's signal plots
  // What the floor plan shows.
  World world;
  Pose2 start;
  std::vector<Vec2> targets;
  std::vector<FrictionPatch> patches;  // from the world and from low_friction faults
  std::vector<WheelSwitch> wheel_switches;
  /// Set when a DetailStore holds this scenario's details (move_details) instead of this
  /// result; the report writers read them back (with_details).
  std::optional<StoredDetails> stored;
};

/// Moves what only a scenario's own entry shows (its section of report.html, its object in
/// summary.json, its messages in certificate.json) from `from` into `to`: the path, the bus
/// load series, the events, the per-message figures, the signal traces, the floor plan
/// (world, start, targets, patches, wheel switches) and each criterion's excerpt and
/// messages. `from` keeps what the tables of every report show: its verdicts, its figures
/// and its texts. The one list of them, for DetailStore (detail_store.hpp).
void move_details(ScenarioResult& from, ScenarioResult& to);
/// `s` with its details: `s` itself when they are in memory, else a copy with them read
/// back from its DetailStore, held in `storage`. Throws what DetailStore::details throws.
const ScenarioResult& with_details(const ScenarioResult& s, ScenarioResult& storage);
/// The largest value of `s`'s bus load series (0 when empty), also when its details are
/// stored.
double bus_load_series_max_pct(const ScenarioResult& s);

/// What `hilbench certify` adds to the report: the build under test and every attempt.
struct Certification {
  std::string firmware_path, firmware_sha256;
  int node = 0;
  std::string node_name;  // the catalogue's name of the node (BU_), whose messages are plotted
  std::string dbc_path, dbc_sha256;
  struct Attempt {
    int number = 0;
    std::string started_utc;
    Verdict verdict = Verdict::fail;
    std::vector<std::pair<std::string, Verdict>> scenarios;  // name, verdict
  };
  std::vector<Attempt> attempts;
};

struct CampaignResult {
  std::string campaign;
  std::string source;  // campaign file
  std::string shard;   // "K/N" or "" for the whole campaign
  int scenario_count = 0;  // scenarios in the whole campaign
  std::string campaign_sha256;              // of the campaign file's content
  std::string version;                      // of the bench that ran it
  std::vector<std::string> scenario_names;  // of the whole campaign, by index
  std::vector<std::uint64_t> seeds;         // of the whole campaign, by index
  std::vector<ScenarioResult> scenarios;  // by index
  double wall_s = 0;
  std::optional<Certification> certification;  // set by hilbench certify (not in summary.json)
  /// fail when a scenario failed or could not run or none ran, else inconclusive when
  /// one is, else pass.
  Verdict verdict() const;
  bool passed() const { return verdict() == Verdict::pass; }
  double sim_s() const;
};

nlohmann::json to_json(const CampaignResult& r);
/// A scenario's object in summary.json (with_details first, if its details are stored).
nlohmann::json scenario_json(const ScenarioResult& s);
/// The record a DetailStore keeps of a scenario: scenario_json with each series of numbers
/// (signal points, message periods, path, bus load) as one binary value of the doubles as
/// in memory (read back by the same process only), for CBOR. scenario_from_json reads both.
nlohmann::json scenario_record_json(const ScenarioResult& s);
/// Reads what scenario_json (or scenario_record_json) wrote; throws std::runtime_error or
/// nlohmann::json::exception.
ScenarioResult scenario_from_json(const nlohmann::json& j);
/// Reads what to_json wrote; throws std::runtime_error naming `source` on bad content.
CampaignResult campaign_from_json(const nlohmann::json& j, const std::string& source);

/// Where a report is written piece by piece (an AtomicFile's write, a string's append).
using TextSink = std::function<void(std::string_view)>;
/// The report texts of a campaign (runner.cpp writes them as one set with the traces),
/// each written to `out` piece by piece, a scenario at a time, so that no text of the
/// whole campaign is held at once and a scenario's details are read back from its
/// DetailStore only while its part is written.
void write_summary_json(const CampaignResult& r, const TextSink& out);
void write_junit_xml(const CampaignResult& r, const TextSink& out);
/// report.html: bench/campaign/report_page.cpp, drawn through analyzer/html_plot.hpp.
void write_report_html(const CampaignResult& r, const TextSink& out);

/// The two reports that show each scenario's details, written side by side (runner.cpp):
/// construction writes what comes before the scenarios, scenario() the next scenario's
/// part (given with its details: with_details), finish() the rest. write_summary_json and
/// write_report_html are these with each scenario's details read back; writing both side
/// by side reads each scenario's details once for the two.
class SummaryJsonWriter {
 public:
  SummaryJsonWriter(const CampaignResult& r, TextSink out);
  /// The next scenario of r.scenarios, with its details.
  void scenario(const ScenarioResult& full);
  void finish();

 private:
  TextSink out_;
  std::string tail_;  // what follows the scenarios' array
  std::size_t count_ = 0;  // of r.scenarios
  std::size_t done_ = 0;
};
class ReportHtmlWriter {
 public:
  ReportHtmlWriter(const CampaignResult& r, TextSink out);
  /// The next scenario of r.scenarios, with its details: its section.
  void scenario(const ScenarioResult& full);
  void finish();

 private:
  TextSink out_;
  double top_ = 10;  // the top of every load plot
};
/// The same texts whole (tests): summary_json_text is to_json(r).dump(1) and a newline.
std::string summary_json_text(const CampaignResult& r);
std::string junit_xml_text(const CampaignResult& r);
std::string report_html_text(const CampaignResult& r);
/// Each written alone, whole or absent (tests).
void write_summary_json(const CampaignResult& r, const std::string& path);
void write_junit_xml(const CampaignResult& r, const std::string& path);
void write_report_html(const CampaignResult& r, const std::string& path);

/// The terminal's summary table.
std::string summary_table(const CampaignResult& r);

/// Joins shard results (each a CampaignResult of one shard) into one; throws
/// std::runtime_error if they come from different campaigns (name, content hash, seeds),
/// different bench versions, or a scenario is twice. A scenario no shard ran is an error
/// naming its shard (1-based, "K/N") and name, unless `allow_partial`: then it is in the
/// result as not run.
CampaignResult merge_results(const std::vector<CampaignResult>& shards, bool allow_partial = false);

/// A message's timing figures as JSON: name, id, sender, count, period_mean_ms,
/// period_max_ms, jitter_std_ms, cycle_ms. Their one home: summary.json's "messages" (which
/// add the response time and histograms) and certificate.json's "bus.messages" use it.
nlohmann::json message_timing_json(const MessageFigures& m);

/// The host's timing error as JSON (summary.json and certificate.json); null when not measured.
nlohmann::json host_timing_json(const HostTiming& h);

/// A number to four significant digits without exponent or trailing zeros ("7.13",
/// "1520", "0.0123"); "inf" when infinite.
std::string format_number(double v);
/// "measured [± U] unit, limit L unit" of a criterion.
std::string format_measure(const CriterionResult& c);

}  // namespace hil::bench
