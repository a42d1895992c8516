#include "analyzer/html_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>

#include <fmt/compile.h>
#include <fmt/format.h>

namespace hil::analyzer::html {

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20 && ch != '\n' && ch != '\t' && ch != '\r') {
          out += '?';
        } else {
          out += ch;
        }
    }
  }
  return out;
}

const char* palette(std::size_t i) {
  static constexpr const char* kColours[10] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b",
                                               "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#d62728"};
  return kColours[i % 10];
}

std::string format_fixed(double v, int decimals) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
  std::string s;
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("{:.{}f}"), v, std::clamp(decimals, 0, 9));
  if (s.find_first_not_of("-0.") == std::string::npos && s.front() == '-') s.erase(0, 1);
  return s;
}

void append_fixed1(std::string& out, double v) {
  // For |v| < 1e6, 10 v is within 1e-9 of the exact product, so its rounding to an integer
  // is the exact product's unless a tie is within 1e-6 (those, larger values, NaN and
  // infinities go to fmt). The sign is the value's, as printf and fmt write it ("-0.0").
  const double a = std::abs(v);
  if (a < 1e6) {
    const double r = a * 10.0;
    const double whole = std::floor(r);
    const double frac = r - whole;
    if (std::abs(frac - 0.5) > 1e-6) {
      auto tenths = static_cast<std::uint64_t>(whole) + (frac > 0.5 ? 1 : 0);
      char buf[24];
      char* end = buf + sizeof buf;
      char* p = end;
      *--p = static_cast<char>('0' + tenths % 10);
      *--p = '.';
      tenths /= 10;
      do {
        *--p = static_cast<char>('0' + tenths % 10);
        tenths /= 10;
      } while (tenths != 0);
      if (std::signbit(v)) *--p = '-';
      out.append(p, static_cast<std::size_t>(end - p));
      return;
    }
  }
  fmt::format_to(std::back_inserter(out), FMT_COMPILE("{:.1f}"), v);
}

std::string format_number(double v, int digits) {
  if (!std::isfinite(v) || v == 0) return format_fixed(v, 0);
  const int magnitude = static_cast<int>(std::floor(std::log10(std::abs(v))));
  std::string t = format_fixed(v, std::clamp(digits - 1 - magnitude, 0, 6));
  if (t.find('.') != std::string::npos) {
    while (t.back() == '0') t.pop_back();
    if (t.back() == '.') t.pop_back();
  }
  return t == "-0" ? "0" : t;
}

Ticks nice_ticks(double lo, double hi, int target) {
  Ticks t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0, hi = 1;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo <= 0) {
    const double pad = lo == 0 ? 1 : std::abs(lo) * 0.1;
    lo -= pad;
    hi += pad;
  }
  const double raw = (hi - lo) / std::max(1, target);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / power;
  const double mult = f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10;  // the nearest nice step
  t.step = mult * power;
  t.lo = std::floor(lo / t.step + 1e-9) * t.step;
  t.hi = std::ceil(hi / t.step - 1e-9) * t.step;
  t.decimals = std::max(0, -static_cast<int>(std::floor(std::log10(t.step) + 1e-9)));
  for (int i = 0;; ++i) {
    const double v = t.lo + t.step * i;
    if (v > t.hi + t.step * 1e-6 || i > 1000) break;
    t.values.push_back(std::abs(v) < t.step * 1e-9 ? 0.0 : v);
  }
  return t;
}

