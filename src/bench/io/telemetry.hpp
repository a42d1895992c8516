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
//
// The log's events are written and read here (lcm_log), in LCM's own log format, instead
// of through lcm::LogFile: its writer makes seven fwrite calls an event, and its reader
// seeks back four bytes after every event (fseeko), which glibc turns into an lseek(2)
// each: 39,890 of them when a paper campaign joined its scenarios' logs. The bytes are
// those of lcm::LogFile (tests read them back with it).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "can/file_io.hpp"
#include "can/frame.hpp"

namespace lcm {
class LCM;
}  // namespace lcm

namespace hil::can {
class FileSyncer;
}  // namespace hil::can

namespace hil::bench {

namespace lcm_log {

/// Appends one event as an LCM log holds it: the sync word 0xEDA1DA01, the event number,
/// the time [us], the channel's and the data's lengths (all big-endian), the channel
/// (`channel` and then `channel_suffix`) and the data.
void append_event(std::string& out, std::int64_t eventnum, std::int64_t timestamp_us, std::string_view channel,
                  std::string_view channel_suffix, std::string_view data);

/// One event read; the views are valid until the next read.
struct Event {
  std::int64_t eventnum = 0;
  std::int64_t timestamp_us = 0;
  std::string_view channel;
  std::string_view data;
};

/// Reads the events of an LCM log the bench wrote (a scenario's telemetry.lcmlog, staged
/// or copied from a shard by merge) through one buffer.
class Reader {
 public:
  /// Throws std::system_error (errno and path).
  explicit Reader(const std::string& path);
  /// The next event; false at the end of the file. Throws std::system_error: errno and
  /// path, or EBADMSG with the path and byte offset of an event that is not whole (no sync
  /// word, a channel of 0 or 1000 bytes and more as LCM refuses, data of more than 64 MiB,
  /// the file ending inside it); lcm::LogFile skipped to the next sync word or stopped there.
  bool next(Event& out);

 private:
  can::InputFile in_;
  std::string channel_;
  std::string data_;
};

}  // namespace lcm_log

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

  /// Syncs, closes and renames the temporary to PATH. Throws std::system_error. With
  /// `syncer`, the sync is left to its thread (PATH is then a temporary of a
  /// can::AtomicFileSet sharing that syncer, whose commit waits for it).
  void commit(can::FileSyncer* syncer = nullptr);
  std::uint64_t events() const { return events_; }
  /// Messages the LCM provider refused to send (each is still in the log).
  std::uint64_t publish_failures() const { return publish_failures_; }

 private:
  std::string path_;
  // PATH.tmp.PID.N until commit(). A run writes thousands of small events: through a
  // 64 KiB buffer, a write(2) per 64 KiB. Not larger, so the kernel copies a buffer that is
  // still in the cache (with 1 MiB the run's system time rose).
  std::optional<can::OutputFile> file_;
  std::string scratch_;  // the encoded message of write()
  std::string event_;    // the event of write_raw() as the log holds it
  std::unique_ptr<lcm::LCM> lcm_;
  std::string channel_suffix_;  // of published channels
  std::uint64_t events_ = 0;
  std::uint64_t publish_failures_ = 0;
};

}  // namespace hil::bench
