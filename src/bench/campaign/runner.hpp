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
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bench/campaign/campaign.hpp"
#include "bench/io/realtime.hpp"
#include "bench/io/rt_scheduling.hpp"
#include "bench/nodes/messages.hpp"
#include "bench/campaign/results.hpp"
#include "can/atomic_file.hpp"
#include "can/file_syncer.hpp"

namespace hil::bench {

/// A run's files on their way into OUT: one can::AtomicFileSet spanning OUT and every
/// scenario folder. Each scenario adds its folder's set when it ends (written, synced and
/// closed under temporary names: on disk, not in memory, no descriptor held), and
/// write_campaign_outputs adds the campaign's own files and puts all of them in place in
/// one commit, so after any failure OUT holds the previous run entirely or the new one
/// entirely. Whatever is still staged when it ends is removed (temporaries and the folders
/// the run made). The files are synced on a thread of their own while the run goes on
/// (syncer(): can::FileSyncer), and the commit waits for every sync before any rename.
class RunFiles {
 public:
  /// `fsync`: the sync call of the run's files (::fsync; tests make it fail).
  explicit RunFiles(can::FileSyncer::FsyncCall fsync = {}) : syncer_(std::move(fsync)) { set_.set_syncer(&syncer_); }
  /// Takes `set` (prepared), leaving it empty. Thread-safe.
  void add(can::AtomicFileSet& set) {
    std::lock_guard lock(mu_);
    set_.absorb(set);
  }
  /// The whole set (write_campaign_outputs; not while scenarios add to it).
  can::AtomicFileSet& set() { return set_; }
  /// Where the sets of the run's scenarios hand their syncs (thread-safe).
  can::FileSyncer* syncer() { return &syncer_; }
  /// Gives the run up after an I/O error: removes everything staged, then says what OUT
  /// holds: "OUT holds the previous run" when any file of the campaign's set or of the
  /// folder of one of `scenarios` (names) is there, else "OUT holds no run (there was none
  /// before)".
  std::string give_up(const std::string& out, const std::vector<std::string>& scenarios);

 private:
  std::mutex mu_;
  can::FileSyncer syncer_;  // before set_: outlives it
  can::AtomicFileSet set_;
};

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
  /// How a paced run waits for its deadlines (io/realtime.hpp): sleep, or the hybrid wait
  /// (sleep to a margin, then spin) that `hilbench certify` uses by default.
  PacerOptions pacer;
  /// Real-time runs: a verdict `realtime_kept` fails when an event ran later than this
  /// (the run does not show the firmware's timing then); 0 = no such verdict.
  double max_lateness_ms = 0;
  /// When set (SIGINT), scenarios not yet started are reported as not run; those running
  /// finish, so every verdict written is a whole one.
  const std::atomic<bool>* stop = nullptr;
  /// Where each scenario's folder set goes when the scenario ends, staged (see RunFiles);
  /// null: the set is put in place at once (a scenario run on its own).
  RunFiles* files = nullptr;
  std::string version;        // of the bench, in summary.json (merge refuses mixed ones)
  /// Real-time runs: added to every 100 ms slice's measured host delay D_j, as if the
  /// kernel had kept the firmware waiting that much longer (tests: a host delay injected
  /// deterministically, seen by the verdicts as a measured one). 0 in every real run.
  double added_host_delay_ms = 0;
  /// Real-time runs: added to every slice's measured timer wake-up latency (tests: timers
  /// that fire late, as a loaded VM's do). 0 in every real run.
  double added_timer_wake_ms = 0;
};

