#pragma once
// The page around the plots (html_plot.hpp), shared by both HTML reports: one
// self-contained file (nothing loaded from a network) that reads printed and without
// script. The page's script enhances it: tables sort by a click on a column head and
// filter by the text typed above them, a click on a row shows its detail (a histogram)
// beside the table, and a time plot with data gets a "zoom" view drawn by dygraphs
// (Debian's libjs-dygraphs, embedded into the page at build time).

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analyzer/html_plot.hpp"

namespace hil::analyzer::html {

/// The opening of a page: doctype, title, the shared style sheet, `extra_css`.
std::string page_open(const std::string& title, const std::string& extra_css = "");
/// The end of a page: the script (sorting, filtering, row details, dygraphs) and </html>.
std::string page_close();

struct Column {
  std::string label;       // with its unit: "period mean [ms]"
  bool numeric = true;     // sorted as numbers (else as text); right-aligned
};
struct Cell {
  std::string html;                 // already escaped
  std::optional<double> sort;       // the value to sort by; none: sorted last
  static Cell text(const std::string& t);            // escaped text, sorted as text
  static Cell number(double v, int decimals);        // fixed decimals, sorted by v
  static Cell blank() { return {}; }
};
struct Row {
  std::vector<Cell> cells;
  bool failing = false;       // listed first, marked (class "failing" and a sign)
  std::string id;             // element id of the row; empty: none
  std::string detail;         // id of the element shown on a click (a histogram figure)
  std::string why;            // failing rows: what failed, in words (the row's title)
};
struct Table {
  std::string id;
  std::vector<Column> columns;
  std::vector<Row> rows;
  bool filter = true;   // a filter box above the table
  std::string caption;
};
/// The table with its filter box; failing rows first (stably), each with a "FAIL" sign in
/// its first cell. A row with a detail gets a link to it in its first cell (works
/// without script); with script a click anywhere on the row shows the detail in the
/// panel under the table.
std::string render(const Table& table);

/// `body` (HTML this module wrote: every quote in text is escaped) with `prefix` put in
/// front of every id and every reference to one (href="#", data-detail, data-plot,
/// url(#)), so several reports share one page with unique ids.
std::string prefix_ids(const std::string& body, const std::string& prefix);

/// The dygraphs library as embedded (empty when the build had none: the page then keeps
/// its static plots). `embedded_dygraphs_source()` names the file it came from.
const std::string& embedded_dygraphs();
const char* embedded_dygraphs_source();

/// Data for a zoomable view of a time plot: a JSON array of rows [x, y1, y2, ...] with
/// `labels` (x first), in a <script type="application/json"> the page's script hands to
/// dygraphs. `plot_id` is the figure's id.
struct ZoomData {
  std::string plot_id;
  std::vector<std::string> labels;
  std::vector<std::vector<double>> rows;  // NaN: no value
  std::string x_label, y_label;
};
std::string render(const ZoomData& data);

/// A DBC signal decoded from a trace over time (s since the start, physical value).
struct SignalSeries {
  std::string name;  // "WHEEL1_STATUS.EncoderPulseRate"
  std::string signal, unit;
  bool step = false;  // an integer signal (a task, a flag): drawn as held steps
  std::vector<std::pair<double, double>> points;
};
/// The signal plots of both reports: one plot per unit for the continuous signals (the
/// four wheel speeds share one, with a legend), one per held signal; each with `markers`
/// and a zoomable view. Figure k is `id_prefix-k`, its caption `title_prefix` and the
/// signals' names; `x` is the time axis.
std::string render_signal_plots(const std::string& id_prefix, const std::string& title_prefix,
                                const std::vector<SignalSeries>& signals, const std::vector<Marker>& markers,
                                const Axis& x);

}  // namespace hil::analyzer::html
