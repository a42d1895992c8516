#pragma once
// One scenario run: a deterministic discrete-event run in virtual time (or paced to real
// time when a node is played outside) of its own scheduler, virtual bus, plant, emulated
// firmware and external nodes. Its parts, one file each in this folder:
//   world_building.cpp  the plant, the laser, the controllers and the emulated firmware
//   fault_schedule.cpp  the scenario's faults put on the timeline
//   externals.cpp       firmware processes behind bridges and real nodes on SocketCAN
//   recorder.cpp        what the bus carried (Recorder)
//   telemetry_tick.cpp  the LCM telemetry of the run
//   scenario_run.cpp    the run loop, the verdicts (bench/campaign/criteria/) and files
//   requirements_file.cpp  its bus criteria as cananalyze requirements

#include <array>
#include <deque>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "analyzer/metrics.hpp"
#include "bench/bus/virtual_bus.hpp"
#include "bench/campaign/campaign.hpp"
#include "bench/campaign/results.hpp"
#include "bench/campaign/run/common.hpp"
#include "bench/campaign/run/port_link.hpp"
#include "bench/campaign/run/recorder.hpp"
#include "bench/campaign/runner.hpp"
#include "bench/campaign/senders.hpp"
#include "bench/io/bridge_server.hpp"
#include "bench/io/firmware_process.hpp"
#include "bench/io/realtime.hpp"
#include "bench/io/socketcan_node.hpp"
#include "bench/io/telemetry.hpp"
#include "bench/nodes/lms291.hpp"
#include "bench/nodes/messages.hpp"
#include "bench/nodes/node.hpp"
#include "bench/scheduler.hpp"
#include "can/atomic_file.hpp"
#include "plant/plant.hpp"

namespace hil::bench::run {

class Run {
 public:
  Run(const Campaign& campaign, int index, const Catalogue& cat, const RunOptions& opt)
      : campaign_(campaign), sc_(campaign.scenarios.at(static_cast<std::size_t>(index))), index_(index),
        cat_(cat), opt_(opt), rng_(sc_.seed), bus_(sched_, rng_), metrics_(metrics_config()),
        recorder_(cat, metrics_) {}

  ScenarioRun run();

 private:
  static analyzer::MetricsConfig metrics_config() {
    analyzer::MetricsConfig c;
    c.windows_ns = {100 * kMs, 1 * kS};
    return c;
  }
  void build();
  void schedule_faults();
  void sample_truth();
  void telemetry_tick();
  /// The bus figures of the result, then every criterion of the table (criteria/table.cpp).
  void evaluate(ScenarioResult& r);
  bool sensor_failed(Sensor s) const;
  double battery_drain_v() const;
  RfReadingHw rf_reading();

  const Campaign& campaign_;
  const Scenario& sc_;
  int index_;
  const Catalogue& cat_;
  RunOptions opt_;
  std::mt19937_64 rng_;
  Scheduler sched_;
  VirtualBus bus_;
  analyzer::MetricsEngine metrics_;
  Recorder recorder_;
  std::vector<FrictionPatch> patches_;
  std::unique_ptr<plant::Plant> plant_;
  std::unique_ptr<lms::Lms291> lms_;
  std::array<int, kNodeCount> ctrl_{};  // controller index per node, -1 absent
  std::vector<std::unique_ptr<CanPortLink>> links_;
  std::array<std::unique_ptr<NodeFirmware>, kNodeCount> fw_{};
  // The scenario's folder is one set, as the campaign's is: its files are members of
  // files_ from the start (the telemetry log is written into its member all along) and are
  // put in place together by write_files(), or handed, synced and closed, to
  // RunOptions::files to be put in place with the whole run; any failure gives the set up
  // (output_failed), and the folders it made go with it.
  std::string dir_;
  std::unique_ptr<can::AtomicFileSet> files_;
  can::AtomicFile* bench_file_ = nullptr;      // trace.bench
  can::AtomicFile* candump_file_ = nullptr;    // trace.log
  can::AtomicFile* pcapng_file_ = nullptr;     // trace.pcapng
  can::AtomicFile* telemetry_file_ = nullptr;  // telemetry.lcmlog
  std::unique_ptr<TelemetryLog> telemetry_;    // writes beside telemetry_file_, renames onto it
  std::string requirements_;  // requirements.yaml (run/requirements_file.hpp)
  void open_files();
  void write_files(const ScenarioResult& r);
  /// An I/O error of the scenario's own files (`cause`): the set is given up, no temporary
  /// stays, and the OutputError says what the folder holds.
  [[noreturn]] void output_failed(const std::exception& cause);
  std::vector<Truth> truth_;
  std::vector<PathSample> path_;
  int collisions_ = 0;
  bool in_collision_ = false;
  TimeNs patch_entry_ns_ = -1;
  TimeNs done_since_ns_ = -1;
  TimeNs end_ns_ = 0;
  std::uint64_t last_scan_count_ = 0;
  std::vector<Event> fault_events_;
  // The host's timing error, per 100 ms slice of a real-time run (docs/verdicts.md).
  void sample_host_timing();
  std::vector<double> host_delay_ms_;  // per slice: criteria::uncertainty::slice_delay_ms
  double fw_wait_ms_ = 0, fw_wait_slice_max_ms_ = 0, bench_late_slice_max_ms_ = 0, timer_wake_slice_max_ms_ = 0;
  std::string fw_scheduling_;
  std::vector<std::string> rt_refused_;  // the firmware processes' (once each)
  // A firmware process's frame: from its kernel arrival stamp to the bench's stamp (ns).
  TimeNs stamp_delay_slice_max_ns_ = 0, stamp_delay_max_ns_ = 0;
  std::uint64_t frames_kernel_stamped_ = 0;