namespace {

struct Frame {
  Frame(double w, double h) : width(w), height(h) {}
  double width, height, left = 70, right = 20, top = 28, bottom = 44;
  Ticks xt, yt;
  double px(double x) const { return left + (x - xt.lo) / (xt.hi - xt.lo) * (width - left - right); }
  double py(double y) const { return height - bottom - (y - yt.lo) / (yt.hi - yt.lo) * (height - top - bottom); }
  double plot_right() const { return width - right; }
  double plot_bottom() const { return height - bottom; }
};

// The range of an axis: the data's (and the limits'), unless fixed; then rounded out.
Ticks axis_ticks(const Axis& a, double data_lo, double data_hi, int target) {
  double lo = data_lo, hi = data_hi;
  if (a.fixed) {
    lo = a.lo;
    hi = a.hi;
    Ticks t = nice_ticks(lo, hi, target);
    t.lo = lo;
    t.hi = hi;
    t.values.erase(std::remove_if(t.values.begin(), t.values.end(),
                                  [&](double v) { return v < lo - t.step * 1e-6 || v > hi + t.step * 1e-6; }),
                   t.values.end());
    return t;
  }
  if (a.lo != 0 || a.hi != 0) {
    lo = std::min(lo, a.lo);
    hi = std::max(hi, a.hi);
  }
  if (!(lo <= hi)) lo = 0, hi = 1;
  return nice_ticks(lo, hi, target);
}

std::string open_figure(const std::string& id, const std::string& title, double w, double h) {
  return fmt::format("<figure class=\"plot\" id=\"{0}\"><svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{1:.0f}\" "
                     "height=\"{2:.0f}\" viewBox=\"0 0 {1:.0f} {2:.0f}\" role=\"img\" aria-label=\"{3}\"><title>{3}</title>"
                     "<rect x=\"0\" y=\"0\" width=\"{1:.0f}\" height=\"{2:.0f}\" fill=\"#fff\"/>",
                     escape(id), w, h, escape(title));
}

std::string close_figure(const std::string& title) {
  return "</svg><figcaption>" + escape(title) + "</figcaption></figure>\n";
}

std::string draw_axes(const Frame& f, const Axis& x, const Axis& y, bool x_ticks = true, bool y_ticks = true) {
  std::string s = fmt::format(
      "<g class=\"axes\"><line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#333\"/>"
      "<line x1=\"{0:.1f}\" y1=\"{3:.1f}\" x2=\"{0:.1f}\" y2=\"{1:.1f}\" stroke=\"#333\"/>",
      f.left, f.plot_bottom(), f.plot_right(), f.top);
  if (x_ticks) {
    for (const double v : f.xt.values) {
      const double X = f.px(v);
      fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#333\"/>"
                       "<text class=\"tick x\" x=\"{0:.1f}\" y=\"{3:.1f}\" font-size=\"10\" text-anchor=\"middle\">{4}</text>"),
                       X, f.plot_bottom(), f.plot_bottom() + 4, f.plot_bottom() + 15, format_fixed(v, f.xt.decimals));
    }
  }
  if (y_ticks) {
    for (const double v : f.yt.values) {
      const double Y = f.py(v);
      fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#e6e6e6\"/>"
                       "<text class=\"tick y\" x=\"{3:.1f}\" y=\"{4:.1f}\" font-size=\"10\" text-anchor=\"end\">{5}</text>"),
                       f.left, Y, f.plot_right(), f.left - 5, Y + 3.5, format_fixed(v, f.yt.decimals));
    }
  }
  const double mid_y = (f.top + f.plot_bottom()) / 2;
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<text class=\"axis-label x\" x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" text-anchor=\"middle\">{}</text>"),
                   (f.left + f.plot_right()) / 2, f.height - 8, escape(x.text()));
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<text class=\"axis-label y\" x=\"14\" y=\"{0:.1f}\" font-size=\"11\" text-anchor=\"middle\" "
                   "transform=\"rotate(-90 14 {0:.1f})\">{1}</text></g>"),
                   mid_y, escape(y.text()));
  return s;
}

// Legend entries along the top edge, right-aligned: (colour, text, dashed).
std::string draw_legend(const Frame& f, const std::vector<std::tuple<std::string, std::string, bool>>& entries) {
  if (entries.empty()) return "";
  std::string s = "<g class=\"legend\">";
  double x = f.left;
  for (const auto& [colour, text, dashed] : entries) {
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line x1=\"{0:.1f}\" y1=\"12\" x2=\"{1:.1f}\" y2=\"12\" stroke=\"{2}\" stroke-width=\"2\"{3}/>"
                     "<text x=\"{4:.1f}\" y=\"15.5\" font-size=\"10\">{5}</text>"),
                     x, x + 16, colour, dashed ? " stroke-dasharray=\"4 3\"" : "", x + 20, escape(text));
    x += 30 + 6.2 * static_cast<double>(text.size());
  }
  return s + "</g>";
}

