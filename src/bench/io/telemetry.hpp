#pragma once
// LCM telemetry: every run writes its telemetry (types in lcmtypes/, package agvlcm) to an
// LCM log file that lcm-logplayer replays; real-time runs also publish on the channels.
//
// Channels: AGV_POSE (agv_pose_t), AGV_WHEELS (agv_wheels_t), AGV_IMU (agv_imu_t),
// AGV_LASER (agv_laser_scan_t), AGV_BUS (agv_bus_stats_t), AGV_VERDICT (agv_verdict_t).
// A scenario's own log uses these names; its published channels, and the campaign's
// joined log, carry its name as a suffix ("AGV_POSE/nominal") when the campaign has
// several scenarios, so that scenarios run side by side (`-j 2`) never share a channel.
// The types are also generated for Python (always) and Java (a jar, when a JDK is
// present) so that lcm-spy and scripts decode them (docs/telemetry.md).
//
// The log is written to PATH.tmp.PID.N and renamed to PATH by commit(); a writer destroyed
// without commit() removes the temporary file, so a killed run leaves no partial log.
// Write errors are std::system_error with errno and the path.

#include <cstdint>
#include <memory>
#include <string>

#include "can/frame.hpp"

namespace lcm {
class LogFile;
class LCM;
}  // namespace lcm

namespace hil::bench {

class TelemetryLog {
 public:
  /// Opens PATH.tmp.PID.N for writing; throws std::system_error (errno and path) on failure.
  explicit TelemetryLog(std::string path);
  ~TelemetryLog();
  TelemetryLog(const TelemetryLog&) = delete;
  TelemetryLog& operator=(const TelemetryLog&) = delete;
  TelemetryLog(TelemetryLog&&) noexcept;
  TelemetryLog& operator=(TelemetryLog&&) noexcept;

  /// Also publishes every message on `lcm_url` (for example "udpm://239.255.76.67:7667"),
  /// on its channel with `channel_suffix` appended ("/nominal"). Throws when LCM cannot
  /// open the provider.
  void publish_to(const std::string& lcm_url, std::string channel_suffix = {});

  /// Writes one encoded message. `t_ns` is simulated time; the log timestamp is in us.
  template <typename Msg>
  void write(const std::string& channel, can::TimeNs t_ns, const Msg& msg) {
    const int n = msg.getEncodedSize();
    scratch_.resize(static_cast<std::size_t>(n));  // reused: no allocation per message
    msg.encode(scratch_.data(), 0, n);
    write_raw(channel, t_ns, scratch_);
  }
  void write_raw(const std::string& channel, can::TimeNs t_ns, const std::string& bytes);

  /// Syncs, closes and renames the temporary to PATH. Throws std::system_error.
  void commit();
  std::uint64_t events() const { return events_; }
  /// Messages the LCM provider refused to send (each is still in the log).
  std::uint64_t publish_failures() const { return publish_failures_; }

 private:
  std::string path_;
  std::string temp_path_;  // unique: PATH.tmp.PID.N (can::create_temporary_beside)
  std::unique_ptr<lcm::LogFile> log_;
  // The log's stdio buffer. After log_, so a move assignment closes the old log before its
  // buffer goes; the destructor closes log_ first.
  std::unique_ptr<char[]> buffer_;
  std::string scratch_;  // the encoded message of write()
  std::unique_ptr<lcm::LCM> lcm_;
  std::string channel_suffix_;  // of published channels
  std::uint64_t events_ = 0;
  std::uint64_t publish_failures_ = 0;
};

}  // namespace hil::bench
