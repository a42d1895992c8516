#pragma once
// The metrics engine: one streaming pass over the records of a trace, constant work and no
// allocation per frame (per-identifier state is allocated when an identifier first
// appears; window statistics and plot series have a fixed size).
//
// Bus load. Every data or remote frame holds the bus from SOF through its 3-bit
// intermission. A CAN FD frame with BRS spends its data phase (ESI through the last CRC
// bit, can/fd_bitstream.hpp) at the data bit rate: its time is nominal bits x tau_bit +
// data bits x tau_data (can/fd_length.hpp); the load figures are busy time / duration. Its length is counted in all three modes of canbusload (exact stuffing,
// worst case, no stuffing; can/frame_length.hpp); the busy intervals of the selected mode
// are laid on fixed windows (10 ms, 100 ms, 1 s by default, aligned to multiples of the
// window from time 0) and split exactly where a frame straddles a window edge. A window's
// load is busy time / covered time, where covered is the part of the window inside the
// trace; windows covered less than half are left out of the statistics. Window statistics
// are summarised as the trace streams by (quantiles from a fine histogram, see
// WindowSeries): memory depends on the identifiers and nodes seen, not on the trace's
// length or span.
// Error frames (those of the protocol, ACK and bus-error classes: the ones signalled on
// the wire) are counted apart: 6-bit flag + 8-bit delimiter + 3-bit intermission = 17 bits
// each (23 in worst-case mode: up to 6 more bits of superposed flags).
//
// Time convention (source.hpp): a record's time is the end of the frame; its start is
// end - (exact length - 3) x tau_bit unless the source gives it.
//
// Per identifier: count, rate, period mean/min/max and its standard deviation (the jitter
// figure, population std of the inter-arrival times) and peak-to-peak, longest gap, and,
// where a nominal cycle time T is known (DBC), release jitter, missed and late instances:
//   missed  a period p >= 1.5 T counts round(p / T) - 1 missed instances;
//   late    a period T (1 + late_tolerance) < p < 1.5 T counts one late instance;
//   release jitter  peak-to-peak of t_i - (t_0 + k_i T), k_i = round((t_i - t_0) / T),
//           against the nominal schedule anchored at the first instance (clock drift
//           between sender and recorder accumulates into it on long traces).
//
// Arbitration latency (queue to SOF) and response time (queue to end of frame):
//   exact      where a record carries its queue time;
//   estimated  otherwise: a frame that starts back-to-back with the previous one (bus
//              idle gap <= the back-to-back tolerance, default 2 bit times) may have been
//              pending since the start of that busy run, but not before its own previous
//              instance ended; latency is estimated as SOF - max(run start, end of the
//              previous instance), 0 after an idle bus. This is an upper estimate of the
//              blocking a frame saw, not a measurement.
//
// Errors: error records by class bit (linux/can/error.h), TEC/REC where reported
// (CAN_ERR_CNT), controller-state transitions per node (from the CRTL bits, BUSOFF,
// RESTARTED and the counters), bus-off episodes with their durations; a node that sends a
// data frame again has left bus-off. Nodes are the record's node, -1 when unattributed.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "analyzer/histogram.hpp"
#include "analyzer/source.hpp"
#include "can/error_frame.hpp"
#include "can/fd_length.hpp"
#include "can/frame_length.hpp"

