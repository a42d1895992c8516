#pragma once
// Several buses in one analysis: each interface a trace names (candump interface name,
// ASC/BLF/TRC channel, pcapng interface, SLL2 interface index) is its own bus, measured by
// its own MetricsEngine at its own bitrate and reported side by side.
//
// A layer over the one-bus analysis: BusSet routes records by bus() to one MetricsEngine
// per bus; the report functions here call the one-bus renderers of report.hpp for each
// bus and put the results together:
//   report.json  the one-bus report of the first bus at the top level (one-bus readers
//                keep working), with "buses": [{"name", "config", "bus", ..., "verdict"}]
//                holding every bus; with several buses the top-level "checks" are those of
//                every bus (names prefixed "NAME: ") and "verdict" is theirs together;
//   junit.xml    one <testsuite> per bus ("cananalyze NAME");
//   report.html  one section per bus;
//   summary      one block per bus.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "analyzer/metrics.hpp"
#include "analyzer/report.hpp"
#include "analyzer/signals.hpp"

namespace hil::analyzer {

/// --bitrate values: "125000" (every bus) or "NAME=125000" (one bus), repeatable; the same
/// for --data-bitrate, the CAN FD data phase (0: the bus's bitrate).
struct BitrateOptions {
  std::int64_t default_bps = 125'000;
  std::map<std::string, std::int64_t> by_bus;
  std::int64_t data_default_bps = 0;
  std::map<std::string, std::int64_t> data_by_bus;
  std::int64_t for_bus(const std::string& bus) const {
    const auto it = by_bus.find(bus);
    return it == by_bus.end() ? default_bps : it->second;
  }
  /// The data-phase bitrate of bus `bus`; 0: its bitrate.
  std::int64_t data_for_bus(const std::string& bus) const {
    const auto it = data_by_bus.find(bus);
    return it == data_by_bus.end() ? data_default_bps : it->second;
  }
};

/// Parses --bitrate values; throws std::invalid_argument (saying which value) for a
/// malformed one or a rate outside 1000..1000000 bit/s.
BitrateOptions parse_bitrates(const std::vector<std::string>& values, std::int64_t default_bps = 125'000);
/// Adds --data-bitrate values (B or NAME=B, B from 1000 to 20000000 bit/s) to `rates`;
/// throws std::invalid_argument as parse_bitrates does.
void parse_data_bitrates(BitrateOptions& rates, const std::vector<std::string>& values);

/// The name a bus is reported under: its interface name, or "bus" when the trace has none.
std::string bus_display_name(const std::string& name);

/// One MetricsEngine per bus, created when its first record arrives.
class BusSet {
 public:
  /// Called once for each new bus's engine (cycle times from the DBC or requirements).
  using Setup = std::function<void(const std::string& bus, MetricsEngine& engine)>;
  /// `selected`: the buses to analyse (--bus); empty: every bus.
  BusSet(MetricsConfig base, BitrateOptions bitrates, std::vector<std::string> selected, Setup setup);
  ~BusSet();
  BusSet(const BusSet&) = delete;
  BusSet& operator=(const BusSet&) = delete;

  /// The DBC signals each bus's report plots (`which` gives them for a bus when its first
  /// record arrives; none: no recorder), decoded from its data frames as they pass.
  /// Call before the first record; `db` outlives the set.
  using SignalChoice = std::function<std::vector<SignalName>(const std::string& bus)>;
  void record_signals(const can::Database& db, SignalChoice which);
  /// The signals recorded of bus `bus`; null when none were chosen for it.
  const SignalRecorder* signals(const std::string& bus) const;

  /// Adds a record of bus `bus` (skipped, and counted, if that bus is not selected).
  void add(const std::string& bus, const Record& record);
  /// For a source that numbers its buses (a candump log's interface index): which bus
  /// each number is, learnt from its first record. One Route per source, for as long as
  /// it is read; buses are only ever appended, so a route stays right.
  class Route {
    friend class BusSet;
    std::vector<std::uint32_t> bus_;  // number -> index in buses_ + 1; 0: not known
  };
  /// add() of the record of bus number `index`, named `bus`, of the source of `route`:
  /// the same result, the name compared only for the first record of each number.
  void add(Route& route, std::size_t index, const std::string& bus, const Record& record) {
    if (index < route.bus_.size() && route.bus_[index] != 0) {
      Bus& b = buses_[route.bus_[index] - 1];
      b.engine->add(record);
      if (b.signals) b.signals->add(record);
      return;
    }
    add_and_learn(route, index, bus, record);
  }
  /// The buses in order of first appearance (names as the trace gives them).
  std::vector<std::string> names() const;
  /// Every bus the records named, the skipped (unselected) ones after the others.
  std::vector<std::string> all_names() const;
  /// Metrics of every bus, in the order of names().
  std::vector<Metrics> finish() const;
  /// The bitrate bus `bus` is measured at.
  std::int64_t bitrate(const std::string& bus) const { return bitrates_.for_bus(bus); }
  /// Its CAN FD data-phase bitrate (0: the bitrate).
  std::int64_t data_bitrate(const std::string& bus) const { return bitrates_.data_for_bus(bus); }
  std::uint64_t skipped_records() const { return skipped_; }

  // Parallel analysis (MetricsEngine::merge): this set reads a chunk after the first;
  // `origins` are the window grids of the buses the trace's first chunk begins
  // (window_origins() of a set that read its first records).
  void begin_continuation(std::map<std::string, std::vector<TimeNs>> origins);
  std::map<std::string, std::vector<TimeNs>> window_origins() const;
  /// Appends the set of the chunk that follows; false if the result would not be exactly
  /// that of one pass (this set is then unusable: read the trace again in one pass).
  bool merge(BusSet& next);

 private:
  struct Bus {
    std::string name;
    std::unique_ptr<MetricsEngine> engine;
    std::unique_ptr<SignalRecorder> signals;  // null: no signal plotted on this bus
  };
  MetricsConfig base_;
  BitrateOptions bitrates_;
  std::vector<std::string> selected_;
  Setup setup_;
  const can::Database* signal_db_ = nullptr;
  SignalChoice signal_choice_;
  std::vector<Bus> buses_;
  std::vector<std::string> skipped_names_;
  std::size_t last_ = 0;
  std::uint64_t skipped_ = 0;
  bool continuation_ = false;
  std::map<std::string, std::vector<TimeNs>> origins_;
  Bus& create(const std::string& bus);
  void add_and_learn(Route& route, std::size_t index, const std::string& bus, const Record& record);
};

/// One bus's name and its one-bus report context.
struct BusReport {
  std::string name;
  ReportContext context;
};

nlohmann::json buses_report_json(const std::vector<BusReport>& buses);
std::string buses_junit_xml(const std::vector<BusReport>& buses);
/// report.html of one bus, or one page with a section per bus, as pieces (TextChunks).
TextChunks buses_report_html(const std::vector<BusReport>& buses);
std::string buses_summary_text(const std::vector<BusReport>& buses);
bool buses_passed(const std::vector<BusReport>& buses);

/// Writes report.json, junit.xml and report.html of every bus into `dir`, all or none
/// (as write_reports does for one bus).
void write_bus_reports(const std::vector<BusReport>& buses, const std::filesystem::path& dir);

}  // namespace hil::analyzer
