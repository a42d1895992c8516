#pragma once
// From a DBC (can/dbc.hpp) to what the analyzer needs: the message set of the
// response-time analysis and names and nominal cycles for reports.
//
// Every message of the DBC enters the analysis, for it can be on the bus:
//   periodic   GenMsgCycleTime > 0 (a real number of ms) is the period T;
//   sporadic   otherwise, a minimum inter-arrival time from the DBC (GenMsgMinInterval,
//              else GenMsgDelayTime, in ms; the first one given and > 0) or the
//              overrides (the requirements file's rta.messages min_interval_ms);
//   unbounded  otherwise: it counts for blocking, and every message it can interfere with
//              (and itself) is reported without a bound.
// Frames a trace shows that the DBC lacks are added by add_trace_frames() (unbounded,
// with the longest data length seen, unless an override gives them a minimum interval).
// Queuing jitter and deadlines default to 0 and T and can be set per message (overrides).
// CAN FD messages (VFrameFormat StandardCAN_FD/ExtendedCAN_FD or a length above 8) enter
// with their length and BRS (CANFD_BRS): C from the worst-case FD length per phase.

#include <map>
#include <string>
#include <vector>

#include "analyzer/metrics.hpp"
#include "analyzer/report.hpp"
#include "analyzer/rta.hpp"
#include "can/dbc.hpp"

namespace hil::analyzer {

struct Catalogue {
  std::vector<RtaMessage> rta_messages;           // every message, in DBC order, then trace-only frames
  std::map<std::uint32_t, MessageInfo> info;      // every message, by message_key()
  std::vector<std::string> not_periodic;          // names of messages without a cycle time
};

/// Per-message overrides of the RTA inputs, by message_key(); times in ns.
struct RtaOverrides {
  double default_jitter_ns = 0;
  std::map<std::uint32_t, double> jitter_ns;
  std::map<std::uint32_t, double> deadline_ns;
  std::map<std::uint32_t, double> min_interval_ns;  // makes an event message sporadic
};

Catalogue make_catalogue(const can::Database& db, const RtaOverrides& overrides = {});

/// The overrides the requirements file's rta section gives (min_interval_ms, jitter_us,
/// deadline_ms per message).
RtaOverrides rta_overrides(const Requirements& requirements);

/// Adds every identifier of `metrics` the catalogue lacks as a message of the analysis:
/// the longest data length seen, arrival unbounded unless `overrides` gives it a minimum
/// interval, from_trace set. Returns how many were added.
std::size_t add_trace_frames(Catalogue& catalogue, const Metrics& metrics, const RtaOverrides& overrides = {});

/// Loads the DBC at `path` for analysis: a catalogue without messages (no BO_ line) is an
/// error (can::DbcError), not a bus that is trivially schedulable.
can::Database load_catalogue_dbc(const std::string& path);

}  // namespace hil::analyzer