namespace hil::analyzer {

struct MetricsConfig {
  std::int64_t bitrate_bps = 125'000;
  /// Bit rate of the data phase of CAN FD frames with BRS; 0: the nominal bitrate.
  std::int64_t data_bitrate_bps = 0;
  /// ISO CAN FD (stuff count field) or the non-ISO Bosch 1.0 frame.
  can::FdFormat fd_format = can::FdFormat::iso;
  can::LengthMode mode = can::LengthMode::exact;  // for window loads and load_mean
  std::vector<TimeNs> windows_ns = {10'000'000, 100'000'000, 1'000'000'000};  // each <= 4 s
  double late_tolerance = 0.10;            // fraction of the cycle time
  TimeNs back_to_back_tolerance_ns = -1;   // -1: two bit times
  std::size_t max_error_events = 100'000;  // kept for the error timeline; the rest counted
  std::size_t max_series_points = 8192;    // of each window series' load plot (>= 2)
};

/// The loads of one window size. The statistics are over every window counted (covered at
/// least half), summarised as the trace streams by: memory is the same for a trace of a
/// second or of a year. `load` is for plots: point i is the largest load of windows
/// [i x group, (i + 1) x group), edge windows included; a trace of more windows than
/// MetricsConfig::max_series_points has group > 1 (a power of two).
struct WindowSeries {
  TimeNs window_ns = 0;
  TimeNs origin_ns = 0;               // start of window 0
  std::vector<float> load;            // per point of `group` windows, fraction 0..1
  std::int64_t group = 1;             // windows per point of `load`
  double mean = 0, peak = 0, p50 = 0, p90 = 0, p95 = 0, p99 = 0;
  TimeNs peak_start_ns = 0;
  std::uint64_t windows_counted = 0;
  std::uint64_t late_records = 0;     // out-of-order records whose window was already summarised
  TimeNs point_ns() const { return window_ns * group; }
};

struct LatencyStats {
  enum class Method : std::uint8_t { none, exact, estimated };
  Method method = Method::none;
  std::uint64_t samples = 0;
  TimeNs min_ns = 0, max_ns = 0, p50_ns = 0, p90_ns = 0, p99_ns = 0;
  double mean_ns = 0;
};
const char* to_string(LatencyStats::Method method);

struct IdMetrics {
  std::uint32_t id = 0;
  bool extended = false;
  std::uint64_t count = 0;          // data + remote frames
  std::uint64_t remote_count = 0;
  int dlc = 0;                      // of the last frame
  int max_data_bytes = 0;           // the longest data field seen (0 for remote frames)
  TimeNs first_ns = 0, last_ns = 0; // end-of-frame times
  double rate_hz = 0;               // (count - 1) / (last - first)
  std::uint64_t periods = 0;        // inter-arrival samples
  double period_mean_ns = 0;
  TimeNs period_min_ns = 0, period_max_ns = 0;
  double jitter_std_ns = 0;         // std of the period
  TimeNs jitter_pp_ns = 0;          // period max - min
  TimeNs longest_gap_ns = 0;        // = period_max_ns
  TimeNs longest_gap_at_ns = 0;     // end of the gap (time of the frame after it)
  std::optional<TimeNs> cycle_ns;   // nominal, from the DBC
  std::optional<TimeNs> release_jitter_ns;
  std::uint64_t missed = 0, late = 0;
  std::uint64_t out_of_order = 0;   // frames earlier than the previous one of the ID
  std::uint64_t bits_exact = 0;
  bool fd = false;                  // some frame of the ID was CAN FD
  bool brs = false;                 // some frame of the ID switched bit rate
  LatencyStats latency;             // queue to SOF
  LatencyStats response;            // queue to end of frame
  /// The instance with the longest exact response, and what its node sent before it.
  struct WorstInstance {
    TimeNs queued_ns = 0, sof_ns = 0, end_ns = 0;
    int node = -1;
    /// Identifiers of frames of the same node with SOF in [queued, SOF), in bus order.
    std::vector<std::uint32_t> ahead_same_node;
    bool ahead_truncated = false;   // more than the node history holds
  };
  std::optional<WorstInstance> worst_response;
  /// For the reports' histograms: periods and latencies (the method of `latency`) in 30
  /// equal bins from the smallest to the largest.
  LinearBins period_bins, latency_bins;
};

struct StateTransition {
  TimeNs time_ns = 0;
  int node = -1;
  can::ControllerState from = can::ControllerState::error_active;
  can::ControllerState to = can::ControllerState::error_active;
  int tec = -1, rec = -1;           // -1 when the record carried no counters
};

struct BusOffEpisode {
  int node = -1;
  TimeNs start_ns = 0, end_ns = 0;
  bool open = false;                // still bus-off at the end of the trace
  TimeNs duration_ns() const { return end_ns - start_ns; }
};

struct ErrorEvent {
  TimeNs time_ns = 0;
  int node = -1;
  std::uint32_t error_class = 0;
};

struct NodeErrors {
  int node = -1;
  std::uint64_t error_frames = 0;
  int max_tec = -1, max_rec = -1, last_tec = -1, last_rec = -1;
  can::ControllerState state = can::ControllerState::error_active;
  std::uint64_t bus_off_count = 0;
  TimeNs bus_off_total_ns = 0, bus_off_max_ns = 0;
};

inline constexpr int kErrorClassBits = 10;  // CAN_ERR_TX_TIMEOUT .. CAN_ERR_CNT
const char* error_class_name(int bit);      // "tx-timeout", "lostarb", ...

struct ErrorMetrics {
  std::uint64_t error_frames = 0;           // all error records
  std::uint64_t bus_errors = 0;             // signalled on the wire (prot/ack/buserror)
  std::array<std::uint64_t, kErrorClassBits> by_class{};
  std::array<std::uint64_t, 8> protocol_types{};  // CAN_ERR_PROT_* bits of data[2]
  std::vector<NodeErrors> nodes;
  std::vector<StateTransition> transitions;
  std::vector<BusOffEpisode> bus_off;
  std::vector<ErrorEvent> events;           // first max_error_events
  std::uint64_t events_dropped = 0;
  // Transitions and bus-off episodes are kept up to max_error_events each too (the node
  // figures above count them all).
  std::uint64_t transitions_dropped = 0, bus_off_dropped = 0;
};

struct BusMetrics {
  std::int64_t bitrate_bps = 0;
  std::int64_t data_bitrate_bps = 0;        // CAN FD data phase (= bitrate_bps if not set)
  can::FdFormat fd_format = can::FdFormat::iso;
  can::LengthMode mode = can::LengthMode::exact;
  std::uint64_t frames = 0;                 // data + remote
  std::uint64_t fd_frames = 0, brs_frames = 0;  // CAN FD frames, those with BRS
  std::uint64_t remote_frames = 0, extended_frames = 0;
  std::uint64_t error_frames = 0;           // all error records (= errors.error_frames)
  std::uint64_t bits_exact = 0, bits_worst_case = 0, bits_no_stuffing = 0;
  /// bits_exact split by bit rate: bits_nominal + bits_data = bits_exact; bits_data are
  /// the data-phase bits of CAN FD frames with BRS (can/fd_bitstream.hpp).
  std::uint64_t bits_nominal = 0, bits_data = 0;
  /// bits_exact as canbusload -e counts it: remote frames with DLC > 0 counted with DLC
  /// zero data bytes (can::canbusload_frame_bits), which the wire does not carry.
  std::uint64_t bits_exact_canbusload = 0;
  std::uint64_t error_bits = 0;             // bus time of error signals, in bits
  TimeNs start_ns = 0, end_ns = 0;          // first SOF, last end of intermission
  TimeNs duration_ns = 0;
  double load_mean = 0;                     // in the selected mode
  double load_mean_exact = 0, load_mean_worst_case = 0, load_mean_no_stuffing = 0;
  double error_load = 0;                    // error_bits x tau / duration
  std::uint64_t out_of_order = 0;           // records earlier than their predecessor
  std::vector<WindowSeries> windows;
};

struct Metrics {
  BusMetrics bus;
  std::vector<IdMetrics> ids;               // sorted by priority (identifier)
  ErrorMetrics errors;
  DurationHistogram latency_all;            // every latency sample of every ID
  LatencyStats::Method latency_method = LatencyStats::Method::none;
  std::vector<std::string> sources;

