// The shared plotting module: ticks in engineering units without exponents, axes with
// their labels and units, limit lines, markers and legends only where they belong, and
// long series drawn from a bounded number of points.

#include "analyzer/html_plot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace hil::analyzer::html {
namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(HtmlPlot, NumbersNeverTakeAnExponent) {
  EXPECT_EQ(format_number(1.089e4), "10890");
  EXPECT_EQ(format_number(2.098e8), "209800000");
  EXPECT_EQ(format_number(0.0123), "0.0123");
  EXPECT_EQ(format_number(-0.00001), "-0.00001");
  EXPECT_EQ(format_number(-1e-9), "0");  // below six decimals: zero, without a sign
  EXPECT_EQ(format_fixed(-0.0001, 2), "0.00");
  EXPECT_EQ(format_fixed(12.5, 1), "12.5");
}

TEST(HtmlPlot, ACoordinateIsFmtsOneDecimalTextWhateverItsRounding) {
  // append_fixed1 rounds 10 v itself away from ties and leaves ties, large values and
  // non-finite ones to fmt: the text is "{:.1f}"'s for all of them.
  std::mt19937_64 rng(1);
  std::vector<double> values = {0.0, -0.0, 0.04, -0.04, 0.05, -0.05, 0.25, 0.35, 0.45, -0.25, 2.5, 0.95, 9.95, 99.95,
                                1234.56, 999999.95, 999999.99, 1e6, -1e6, 1e15, 123456789.25, 1e300, 5e-324,
                                std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN()};
  std::uniform_real_distribution<double> coordinate(-2000.0, 2000.0);
  for (int i = 0; i < 20000; ++i) values.push_back(coordinate(rng));
  // Exact ties and their neighbours, where rounding 10 v alone would go wrong.
  for (int k = -2000; k <= 2000; ++k) {
    const double tie = (k + 0.5) / 10.0;
    values.push_back(tie);
    values.push_back(std::nextafter(tie, 1e9));
    values.push_back(std::nextafter(tie, -1e9));
    values.push_back(k * 0.25);
  }
  for (const double v : values) {
    std::string text = "x";
    append_fixed1(text, v);
    EXPECT_EQ(text, "x" + fmt::format("{:.1f}", v)) << fmt::format("{:.17g}", v);
  }
}

TEST(HtmlPlot, TicksStepByOneTwoOrFiveTimesAPowerOfTen) {
  const Ticks t = nice_ticks(0, 10890, 5);
  EXPECT_EQ(t.step, 2000);
  EXPECT_EQ(t.decimals, 0);
  ASSERT_FALSE(t.values.empty());
  EXPECT_EQ(t.values.front(), 0);
  EXPECT_EQ(t.values.back(), 12000);
  const Ticks small = nice_ticks(0, 0.0123, 5);
  EXPECT_DOUBLE_EQ(small.step, 0.002);
  EXPECT_EQ(small.decimals, 3);
  EXPECT_EQ(format_fixed(small.values[1], small.decimals), "0.002");
  const Ticks flat = nice_ticks(5, 5, 5);  // one value: widened around it
  EXPECT_LT(flat.lo, 5);
  EXPECT_GT(flat.hi, 5);
}

LinePlot load_plot() {
  LinePlot p;
  p.id = "load";
  p.title = "Bus load";
  p.x = {"time since scenario start", "s"};
  p.y = {"bus load", "%", 0, 70, true};
  Series s{"load", "", {}, false, "load"};
  for (int i = 0; i <= 200; ++i) s.points.emplace_back(i * 0.1, 40 + (i % 7));
  p.series.push_back(s);
  return p;
}

TEST(HtmlPlot, AxesCarryLabelsUnitsAndTicks) {
  const std::string svg = render(load_plot());
  EXPECT_NE(svg.find("<figure class=\"plot\" id=\"load\">"), std::string::npos);
  EXPECT_NE(svg.find("class=\"axis-label x\""), std::string::npos);
  EXPECT_NE(svg.find(">time since scenario start [s]</text>"), std::string::npos);
  EXPECT_NE(svg.find(">bus load [%]</text>"), std::string::npos);
  // A fixed range is kept: 70 % is the top tick, nothing above it.
  EXPECT_NE(svg.find(">70</text>"), std::string::npos);
  EXPECT_EQ(svg.find(">80</text>"), std::string::npos);
  EXPECT_GE(count(svg, "class=\"tick x\""), 5U);
  EXPECT_EQ(svg.find("e+"), std::string::npos);
}

TEST(HtmlPlot, LimitLinesOnlyWhereACriterionHasALimit) {
  LinePlot p = load_plot();
  EXPECT_EQ(render(p).find("class=\"limit\""), std::string::npos);
  p.y_limits.push_back({60, "limit 60 %"});
  const std::string svg = render(p);
  EXPECT_EQ(count(svg, "class=\"limit\""), 1U);
  EXPECT_NE(svg.find("limit 60 %"), std::string::npos);
  EXPECT_NE(svg.find("class=\"legend\""), std::string::npos);  // the limit is in the legend
}

