#pragma once
// What a scenario run records: every event on the virtual bus (the bench trace with queue
// times, the candump text, the frames, the analyzer's metrics, wheel-command and slip times, controller state changes,
// the supervisor's TASK timeline) and the vehicle's ground truth.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "analyzer/metrics.hpp"
#include "bench/bus/virtual_bus.hpp"
#include "bench/campaign/results.hpp"
#include "bench/nodes/messages.hpp"
#include "can/bench_trace.hpp"

namespace hil::bench::run {

/// The vehicle's ground truth at one instant (every 10 ms of a run).
struct Truth {
  TimeNs t_ns;
  double x, y, yaw, speed;
  int rough_wheels = 0;    // wheels whose contact is on a rough area
  bool normal = false;     // the normal wheels carry the vehicle (all four sets)
};

/// Everything recorded on the bus during a run.
class Recorder final : public BusTraceSink {
 public:
  Recorder(const Catalogue& cat, analyzer::MetricsEngine& metrics);

  void on_event(const can::BenchEvent& ev) override;
  void add_line(const can::TimedFrame& tf);

  /// Starts the bench trace (can/bench_trace.hpp) with its header; before the first event.
  void start_bench_trace(TimeNs bit_ns);
  /// Every event of the bus, as cananalyze reads it (trace.bench): the text in pieces of
  /// about kBenchChunkBytes, each line formatted in place at the end of the last piece.
  /// A growing std::string would copy the text at each doubling and touch twice its pages.
  std::vector<std::string> bench_trace_;
  static constexpr std::size_t kBenchChunkBytes = std::size_t{1} << 20;
  std::string candump_;
  std::vector<can::TimedFrame> frames_all_;
  std::uint64_t frames_ = 0, error_frames_ = 0;
  std::uint64_t frames_window_ = 0;
  TimeNs busy_window_ns_ = 0;
  std::array<std::vector<TimeNs>, 4> cmd_times_;
  std::vector<TimeNs> slip_times_;
  std::vector<TimeNs> rough_times_;  // IMU_MOTION with RoughFloor set
  struct WheelModeCmd {
    TimeNs t_ns;
    bool normal;
  };
  std::vector<WheelModeCmd> wheel_mode_cmds_;
  struct WheelCmd {
    TimeNs t_ns;
    int wheel;  // 0..3
    double rate_rad_s;
  };
  std::vector<WheelCmd> wheel_cmds_;  // every WHEELn_CMD's TargetSpeed
  std::vector<Event> events_;
  struct Transition {
    TimeNs t_ns;
    int ctrl;
    int to;
  };
  std::vector<Transition> transitions_;
  TimeNs home_ns_ = -1;
  bool leader_changed_ = false;
  std::vector<int> node_of_ctrl_;  // the node number of each controller index (0: none)
  /// "node N" of a controller index, as events name it.
  std::string node_name(int ctrl) const;

 private:
  const Catalogue& cat_;
  analyzer::MetricsEngine& metrics_;
  std::array<std::uint32_t, 4> cmd_ids_{};
  std::uint32_t imu_motion_id_ = 0, task_id_ = 0, wheel_mode_id_ = 0;
  std::int64_t home_task_ = 0;  // the Task value HomeToCharger
  Decoded dec_;
  int last_issuer_ = 0, last_task_ = -1;
};

}  // namespace hil::bench::run
