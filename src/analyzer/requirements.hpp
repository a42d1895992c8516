#pragma once
// Requirement files (YAML, read with yaml-cpp) and their verdicts. The format is in
// docs/analyzer.md; in short:
//
//   bus:
//     load_mean_max: 0.50            # fraction of the bus capacity, selected length mode
//     load_peak_max:                 # per window size
//       - {window_ms: 100, max: 0.70}
//   errors:
//     error_frames_max: 0            # error records of any class
//     bus_errors_max: 0              # errors signalled on the wire (prot, ack, buserror)
//     bus_off_max: 0                 # bus-off episodes, all nodes
//     bus_off_duration_max_ms: 100   # longest episode
//   ids:
//     - id: 0x101                    # integer, hex with 0x; extended: true for 29 bits
//       cycle_ms: 10                 # nominal cycle when no DBC gives one
//       jitter_std_max_us: 200       # std of the period
//       jitter_pp_max_us: 1000       # max - min period
//       release_jitter_max_us: 500
//       latency_max_us: 2000         # arbitration latency (queue to SOF)
//       response_max_us: 3000        # queue to end of frame
//       within_rta_bound: true       # measured response <= the RTA bound (needs a DBC)
//       missed_max: 0
//       late_max: 0
//       gap_max_ms: 25               # longest gap between two instances
//   all_ids: {...}                   # the same per-ID limits, for every ID in the trace
//   rta:                             # inputs of the response-time analysis a DBC cannot hold
//     errors: {burst: 1, interval_ms: 10, error_frame_bits: 31}   # Tindell & Burns E(t)
//     messages:                      # per message: min_interval_ms (event messages),
//       - {id: 0x010, min_interval_ms: 20, jitter_us: 100, deadline_ms: 5}
//     nodes:                         # transmit paths, by DBC transmitter name
//       - {node: WHEEL1, tx_buffers: 3, policy: buffer-order, abort: false, txp_by_id: false}
//     estimate_over_bound: warn      # warn (default) or fail: an estimated response above
//                                    # the bound (a trace without queue times)
//   plot_signals: [WHEEL1_STATUS.EncoderPulseRate, TASK.Task]   # DBC signals report.html
//                                    # plots over time (needs the DBC; not a check)
//
// Every check is a verdict with the measured value and the limit. A bad file gives a
// RequirementsError naming file:line:col and the key.

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "analyzer/metrics.hpp"
#include "analyzer/rta.hpp"
#include "analyzer/signals.hpp"
#include "can/dbc.hpp"

namespace hil::analyzer {

class RequirementsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A place in the requirements file, for verdicts that point back at their limit.
struct SourceMark {
  int line = 0;    // 1-based; 0 unknown
  int column = 0;  // 1-based
};

/// One numeric limit with where it was written.
struct Limit {
  double value = 0;
  SourceMark mark;
};

struct IdLimits {
  std::optional<Limit> cycle_ms, jitter_std_max_us, jitter_pp_max_us, release_jitter_max_us,
      latency_max_us, response_max_us, missed_max, late_max, gap_max_ms;
  std::optional<SourceMark> within_rta_bound;  // set when true
};

struct IdRequirement {
  std::uint32_t id = 0;
  bool extended = false;
  SourceMark mark;
  IdLimits limits;
};

struct PeakLimit {
  TimeNs window_ns = 0;
  Limit max;
};

/// The requirements file's rta section.
struct RtaInputs {
  ErrorModel errors;
  std::optional<SourceMark> errors_mark;
  struct Message {
    std::uint32_t id = 0;
    bool extended = false;
    std::optional<double> min_interval_ns, jitter_ns, deadline_ns;
  };
  std::vector<Message> messages;
  std::vector<TransmitPath> nodes;
  bool estimate_over_bound_fails = false;
};

struct Requirements {
  std::string file;
  /// The bus (interface) these limits apply to, from the top-level key `interface`;
  /// empty: every bus of the traces.
  std::string interface;
  std::optional<Limit> load_mean_max;
  std::vector<PeakLimit> load_peak_max;
  std::optional<Limit> error_frames_max, bus_errors_max, bus_off_max, bus_off_duration_max_ms;
  std::vector<IdRequirement> ids;
  std::optional<IdLimits> all_ids;
  RtaInputs rta;
  /// DBC signals report.html plots (`plot_signals`), resolved against the DBC; empty:
  /// the defaults the DBC holds (signals.hpp).
  std::vector<SignalName> plot_signals;
};

/// What a requirements file is read for: its checks (it must set a limit), or only the
/// inputs of its rta section (`cananalyze rta`).
enum class RequirementsUse : std::uint8_t { checks, rta_inputs };

/// Reads a requirements file; throws RequirementsError ("file:line:col: ...") on a syntax
/// error, an unknown key, a value of the wrong type or out of range, a file that sets no
/// limit (it would check nothing), or an unreadable file. With a DBC, an `id` may be a
/// message name and every message and node name is resolved against it ("unknown message
/// 'WHEEL1_CDM' (did you mean WHEEL1_CMD?)"); without one, names are an error.
Requirements load_requirements(const std::string& path, const can::Database* db = nullptr,
                               RequirementsUse purpose = RequirementsUse::checks);
/// The same from text (tests); `name` stands for the file in messages.
Requirements parse_requirements(const std::string& text, const std::string& name, const can::Database* db = nullptr,
                                RequirementsUse purpose = RequirementsUse::checks);

struct Check {
  std::string name;        // e.g. "bus.load_mean", "id.0x101.latency_max"
  std::string group;       // "bus", "errors", "id.0x101" (JUnit classname)
  bool passed = false;
  /// Passed, but only because the requirements ask for a warning: a response estimated
  /// from a trace without queue times above the RTA bound (rta.estimate_over_bound).
  bool warning = false;
  /// Judged on an estimate (a trace without queue times), not a measurement.
  bool estimated = false;
  std::optional<double> measured;  // in `unit`; empty when there is nothing to measure
  double limit = 0;
  std::string unit;        // "", "us", "ms", "count"
  std::string detail;      // human-readable verdict
  SourceMark mark;
};

/// Evaluates every requirement against the metrics (and the RTA, when a DBC was given).
std::vector<Check> evaluate(const Requirements& requirements, const Metrics& metrics,
                            const RtaReport* rta);

/// For a frame over its bound: which frames of its own node went on the bus while its
/// worst instance waited ("0x041 waited behind 0x042, 0x043, 0x044 of node 1"); empty
/// without an exact worst instance.
std::string explain_over_bound(const IdMetrics& metrics);

/// Cycle times the requirements add for identifiers (cycle_ms), for the metrics engine.
void apply_cycle_times(const Requirements& requirements, MetricsEngine& engine);

}  // namespace hil::analyzer
