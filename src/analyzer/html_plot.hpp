#pragma once
// The one plotting module of both HTML reports (cananalyze's report.html, and hilbench's
// report.html and certify page): static SVG that reads printed and without script, with
// axes, units, ticks in engineering units (never an exponent: the caller scales to ms, %,
// m, V and names the unit), limit lines, fault and state markers on time axes and a
// legend where there is more than one series. The page's script (html_page.hpp) only
// enhances it: zoom (dygraphs), sorting, filtering.
//
// Written by hand: no Debian-packaged C++ library emits standalone SVG charts, and the
// page must read without script, so the charting library (dygraphs, embedded by
// html_page.hpp) can enhance a plot but not draw the printed one.
//
// Every figure is <figure class="plot" id="ID">: its <svg> holds one text of class
// "axis-label x" and one of class "axis-label y" (what the browser test looks for),
// ticks of class "tick", limit lines of class "limit", markers of class "marker".

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hil::analyzer::html {

/// Text for HTML, SVG and XML (both reports' junit.xml too): & < > " ' escaped (the
/// apostrophe as &#39;, which HTML 4 reads as well as XML), control characters other than
/// tab and line ends (which XML 1.0 does not allow) replaced by '?'.
std::string escape(std::string_view text);

/// Ticks of an axis from lo to hi at a step of 1, 2 or 5 times a power of ten (the
/// nearest to (hi - lo) / `target`), each formatted with as many decimals as the step needs, without
/// exponent.
struct Ticks {
  double lo = 0, hi = 1, step = 1;
  int decimals = 0;
  std::vector<double> values;
};
Ticks nice_ticks(double lo, double hi, int target = 5);
/// `v` with `decimals` decimals, never an exponent, "-0" shown as "0".
std::string format_fixed(double v, int decimals);
/// Appends `v` as fmt's "{:.1f}" writes it (a plot's coordinates, point by point): the
/// tenths rounded from 10 v where no tie is near, else by fmt itself.
void append_fixed1(std::string& out, double v);
/// `v` to `digits` significant digits (at most 6 decimals), never an exponent, trailing
/// zeros dropped: 10890 -> "10890", 0.0123 -> "0.0123", 209800000 -> "209800000".
std::string format_number(double v, int digits = 4);

struct Axis {
  std::string label;  // "time since scenario start", "bus load"
  std::string unit;   // "s", "%", "ms", "V"; shown as "label [unit]"
  /// The range: used as given when `fixed`, else widened to the data (and limits) and
  /// rounded out to ticks. lo and hi both 0 and not fixed: from the data alone.
  double lo = 0, hi = 0;
  bool fixed = false;
  std::string text() const { return unit.empty() ? label : label + " [" + unit + "]"; }
};

struct Series {
  std::string name;
  std::string colour;  // CSS colour; empty: from the palette
  std::vector<std::pair<double, double>> points;  // (x, y) in axis units, x ascending
  bool step = false;  // a held value (task, flags): drawn as steps
  /// Identifies the series for the page's script (dygraphs zoom); empty: none.
  std::string key;
};

/// A horizontal line at a value of the y axis (a criterion's limit), or a vertical one at
/// a value of the x axis (a cycle time, an RTA bound).
struct Limit {
  double value = 0;
  std::string label;  // "limit 40 %"
};

/// A vertical marker on a time axis: a fault (red) or a state change (grey).
struct Marker {
  enum class Kind { fault, state };
  double x = 0;
  std::string label;
  Kind kind = Kind::fault;
};

struct LinePlot {
  std::string id;     // the figure's id (unique in the page)
  std::string title;  // caption
  Axis x, y;
  std::vector<Series> series;
  std::vector<Limit> y_limits;
  std::vector<Marker> markers;
  double width = 900, height = 260;
  /// A point per pixel column kept at most (min and max of the column), so 10^5 samples
  /// draw as a few thousand.
  bool decimate = true;
};
std::string render(const LinePlot& plot);

/// Vertical bars over an x range (a histogram): bin i covers [lo_i, hi_i).
struct Bin {
  double lo = 0, hi = 0, count = 0;
};
struct HistogramPlot {
  std::string id, title;
  Axis x, y;
  std::vector<Bin> bins;
  std::vector<Limit> x_limits;  // vertical lines: the cycle time, an RTA bound
  std::string colour = "#2ca02c";
  double width = 420, height = 200;
};
std::string render(const HistogramPlot& plot);

/// Horizontal bars, one row per item (latency per identifier), several bars per row (one
/// per series name), an optional tick per row (its bound) and the row's label.
struct BarRow {
  std::string label;
  std::vector<double> values;  // one per BarsPlot::series
  double tick = -1;            // < 0: none
  bool failing = false;        // label drawn red and bold
};
struct BarsPlot {
  std::string id, title;
  Axis x;
  std::string y_label = "identifier";  // what the rows are
  std::vector<std::string> series;  // names, for the legend
  std::string tick_name;            // legend text of the ticks ("RTA bound")
  std::vector<BarRow> rows;
  double width = 900;
};
std::string render(const BarsPlot& plot);

/// The floor plan's frame: a plot in metres with equal scales on both axes. Shapes are
/// given in SVG by the caller through `to_svg`, which maps world metres to pixels.
struct MapFrame {
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;  // the world in m
  double scale = 40;                        // px per m
  double left = 50, bottom = 40, top = 10, right = 10;
  double px(double x_m) const { return left + (x_m - x0) * scale; }
  double py(double y_m) const { return top + (y1 - y_m) * scale; }
  double width() const { return left + right + (x1 - x0) * scale; }
  double height() const { return top + bottom + (y1 - y0) * scale; }
};
/// `<figure>` with an SVG of the frame, its axes in m, the caller's `shapes` and legend
/// entries (colour, text).
std::string render_map(const std::string& id, const std::string& title, const MapFrame& frame,
                       const std::string& shapes, const std::vector<std::pair<std::string, std::string>>& legend);

/// A colour of the palette by index (repeats after ten).
const char* palette(std::size_t i);

}  // namespace hil::analyzer::html