/// Writing the run's own files failed (a full disk, an I/O error, a folder in the way):
/// never a verdict. The campaign stops (scenarios not started are not run), everything
/// staged in RunOptions::files is given up, no campaign report is written, and hilbench
/// exits 1 with the errno text and the path.
class OutputError : public std::runtime_error {
 public:
  explicit OutputError(const std::string& what, std::string folder_holds = {})
      : std::runtime_error(what), folder_holds_(std::move(folder_holds)) {}
  /// What the folder holds now: from run_campaign with RunOptions::files (and merge), all
  /// of OUT ("OUT holds the previous run", or "no run"; RunFiles::give_up); from a scenario
  /// run on its own, its folder ("OUT/scenarios/NAME holds the previous scenario set", or
  /// "no scenario set"; "a mix" only if undoing failed too). Empty when the folder could
  /// not even be made.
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
/// options.out_dir/scenarios/NAME/ when out_dir is set (into options.files, staged, when
/// that is set).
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
/// threads; returns them in campaign order. With out_dir set, options.files should be set
/// too (then nothing is in place before write_campaign_outputs); without it each scenario's
/// folder is replaced when the scenario ends.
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

/// The files of OUT itself: summary.json, junit.xml, report.html, the joined trace.log,
/// trace.pcapng and telemetry.lcmlog, and certificate.json (certify only). A run that does
/// not write one of them removes a previous one with its commit.
inline constexpr const char* kCampaignFiles[] = {"summary.json", "junit.xml",        "report.html",     "trace.log",
                                                 "trace.pcapng", "telemetry.lcmlog", "certificate.json"};

/// Writes OUT's set (kCampaignFiles: the first six, and `extra` files, name and content,
/// e.g. certificate.json) and puts it in place with everything staged in `files` (the
/// scenario folders; the joined traces are read from their temporaries), all together or
/// not at all; throws can::AtomicFileSetError saying what the places hold after a failure
/// (holds_text("run", OUT)).
void write_campaign_outputs(const CampaignResult& result, const std::string& out_dir,
                            const std::vector<std::pair<std::string, std::string>>& extra = {},
                            RunFiles* files = nullptr);

/// The files of a scenario's folder (OUT/scenarios/NAME/), one set replaced all together
/// or not at all: what run_scenario writes there (requirements.yaml only when the scenario
/// has bus criteria).
inline constexpr const char* kScenarioFiles[] = {"trace.bench", "trace.log", "trace.pcapng", "telemetry.lcmlog",
                                                 "requirements.yaml"};

/// Copies the scenario set in folder `from` into folder `to` (made if missing) as one set
/// (can::AtomicFileSet): each of kScenarioFiles that `from` has, and none it lacks (one left
/// in `to` goes). Staged into `files` when given (put in place by write_campaign_outputs),
/// else put in place at once. Throws OutputError saying what `to` holds after a failure.
void copy_scenario_files(const std::string& from, const std::string& to, RunFiles* files = nullptr);

/// Removes the temporaries a killed run left in OUT: PATH.tmp.PID.N (and the pcapng and
/// LCM writers' own PATH.tmp.PID.N.tmp.PID.M) of the files of OUT's set (kCampaignFiles)
/// and of its scenario folders (kScenarioFiles), where process PID is gone. Called by a run
/// that holds OUT (can::FolderLock) before it writes anything; files of other names (a
/// cananalyze report set written into a scenario folder) are left alone, and so are the
/// PATH.old.PID.N a kill within a commit left (the previous files; docs/bench.md). Returns
/// how many it removed; throws std::system_error when a folder cannot be read.
std::size_t remove_stale_temporaries(const std::string& out);

/// hilbench merge's files: copies the scenario folders of each shard (dirs[i]/scenarios/NAME
/// for the scenarios of shards[i]; none where that is OUT's own folder) into OUT, staged,
/// and puts them in place with `merged`'s set (write_campaign_outputs) in one commit.
/// Throws OutputError (a copy failed) or can::AtomicFileSetError (the commit failed), after
/// which OUT holds the previous run entirely (or none), as the error says.
void write_merged_outputs(const std::vector<std::string>& dirs, const std::vector<CampaignResult>& shards,
                          const CampaignResult& merged, const std::string& out);

/// Parses "K/N" (1 <= K <= N); throws std::invalid_argument.
std::pair<int, int> parse_shard(const std::string& text);

inline constexpr TimeNs kJoinedScenarioOffsetNs = 1000LL * 1'000'000'000LL;
inline constexpr TimeNs kJoinedTelemetryGapNs = 1'000'000'000LL;

/// The suffix of a scenario's published telemetry channels: "/NAME" when the campaign
/// has more than one scenario (so channels of scenarios run side by side do not mix),
/// else "" (AGV_POSE).
std::string telemetry_channel_suffix(const Campaign& campaign, int index);

}  // namespace hil::bench