  // External nodes: played by firmware processes, each behind a bridge of its own (so a
  // frame a client sends is known to come from that node's controller), or real nodes on
  // a SocketCAN interface (`real`, bench/socketcan_node.hpp).
  struct External {
    int node = 0;
    ExternalProcess spec;
    std::vector<std::string> argv;  // placeholders substituted
    std::unique_ptr<BridgeServer> bridge;
    std::unique_ptr<FirmwareProcess> process;
    std::shared_ptr<SocketCanNode> real;  // the gateway of its interface, shared by its real nodes
    bool polls = false;                    // this node's entry polls the gateway (its first node)
    TimeNs next_io_ns = 0;  // a real wheel node's next HIL_ENCODER_N
    CanPortLink* link = nullptr;
    std::deque<can::Frame> txq;  // frames from the process waiting for a TX buffer
    bool failed = false;
    std::string failure;  // exit status and last output
    int restarts = 0;
    pid_t stat_pid = -1;            // the process whose run-queue wait stat_wait_ns is
    std::uint64_t stat_wait_ns = 0; // at the last slice

    /// A frame the outside node sent: to its controller's TX buffers, in order, behind
    /// a software queue of 64 frames (as a firmware's own queue would overflow).
    void submit(const can::Frame& f) {
      txq.push_back(f);
      drain();
      if (txq.size() > 64) txq.pop_front();
    }
    void drain() {
      while (!txq.empty() && link->try_send(txq.front())) txq.pop_front();
    }
  };
  /// Hands a frame that bridge `e` just read to `deliver` at the frame's arrival time on
  /// the scheduler's clock (an event, when that is still ahead of now()), or at once when
  /// the bench has moved past it; records the delay between arrival and stamp.
  void at_arrival(External& e, std::function<void()> deliver);
  /// Starts the process of external node `e` with the requested real-time scheduling.
  void start_process(External& e);
  void build_external(int node, Mcp2515& mcp);
  /// The gateway of one interface for every real node on it (bench/campaign/senders.hpp
  /// tells whose each frame is).
  void build_real_nodes(const std::string& interface);
  External* external_of(int node);
  /// Marks an external node failed: its controller goes silent; `summary` goes into the
  /// events, `detail` (default "at T s: summary") into its verdict's evidence.
  void fail_external(External& e, const std::string& summary, const std::string& detail = {});
  /// Fails every real node behind `gateway` (their interface failed).
  void fail_gateway(const SocketCanNode& gateway, const std::string& summary);
  void start_externals();
  void serve_externals(int timeout_ms);
  void send_encoder(External& e);
  std::vector<std::unique_ptr<External>> externals_;
  std::vector<std::unique_ptr<RealSenders>> senders_;  // one per interface with real nodes
  std::unique_ptr<RealtimePacer> pacer_;
};

}  // namespace hil::bench::run