// At most two points per pixel column (its min and max, in x order).
std::vector<std::pair<double, double>> decimated(const Frame& f, const std::vector<std::pair<double, double>>& pts) {
  const std::size_t columns = static_cast<std::size_t>(std::max(1.0, f.plot_right() - f.left));
  if (pts.size() <= 2 * columns) return pts;
  std::vector<std::pair<double, double>> out;
  out.reserve(4 * columns);
  std::size_t i = 0;
  while (i < pts.size()) {
    const long column = std::lround(f.px(pts[i].first));
    std::size_t lo = i, hi = i, j = i;
    const std::size_t first = i;
    while (j < pts.size() && std::lround(f.px(pts[j].first)) == column) {
      if (pts[j].second < pts[lo].second) lo = j;
      if (pts[j].second > pts[hi].second) hi = j;
      ++j;
    }
    out.push_back(pts[first]);
    const std::size_t a = std::min(lo, hi), b = std::max(lo, hi);
    if (a != first) out.push_back(pts[a]);
    if (b != a && b != first) out.push_back(pts[b]);
    if (j - 1 != b && j - 1 != first) out.push_back(pts[j - 1]);
    i = j;
  }
  return out;
}

}  // namespace

std::string render(const LinePlot& p) {
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const Series& s : p.series) {
    for (const auto& [x, y] : s.points) {
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      xlo = std::min(xlo, x), xhi = std::max(xhi, x), ylo = std::min(ylo, y), yhi = std::max(yhi, y);
    }
  }
  for (const Limit& l : p.y_limits) ylo = std::min(ylo, l.value), yhi = std::max(yhi, l.value);
  if (!std::isfinite(xlo)) xlo = 0, xhi = 1;
  if (!std::isfinite(ylo)) ylo = 0, yhi = 1;
  Frame f{p.width, p.height};
  f.xt = axis_ticks(p.x, xlo, xhi, 10);
  f.yt = axis_ticks(p.y, ylo, yhi, 5);
  std::string s = open_figure(p.id, p.title, p.width, p.height);
  s += draw_axes(f, p.x, p.y);
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<clipPath id=\"{0}-clip\"><rect x=\"{1:.1f}\" y=\"{2:.1f}\" width=\"{3:.1f}\" height=\"{4:.1f}\"/></clipPath>"
                   "<g clip-path=\"url(#{0}-clip)\">"),
                   escape(p.id), f.left, f.top - 1, f.plot_right() - f.left, f.plot_bottom() - f.top + 2);
  std::vector<std::tuple<std::string, std::string, bool>> legend;
  for (std::size_t i = 0; i < p.series.size(); ++i) {
    const Series& ser = p.series[i];
    const std::string colour = ser.colour.empty() ? palette(i) : ser.colour;
    const auto pts = p.decimate ? decimated(f, ser.points) : ser.points;
    std::string path;
    double prev_y = 0;
    bool first = true;
    for (const auto& [x, y] : pts) {
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      const auto point = [&path](double px, double py) {
        append_fixed1(path, px);
        path += ',';
        append_fixed1(path, py);
        path += ' ';
      };
      if (!first && ser.step) point(f.px(x), f.py(prev_y));
      point(f.px(x), f.py(y));
      prev_y = y;
      first = false;
    }
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<polyline class=\"series\" data-series=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.3\" "
                     "points=\"{}\"><title>{}</title></polyline>"),
                     escape(ser.key.empty() ? ser.name : ser.key), colour, path, escape(ser.name));
    if (p.series.size() > 1) legend.emplace_back(colour, ser.name, false);
  }
  for (const Limit& l : p.y_limits) {
    const double Y = f.py(l.value);
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line class=\"limit\" x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#d62728\" "
                     "stroke-width=\"1.5\" stroke-dasharray=\"6 3\"><title>{3}</title></line>"
                     "<text x=\"{4:.1f}\" y=\"{5:.1f}\" font-size=\"10\" fill=\"#d62728\" text-anchor=\"end\">{3}</text>"),
                     f.left, Y, f.plot_right(), escape(l.label), f.plot_right() - 2, Y - 3);
  }
  bool any_fault = false, any_state = false;
  for (const Marker& m : p.markers) {
    if (m.x < f.xt.lo || m.x > f.xt.hi) continue;
    const bool fault = m.kind == Marker::Kind::fault;
    any_fault |= fault;
    any_state |= !fault;
    const double X = f.px(m.x);
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line class=\"marker {0}\" x1=\"{1:.1f}\" y1=\"{2:.1f}\" x2=\"{1:.1f}\" y2=\"{3:.1f}\" stroke=\"{4}\" "
                     "stroke-width=\"{5}\" stroke-dasharray=\"{6}\"><title>{7}</title></line>"),
                     fault ? "fault" : "state", X, f.top, f.plot_bottom(), fault ? "#d62728" : "#999",
                     fault ? "1.5" : "1", fault ? "2 2" : "1 3", escape(format_fixed(m.x, 3) + " " + p.x.unit + ": " + m.label));
    if (fault) {
      fmt::format_to(std::back_inserter(s), FMT_COMPILE("<path d=\"M{0:.1f},{1:.1f} l-4,-7 h8 z\" fill=\"#d62728\"><title>{2}</title></path>"), X, f.top + 7,
                       escape(format_fixed(m.x, 3) + " " + p.x.unit + ": " + m.label));
    }
  }
  s += "</g>";
  if (!p.y_limits.empty()) legend.emplace_back("#d62728", p.y_limits.size() == 1 ? p.y_limits[0].label : "limits", true);
  if (any_fault) legend.emplace_back("#d62728", "fault (triangle)", true);
  if (any_state) legend.emplace_back("#999", "state change", true);
  s += draw_legend(f, legend);
  return s + close_figure(p.title);
}