  const IdMetrics* find(std::uint32_t id, bool extended = false) const;
};

class MetricsEngine {
 public:
  /// Throws std::invalid_argument for a bitrate <= 0 or a window outside (0, 4 s].
  explicit MetricsEngine(MetricsConfig config = {});
  ~MetricsEngine();
  MetricsEngine(const MetricsEngine&) = delete;
  MetricsEngine& operator=(const MetricsEngine&) = delete;

  /// The nominal cycle time of an identifier (from the DBC), for missed/late/release jitter.
  void set_cycle_time(std::uint32_t id, bool extended, TimeNs cycle_ns);
  /// Consumes one record. Records should come in time order; earlier ones are counted
  /// (out_of_order) and kept out of the period statistics.
  void add(const Record& record);
  /// Reads a whole source.
  void add_source(FrameSource& source);
  /// The figures so far (the engine can keep going afterwards).
  Metrics finish() const;

  // Parallel analysis (cananalyze -j N, docs/analyzer.md): a trace cut into chunks, each
  // read by its own engine, the engines merged in trace order. The merged figures are
  // exactly those of one engine reading the whole trace: every sum is an exact integer,
  // and what a chunk cannot know of the chunks before it (the busy run its first frames
  // belong to, the window its first frames share with the previous chunk) is kept aside
  // and settled by merge().
  /// Marks this engine as reading a chunk after the first; call before the first record.
  /// `window_origins`: the window grid of the whole trace (window_origins() of an engine
  /// that read the trace's first frame of this bus), empty if not known.
  void begin_continuation(std::vector<TimeNs> window_origins);
  /// The start of window 0 of each window size; empty before the first data frame.
  std::vector<TimeNs> window_origins() const;
  /// Appends the figures of `next`, an engine of the chunk that follows this engine's
  /// records (begin_continuation). False when the result would not be exactly that of one
  /// engine (records of `next` earlier than this engine's, queue-time records, a node not
  /// error-active at the cut, ...): this engine is then unusable and the caller reads the
  /// trace again with one engine.
  bool merge(MetricsEngine& next);

  const MetricsConfig& config() const { return config_; }

 private:
  struct IdState;
  struct NodeState;
  struct LoadSummary;
  struct WindowAcc;
  struct NodeHistory;

