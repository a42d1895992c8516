#pragma once
// DBC signals decoded from a trace over time, for the signal plots of both HTML reports:
// the names (MESSAGE.Signal) resolved against the catalogue the one way both the campaign
// file (`plot_signals:`) and the requirements file (`plot_signals:`) resolve them, the
// AGV's default choice, and a recorder whose memory is bounded whatever the trace's length.
//
// SignalRecorder keeps, per signal, time buckets of one width: of each bucket the first,
// the smallest, the largest and the last value (in time order), so a plot shows every
// excursion and every change of a held value's run at the page's resolution. When the
// buckets pass their bound, the width doubles and neighbours are joined: what is kept is
// a function of the frames alone (width w = base x 2^k, the smallest at which the trace
// fits), so the recorders of a trace cut into chunks merge into exactly that of one pass.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "analyzer/html_page.hpp"
#include "analyzer/source.hpp"
#include "can/dbc.hpp"

namespace hil::analyzer {

/// A DBC signal by name: MESSAGE.Signal.
struct SignalName {
  std::string message, signal;
  std::string text() const { return message + "." + signal; }
  bool operator==(const SignalName& o) const { return message == o.message && signal == o.signal; }
};

/// "MESSAGE.Signal" split at its one dot; nullopt for any other text.
std::optional<SignalName> parse_signal_name(std::string_view text);

/// What is wrong with `name` in `db`, or "" when the catalogue has it: "unknown message
/// 'WHEEL1_STATS' (did you mean WHEEL1_STATUS?)", "message TASK has no signal 'Tsk' (did
/// you mean Task?)".
std::string signal_name_problem(const can::Database& db, const SignalName& name);

/// The signals plotted when a file names none: the four wheel speeds (encoder pulse
/// rates), the battery's no-load voltage, the supervisor's task and the slip flag.
inline constexpr const char* kDefaultPlotSignals[] = {
    "WHEEL1_STATUS.EncoderPulseRate", "WHEEL2_STATUS.EncoderPulseRate", "WHEEL3_STATUS.EncoderPulseRate",
    "WHEEL4_STATUS.EncoderPulseRate", "BATTERY_STATUS.NoLoadVoltage",   "TASK.Task",
    "IMU_MOTION.SlipDetected"};
/// Every default signal, as names.
std::vector<SignalName> default_plot_signals();
/// The default signals `db` holds (an AGV catalogue: all of them; another: none or some).
std::vector<SignalName> default_plot_signals(const can::Database& db);

class SignalRecorder {
 public:
  /// `names` must resolve in `db` (signal_name_problem), which outlives the recorder; at
  /// most `max_buckets` buckets per signal are kept (4 points each).
  SignalRecorder(const can::Database& db, const std::vector<SignalName>& names, std::size_t max_buckets = 1024);

  /// Decodes the record's frame if it carries one of the signals (a frame too short for a
  /// signal is left out).
  void add(const Record& record);
  /// Appends the recorder of the records that follow this one's (a later chunk of the
  /// same trace, the same names): the result is that of one recorder reading both.
  void merge(const SignalRecorder& next);

  /// The series, in the order of the names, times in s since `origin_ns`.
  std::vector<html::SignalSeries> series(TimeNs origin_ns) const;
  const std::vector<SignalName>& names() const { return names_; }
  /// The width of a bucket now, ns (tests).
  TimeNs bucket_ns() const { return width_ns_; }

 private:
  struct Point {
    TimeNs t = 0;
    double v = 0;
  };
  struct Bucket {
    std::int64_t index = 0;
    Point first, lo, hi, last;
  };
  struct Track {
    const can::Signal* signal = nullptr;
    std::string unit;
    bool step = false;
    std::vector<Bucket> buckets;
  };
  static void join(Bucket& into, const Bucket& later);
  void put(Track& track, Point p);
  void widen();  // doubles the width of every track's buckets

  std::vector<SignalName> names_;
  std::vector<Track> tracks_;
  std::unordered_map<std::uint32_t, std::vector<std::size_t>> by_key_;  // message_key -> tracks
  std::size_t max_buckets_;
  TimeNs width_ns_ = 1'000'000;  // 1 ms to start
};

}  // namespace hil::analyzer
