#pragma once
// The analyzer's reports: report.json (schema in docs/analyzer.md and
// docs/analyzer-report.schema.json), junit.xml (one testcase per check), report.html
// (self-contained, report_html.cpp: static SVG plots through html_plot.hpp, enhanced by
// the page's script) and the terminal summary. write_reports() writes the
// three files as one set: a failed run leaves the previous set whole, never a mix.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "analyzer/metrics.hpp"
#include "analyzer/requirements.hpp"
#include "analyzer/rta.hpp"
#include "analyzer/signals.hpp"

namespace hil::analyzer {

/// What the catalogue (DBC) says of one message, for names in reports.
struct MessageInfo {
  std::string name;
  std::string sender;
  std::optional<TimeNs> cycle_ns;
};

/// Key of an identifier in maps: the 29/11-bit id with bit 31 set for extended frames.
inline std::uint32_t message_key(std::uint32_t id, bool extended) {
  return extended ? (id | 0x80000000U) : id;
}

struct ReportContext {
  std::vector<std::string> inputs;
  /// A live interface's frames the kernel dropped (SO_RXQ_OVFL); empty for files.
  std::optional<std::uint64_t> dropped_by_kernel;
  std::string dbc_path;            // empty without a DBC
  std::string requirements_path;   // empty without requirements
  const Metrics* metrics = nullptr;
  const RtaReport* rta = nullptr;  // null without a DBC
  std::vector<Check> checks;
  std::map<std::uint32_t, MessageInfo> catalogue;  // by message_key()
  /// The DBC signals chosen for report.html's signal plots (requirements' plot_signals or
  /// the defaults the DBC holds) and their series decoded from the trace (SignalRecorder,
  /// times in s since the first frame); empty without a DBC.
  std::vector<SignalName> plot_signals;
  std::vector<html::SignalSeries> signals;

  bool passed() const;
  const MessageInfo* info(std::uint32_t id, bool extended) const;
};

inline constexpr const char* kReportSchema = "agv-cananalyze-report/1";

/// How latency was obtained, in words (for the report).
std::string latency_method_note(LatencyStats::Method method);

nlohmann::json report_json(const ReportContext& context);
std::string junit_xml(const ReportContext& context);
std::string report_html(const ReportContext& context);
/// The page's content without its head and scripts, for a page of several buses (each
/// body's ids prefixed with html::prefix_ids so they stay unique).
std::string report_html_body(const ReportContext& context);

/// A long text held as pieces of about 1 MiB. Appending never copies what is already held,
/// where a std::string that doubles its buffer holds up to three times its length at once
/// (report.html of thousands of identifiers is tens of MB).
class TextChunks {
 public:
  static constexpr std::size_t kChunkBytes = std::size_t{1} << 20;
  TextChunks& operator+=(std::string_view text);
  const std::vector<std::string>& chunks() const { return chunks_; }
  std::string joined() const;

 private:
  std::vector<std::string> chunks_;
};
/// report_html as pieces, for writing without holding the page in one buffer.
TextChunks report_html_chunks(const ReportContext& context);
/// The terminal summary (fmt tables), ending with the verdict line.
std::string summary_text(const ReportContext& context);
/// The analysis as used, in one line (method, stuffing, error model).
std::string rta_method_text(const RtaReport& rta);

/// `cananalyze rta`: one line per message with its bound.
std::string rta_text(const RtaReport& rta, const std::map<std::uint32_t, MessageInfo>& catalogue);

/// Writes report.json, junit.xml and report.html into `dir` (created if missing), as one
/// set: all three are replaced or none (can::AtomicFileSet). Throws std::system_error
/// (with errno and the path) on failure, can::AtomicFileSetError when the set could not
/// be put in place (it says what the folder holds); no temporary is left behind.
void write_reports(const ReportContext& context, const std::filesystem::path& dir);

/// How to render the three texts of one report set.
struct ReportTexts {
  std::function<std::string()> json, junit;
  std::function<TextChunks()> html;
};
/// Creates `dir` (a dangling symbolic link is an error), holds its FolderLock and replaces
/// report.json, junit.xml and report.html together or not at all. Each text is rendered
/// and written to its temporary before the next is rendered, so only one of them is held
/// in memory at a time (a report of thousands of identifiers is tens of MB of text); a
/// rendering that throws leaves the previous set and no temporary. write_reports and the
/// several-bus report share it.
void write_report_set(const std::filesystem::path& dir, const ReportTexts& render);

/// Writes `text` to `path` through a temporary file and rename (used by write_reports).
void write_file_atomic(const std::filesystem::path& path, const std::string& text);

}  // namespace hil::analyzer