  IdState& id_state(std::uint32_t id, bool extended);
  void new_id(std::int32_t* slot, std::uint32_t id, bool extended);
  NodeState& node_state(int node);
  void add_error(const Record& record, TimeNs end_ns);
  void set_node_state(NodeState& n, can::ControllerState to, TimeNs t, int tec, int rec);
  void add_busy(TimeNs start, TimeNs end);
  void start_windows(TimeNs start);  // lays the window grid at the first busy interval
  void add_segment(WindowAcc& w, std::int64_t index, TimeNs busy, TimeNs end);
  TimeNs duration_ns(std::int64_t bits) const;
  TimeNs duration_ns(const can::PhaseBits& bits) const;  // nominal + data phase

  MetricsConfig config_;
  TimeNs tolerance_ns_ = 0;
  TimeNs bit_ns_ = 0;  // exact bit time in ns, 0 when 1 s / bitrate is not an integer
  TimeNs data_bit_ns_ = 0;  // the same for the data bitrate
  // Busy bits of each mode, nominal and data phase apart, are integers, so that merged
  // chunks give the very sums of one pass: exact ones are bus_.bits_nominal and
  // bus_.bits_data; worst-case and unstuffed ones follow from the frames of each shape.
  // A shape: CAN FD frames by extended x 32 + BRS x 16 + DLC, classical ones by 64 +
  // extended x 16 + data bytes (0 for remote frames). The frames of each shape are
  // counted, and their worst-case and unstuffed sums taken from the counts when they are
  // read (shape_sums()), not added per frame.
  static constexpr std::size_t kShapes = 96;
  static constexpr std::size_t shape_of_classical(bool extended, int data_bytes) {
    return 64U + (extended ? 16U : 0U) + static_cast<std::size_t>(data_bytes);
  }
  std::array<std::array<can::PhaseBits, 2>, kShapes> fixed_{};
  std::array<std::uint64_t, kShapes> shape_frames_{};
  struct ShapeSums {
    std::uint64_t worst_total = 0, plain_total = 0;
    std::array<std::uint64_t, 2> nominal{}, data{};  // worst case, no stuffing
  };
  ShapeSums shape_sums() const;
  // The windows' fast path: a busy interval inside [fast_start_, fast_end_), the window
  // `current` of every window size, only adds to fast_busy_, which belongs to each
  // window's current_busy and is moved there (flush_fast_busy()) before anything else
  // reads or changes the windows.
  TimeNs fast_start_ = 0, fast_end_ = -1;  // empty until the first busy interval
  TimeNs fast_busy_ = 0;
  void flush_fast_busy();
  void add_busy_slow(TimeNs start, TimeNs end);
  void add_busy_windows(TimeNs start, TimeNs end);  // each window size in turn
  std::array<std::int32_t, can::kMaxStandardId + 1> standard_index_{};  // +1; 0 = none
  std::unordered_map<std::uint32_t, std::int32_t> extended_index_;
  std::vector<std::unique_ptr<IdState>> ids_;
  std::unordered_map<std::uint32_t, TimeNs> pending_cycles_;  // set before the ID appears
  std::unordered_map<std::uint32_t, TimeNs> pending_cycles_ext_;
  std::vector<std::unique_ptr<NodeState>> nodes_;
  std::vector<NodeHistory> history_;  // by node index, for the worst instances
  std::vector<WindowAcc> windows_;
  std::vector<std::string> sources_;

  BusMetrics bus_;
  ErrorMetrics errors_;
  bool any_ = false;
  bool windows_started_ = false;
  TimeNs last_time_ = 0;
  TimeNs busy_end_ = kNoTime;   // end of the previous frame's intermission
  TimeNs run_start_ = 0;        // SOF of the first frame of the current busy run
  bool any_exact_ = false, any_estimated_ = false;

  // Chunk after the first (begin_continuation): what merge() settles.
  struct Deferred {                 // an estimated latency that needs the busy run before the chunk
    IdState* id = nullptr;
    TimeNs sof = 0, end = 0, prev_busy_end = kNoTime;
  };
  struct Continuation {
    bool on = false;
    bool started = false;           // a record seen
    bool unmergeable = false;
    bool prefix = true;             // no busy-run break since the chunk's first data frame
    TimeNs min_end = 0;             // earliest record of the chunk
    TimeNs first_end = 0;           // the chunk's first record
    TimeNs first_sof = kNoTime;     // the chunk's first data frame
    TimeNs first_busy_start = kNoTime;
    std::vector<TimeNs> origins;    // the trace's window grid, if known
    std::vector<Deferred> deferred;
  };
  Continuation cont_;
};

}  // namespace hil::analyzer