TEST(HtmlPlot, MarkersForFaultsAndStateChangesInsideTheAxis) {
  LinePlot p = load_plot();
  EXPECT_EQ(render(p).find("class=\"marker"), std::string::npos);
  p.markers.push_back({3.0, "fault: node 1 crashes", Marker::Kind::fault});
  p.markers.push_back({7.5, "task Drive", Marker::Kind::state});
  p.markers.push_back({99.0, "after the end", Marker::Kind::fault});  // outside the axis: not drawn
  const std::string svg = render(p);
  EXPECT_EQ(count(svg, "class=\"marker fault\""), 1U);
  EXPECT_EQ(count(svg, "class=\"marker state\""), 1U);
  EXPECT_NE(svg.find("3.000 s: fault: node 1 crashes"), std::string::npos);
  EXPECT_EQ(svg.find("after the end"), std::string::npos);
}

TEST(HtmlPlot, LegendOnlyWithMoreThanOneSeries) {
  LinePlot p = load_plot();
  EXPECT_EQ(render(p).find("class=\"legend\""), std::string::npos);
  p.series.push_back({"mean", "", {{0, 45}, {20, 45}}, false, "mean"});
  const std::string svg = render(p);
  EXPECT_NE(svg.find("class=\"legend\""), std::string::npos);
  EXPECT_NE(svg.find(">mean</text>"), std::string::npos);
}

TEST(HtmlPlot, LongSeriesAreDrawnFromABoundedNumberOfPoints) {
  LinePlot p;
  p.id = "long";
  p.x = {"time", "s"};
  p.y = {"speed", "rad/s"};
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0, 1);
  Series s{"speed", "", {}, false, ""};
  double peak = 0;
  for (int i = 0; i < 100000; ++i) {
    const double v = noise(rng);
    peak = std::max(peak, v);
    s.points.emplace_back(i * 1e-3, v);
  }
  p.series.push_back(s);
  const std::string svg = render(p);
  const auto from = svg.find("points=\"");
  ASSERT_NE(from, std::string::npos);
  const std::size_t points = count(svg.substr(from, svg.find('"', from + 8) - from), ",");
  EXPECT_LE(points, 4 * 900U);
  EXPECT_GT(points, 800U);
  p.decimate = false;
  EXPECT_GT(render(p).size(), 4 * svg.size());
}

TEST(HtmlPlot, HistogramDrawsItsBinsAndVerticalLimits) {
  HistogramPlot h;
  h.id = "hist";
  h.title = "periods";
  h.x = {"period", "ms"};
  h.y = {"frames", ""};
  h.bins = {{9.9, 10.0, 40}, {10.0, 10.1, 55}, {10.1, 10.2, 0}, {10.2, 10.3, 5}};
  std::string svg = render(h);
  EXPECT_EQ(count(svg, "class=\"bar\""), 3U);  // empty bins draw nothing
  EXPECT_EQ(svg.find("class=\"limit\""), std::string::npos);
  h.x_limits.push_back({10.0, "cycle time 10 ms"});
  svg = render(h);
  EXPECT_EQ(count(svg, "class=\"limit\""), 1U);
  EXPECT_NE(svg.find(">period [ms]</text>"), std::string::npos);
}

TEST(HtmlPlot, BarsMarkFailingRows) {
  BarsPlot b;
  b.id = "bars";
  b.x = {"latency", "us"};
  b.series = {"max"};
  b.tick_name = "bound";
  b.rows = {{"0x010 A", {120}, 300, false}, {"0x020 B", {900}, 500, true}};
  const std::string svg = render(b);
  EXPECT_EQ(count(svg, "font-weight=\"bold\""), 1U);
  EXPECT_EQ(count(svg, "class=\"limit\""), 2U);
  EXPECT_NE(svg.find(">identifier</text>"), std::string::npos);
}

TEST(HtmlPlot, MapHasAxesInMetres) {
  MapFrame f;
  f.x1 = 20;
  f.y1 = 12;
  const std::string svg = render_map("floor", "floor plan", f, "<circle cx=\"1\" cy=\"1\" r=\"1\"/>", {{"#000", "start"}});
  EXPECT_NE(svg.find(">x [m]</text>"), std::string::npos);
  EXPECT_NE(svg.find(">y [m]</text>"), std::string::npos);
  EXPECT_NE(svg.find(">20</text>"), std::string::npos);
  EXPECT_NE(svg.find(">start</text>"), std::string::npos);
}

TEST(HtmlPlot, TextIsEscaped) {
  EXPECT_EQ(escape("a<b & \"c\" 'd'\x01"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;?");
  LinePlot p = load_plot();
  p.title = "<script>";
  EXPECT_EQ(render(p).find("<script>"), std::string::npos);
}

}  // namespace
}  // namespace hil::analyzer::html