std::string render(const HistogramPlot& p) {
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, yhi = 1;
  for (const Bin& b : p.bins) xlo = std::min(xlo, b.lo), xhi = std::max(xhi, b.hi), yhi = std::max(yhi, b.count);
  for (const Limit& l : p.x_limits) xlo = std::min(xlo, l.value), xhi = std::max(xhi, l.value);
  if (!std::isfinite(xlo)) xlo = 0, xhi = 1;
  Frame f{p.width, p.height};
  f.left = 56;
  f.xt = axis_ticks(p.x, xlo, xhi, 5);
  f.yt = axis_ticks(p.y, 0, yhi, 4);
  std::string s = open_figure(p.id, p.title, p.width, p.height);
  s += draw_axes(f, p.x, p.y);
  for (const Bin& b : p.bins) {
    if (b.count <= 0) continue;
    const double x0 = f.px(b.lo), x1 = std::max(x0 + 1, f.px(b.hi));
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<rect class=\"bar\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\">"
                     "<title>{} to {} {}: {}</title></rect>"),
                     x0, f.py(b.count), std::max(1.0, x1 - x0 - 0.5), f.py(0) - f.py(b.count), p.colour,
                     format_fixed(b.lo, f.xt.decimals + 2), format_fixed(b.hi, f.xt.decimals + 2), escape(p.x.unit),
                     format_fixed(b.count, 0));
  }
  std::vector<std::tuple<std::string, std::string, bool>> legend;
  for (std::size_t i = 0; i < p.x_limits.size(); ++i) {
    const Limit& l = p.x_limits[i];
    const char* colour = i == 0 ? "#d62728" : "#9467bd";
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line class=\"limit\" x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"{3}\" "
                     "stroke-width=\"1.5\" stroke-dasharray=\"6 3\"><title>{4}</title></line>"),
                     f.px(l.value), f.top, f.plot_bottom(), colour, escape(l.label));
    legend.emplace_back(colour, l.label, true);
  }
  s += draw_legend(f, legend);
  return s + close_figure(p.title);
}

std::string render(const BarsPlot& p) {
  const double row_h = 6.0 * static_cast<double>(std::max<std::size_t>(1, p.series.size())) + 8;
  Frame f{p.width, 28 + 44 + row_h * static_cast<double>(std::max<std::size_t>(1, p.rows.size()))};
  f.left = 190;
  double xhi = 0;
  for (const BarRow& r : p.rows) {
    for (const double v : r.values) xhi = std::max(xhi, v);
    xhi = std::max(xhi, r.tick);
  }
  f.xt = axis_ticks(p.x, 0, xhi > 0 ? xhi : 1, 8);
  f.yt = nice_ticks(0, 1, 1);
  Axis rows{p.y_label, ""};
  std::string s = open_figure(p.id, p.title, f.width, f.height);
  s += draw_axes(f, p.x, rows, true, false);
  for (std::size_t i = 0; i < p.rows.size(); ++i) {
    const BarRow& r = p.rows[i];
    const double y = f.top + row_h * static_cast<double>(i);
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"end\"{}>{}</text>"), f.left - 4,
                     y + row_h / 2 + 3, r.failing ? " fill=\"#d62728\" font-weight=\"bold\"" : "", escape(r.label));
    for (std::size_t k = 0; k < r.values.size(); ++k) {
      fmt::format_to(std::back_inserter(s), FMT_COMPILE("<rect class=\"bar\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"5\" fill=\"{}\">"
                       "<title>{}: {} {}</title></rect>"),
                       f.left, y + 4 + 6.0 * static_cast<double>(k), std::max(0.0, f.px(r.values[k]) - f.left), palette(k),
                       escape(k < p.series.size() ? p.series[k] : ""), format_fixed(r.values[k], f.xt.decimals + 1),
                       escape(p.x.unit));
    }
    if (r.tick >= 0) {
      fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line class=\"limit\" x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#d62728\" "
                       "stroke-width=\"2\"><title>{3}: {4} {5}</title></line>"),
                       f.px(r.tick), y + 2, y + row_h - 2, escape(p.tick_name), format_fixed(r.tick, f.xt.decimals + 1),
                       escape(p.x.unit));
    }
  }
  std::vector<std::tuple<std::string, std::string, bool>> legend;
  for (std::size_t k = 0; k < p.series.size(); ++k) legend.emplace_back(palette(k), p.series[k], false);
  if (!p.tick_name.empty()) legend.emplace_back("#d62728", p.tick_name, false);
  s += draw_legend(f, legend);
  return s + close_figure(p.title);
}

