#pragma once
// The campaign runner: each scenario is one deterministic discrete-event run in virtual
// time (its own scheduler, virtual bus with one MCP2515 per present node, Bullet plant,
// emulated firmware and sensors, seeded generator), judged by its criteria.
//
// Per scenario, in OUT/scenarios/NAME/: trace.bench (the bench trace with queue times,
// can/bench_trace.hpp), trace.log (candump -L, interface "agv"), trace.pcapng
// (LINKTYPE_CAN_SOCKETCAN), telemetry.lcmlog, requirements.yaml (its bus criteria for
// cananalyze, run/requirements_file.hpp). In OUT/: summary.json, junit.xml, report.html and
// the joined trace.log, trace.pcapng and telemetry.lcmlog (scenario k on interface agvK,
// 1000 s after scenario k-1), replaced as one set or not at all. Scenarios run in parallel
// over `jobs` threads; results are the same whatever the number of threads.

#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bench/campaign/campaign.hpp"
#include "bench/io/rt_scheduling.hpp"
#include "bench/nodes/messages.hpp"
#include "bench/campaign/results.hpp"

namespace hil::bench {

struct RunOptions {
  std::string out_dir;        // "" = write no files (tests)
  int jobs = 1;               // scenarios run side by side
  int shard_index = 1;        // K of --shard K/N (1-based)
  int shard_count = 1;        // N
  TimeNs plant_step_ns = 1'000'000;  // Bullet's fixed step
  bool stop_when_done = true; // end a scenario 2 s after its mission is done
  std::string lcm_url;        // publish telemetry there too
  bool realtime = false;      // pace to CLOCK_MONOTONIC (always, when a node is a process)
  /// Simulated seconds per second of CLOCK_MONOTONIC (`--pace`); 0 = not paced, as fast as
  /// the machine goes, unless `realtime` or a node is played outside (then 1). A scenario
  /// with external nodes runs at 1 only: run_campaign refuses any other pace.
  double pace = 0;
  /// Real-time scheduling asked for (io/rt_scheduling.hpp) and what the bench got: the
  /// caller applies it to the bench before run_campaign; each firmware process gets the
  /// request's policy and CPUs when it starts. Reported in each scenario's host_timing.
  RtRequest rt_request;
  RtOutcome rt_outcome;
  /// Real-time runs: a verdict `realtime_kept` fails when an event ran later than this
  /// (the run does not show the firmware's timing then); 0 = no such verdict.
  double max_lateness_ms = 0;
  /// When set (SIGINT), scenarios not yet started are reported as not run; those running
  /// finish, so every verdict written is a whole one.
  const std::atomic<bool>* stop = nullptr;
  std::string version;        // of the bench, in summary.json (merge refuses mixed ones)
  /// Real-time runs: added to every 100 ms slice's measured host delay D_j, as if the
  /// kernel had kept the firmware waiting that much longer (tests: a host delay injected
  /// deterministically, seen by the verdicts as a measured one). 0 in every real run.
  double added_host_delay_ms = 0;
};

/// Writing the run's own files failed (a full disk, an I/O error, a folder in the way):
/// never a verdict. The campaign stops (scenarios not started are not run), no campaign
/// report is written, and hilbench exits 1 with the errno text and the path.
class OutputError : public std::runtime_error {
 public:
  explicit OutputError(const std::string& what, std::string folder_holds = {})
      : std::runtime_error(what), folder_holds_(std::move(folder_holds)) {}
  /// What the scenario's folder holds now, when the failure was one of its set's files:
  /// "OUT/scenarios/NAME holds the previous scenario set" (or "no scenario set"; "a mix"
  /// only if undoing failed too). Empty when the folder could not even be made.
  const std::string& folder_holds() const { return folder_holds_; }

 private:
  std::string folder_holds_;
};

/// What one scenario run produced besides its verdict (kept for tests).
struct ScenarioRun {
  ScenarioResult result;
  std::string candump;  // the whole candump text of the run
};

/// Runs scenario `index` of `campaign`. Writes its files under
/// options.out_dir/scenarios/NAME/ when out_dir is set.
ScenarioRun run_scenario(const Campaign& campaign, int index, const Catalogue& catalogue,
                         const RunOptions& options);

/// Asks the kernel for options.rt_request for the calling thread (the scenario threads
/// run_campaign starts afterwards inherit it) and the process, keeps the outcome in
/// options.rt_outcome, and returns what the kernel gave ("SCHED_FIFO priority 10, CPUs
/// 0,1 (2), memory locked (75312 KiB)").
std::string apply_rt_scheduling(RunOptions& options);

/// Called after each scenario completes (from the thread that ran it, serialised).
using ProgressFn = std::function<void(const ScenarioResult&, int done, int total)>;

/// Runs the scenarios of this shard (index % N == K - 1), in parallel over options.jobs
/// threads; returns them in campaign order.
CampaignResult run_campaign(const Campaign& campaign, const Catalogue& catalogue,
                            const RunOptions& options, const ProgressFn& progress = {});

/// The joined traces are made from the scenarios/NAME/ files; scenario k's times are
/// offset by k x 1000 s so their clocks do not overlap, and each has its own interface.
/// The joined telemetry plays the scenarios back to back (lcm-logplayer replays it
/// without idle stretches): each one's log times start kJoinedTelemetryGapNs after the
/// previous one's last message, on channels that carry its name ("AGV_POSE/nominal"); the
/// messages' own utime stays the scenario's time.
/// The interface name of scenario `index` (0-based) in the joined traces: agv1, agv2, ...
std::string joined_interface(int index);

/// Writes OUT's set (summary.json, junit.xml, report.html, the joined trace.log,
/// trace.pcapng and telemetry.lcmlog, and `extra` files: name and content, e.g.
/// certificate.json) all together or not at all; throws can::AtomicFileSetError saying
/// what the folder holds after a failure.
void write_campaign_outputs(const CampaignResult& result, const std::string& out_dir,
                            const std::vector<std::pair<std::string, std::string>>& extra = {});

/// The files of a scenario's folder (OUT/scenarios/NAME/), one set replaced all together
/// or not at all: what run_scenario writes there (requirements.yaml only when the scenario
/// has bus criteria).
inline constexpr const char* kScenarioFiles[] = {"trace.bench", "trace.log", "trace.pcapng", "telemetry.lcmlog",
                                                 "requirements.yaml"};

/// Copies the scenario set in folder `from` into folder `to` (made if missing) as one set
/// (can::AtomicFileSet): each of kScenarioFiles that `from` has, and none it lacks (one left
/// in `to` goes). Throws OutputError saying what `to` holds after a failure.
void copy_scenario_files(const std::string& from, const std::string& to);

/// Parses "K/N" (1 <= K <= N); throws std::invalid_argument.
std::pair<int, int> parse_shard(const std::string& text);

inline constexpr TimeNs kJoinedScenarioOffsetNs = 1000LL * 1'000'000'000LL;
inline constexpr TimeNs kJoinedTelemetryGapNs = 1'000'000'000LL;

/// The suffix of a scenario's published telemetry channels: "/NAME" when the campaign
/// has more than one scenario (so channels of scenarios run side by side do not mix),
/// else "" (AGV_POSE).
std::string telemetry_channel_suffix(const Campaign& campaign, int index);

}  // namespace hil::bench