std::string render_map(const std::string& id, const std::string& title, const MapFrame& m, const std::string& shapes,
                       const std::vector<std::pair<std::string, std::string>>& legend) {
  // The legend wraps onto as many rows as the width needs.
  const double w = std::max(m.width(), 300.0);
  std::vector<std::pair<double, double>> at;  // x, row of each entry
  {
    double x = m.left;
    double row = 0;
    for (const auto& entry : legend) {
      const double width = 22 + 6.2 * static_cast<double>(entry.second.size());
      if (x + width > w && x > m.left) x = m.left, row += 1;
      at.emplace_back(x, row);
      x += width;
    }
  }
  const double rows = at.empty() ? 0 : at.back().second + 1;
  const double h = m.height() + 16 * rows + 4;
  std::string s = open_figure(id, title, w, h);
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#fafaf5\" stroke=\"#888\"/>"),
                   m.px(m.x0), m.py(m.y1), (m.x1 - m.x0) * m.scale, (m.y1 - m.y0) * m.scale);
  const Ticks xt = nice_ticks(m.x0, m.x1, std::max(2, static_cast<int>((m.x1 - m.x0) * m.scale / 60)));
  const Ticks yt = nice_ticks(m.y0, m.y1, std::max(2, static_cast<int>((m.y1 - m.y0) * m.scale / 40)));
  s += "<g class=\"axes\">";
  for (const double v : xt.values) {
    if (v < m.x0 - 1e-9 || v > m.x1 + 1e-9) continue;
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#e0e0e0\"/>"
                     "<text class=\"tick x\" x=\"{0:.1f}\" y=\"{3:.1f}\" font-size=\"10\" text-anchor=\"middle\">{4}</text>"),
                     m.px(v), m.py(m.y1), m.py(m.y0), m.py(m.y0) + 14, format_fixed(v, xt.decimals));
  }
  for (const double v : yt.values) {
    if (v < m.y0 - 1e-9 || v > m.y1 + 1e-9) continue;
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#e0e0e0\"/>"
                     "<text class=\"tick y\" x=\"{3:.1f}\" y=\"{4:.1f}\" font-size=\"10\" text-anchor=\"end\">{5}</text>"),
                     m.px(m.x0), m.py(v), m.px(m.x1), m.px(m.x0) - 4, m.py(v) + 3.5, format_fixed(v, yt.decimals));
  }
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<text class=\"axis-label x\" x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" text-anchor=\"middle\">x [m]</text>"),
                   (m.px(m.x0) + m.px(m.x1)) / 2, m.py(m.y0) + 30);
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<text class=\"axis-label y\" x=\"14\" y=\"{0:.1f}\" font-size=\"11\" text-anchor=\"middle\" "
                   "transform=\"rotate(-90 14 {0:.1f})\">y [m]</text></g>"),
                   (m.py(m.y0) + m.py(m.y1)) / 2);
  s += shapes;
  s += "<g class=\"legend\">";
  for (std::size_t i = 0; i < legend.size(); ++i) {
    const auto& [colour, text] = legend[i];
    const double x = at[i].first, y = m.height() + 16 * at[i].second;
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"10\" height=\"10\" fill=\"{}\" stroke=\"#555\"/>"
                     "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\">{}</text>"),
                     x, y + 2, colour, x + 13, y + 11, escape(text));
  }
  s += "</g>";
  return s + close_figure(title);
}

}  // namespace hil::analyzer::html
