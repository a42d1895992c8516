#include "analyzer/html_page.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>

#include <fmt/compile.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "analyzer/html_plot.hpp"

namespace hil::analyzer::html {

namespace assets {
extern const char kDygraphs[];
extern const char kDygraphsSource[];
extern const char kPageScript[];
}  // namespace assets

const std::string& embedded_dygraphs() {
  static const std::string text = assets::kDygraphs;
  return text;
}
const char* embedded_dygraphs_source() { return assets::kDygraphsSource; }

namespace {

constexpr const char* kStyle =
    "body{font-family:sans-serif;margin:1.5em;color:#222;max-width:1200px}"
    "table{border-collapse:collapse;margin:.5em 0}"
    "td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px;text-align:left;vertical-align:top}"
    "th{background:#f3f3f3}td.n,th.n{text-align:right}"
    "th.sortable{cursor:pointer}th[aria-sort=ascending]::after{content:' \\25B2'}"
    "th[aria-sort=descending]::after{content:' \\25BC'}"
    "tr.failing td{background:#fde2e2}tr.selected td{outline:2px solid #1f77b4}tr.clickable{cursor:pointer}"
    ".sign{color:#c62828;font-weight:bold}"
    ".pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}"
    ".inconclusive{color:#b26a00;font-weight:bold}"
    "figure.plot{margin:.6em 0;display:inline-block;vertical-align:top}figure.plot svg{border:1px solid #ddd;max-width:100%;height:auto}"
    "figcaption{font-size:12px;color:#444}button.zoom{margin-left:.5em;font-size:11px}"
    ".dygraph{margin-top:.4em}.detail{border:1px solid #bbb;padding:.3em;margin:.3em 0}"
    "input.filter{margin:.3em 0;width:24em}"
    "pre.excerpt{background:#f6f6f6;padding:6px;font-size:11px;white-space:pre;overflow:auto;max-height:22em}"
    ".events{font-size:12px;columns:2}"
    ":target{outline:3px solid #ff7f0e}"
    "@media print{input.filter,button.zoom,.dygraph,.detail{display:none!important}"
    "pre.excerpt{max-height:none;white-space:pre-wrap}body{max-width:none}}";

}  // namespace

std::string page_open(const std::string& title, const std::string& extra_css) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
         "<meta name=\"viewport\" content=\"width=device-width\"><link rel=\"icon\" href=\"data:,\">"
         "<title>" + escape(title) + "</title>\n<style>" + kStyle + extra_css + "</style></head><body>\n";
}

std::string page_close() {
  std::string s;
  const std::string& dygraphs = embedded_dygraphs();
  if (!dygraphs.empty()) s += "<script>" + dygraphs + "</script>\n";
  s += "<script>" + std::string(assets::kPageScript) + "</script>\n</body></html>\n";
  return s;
}

Cell Cell::text(const std::string& t) { return {escape(t), std::nullopt}; }

Cell Cell::number(double v, int decimals) {
  if (!std::isfinite(v)) return {escape(format_fixed(v, 0)), std::nullopt};
  return {format_fixed(v, decimals), v};
}

std::string render(const Table& t) {
  std::string s;
  if (t.filter) {
    // Hidden until the script runs: without script it would do nothing.
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<input class=\"filter\" id=\"{}-filter\" type=\"search\" placeholder=\"filter rows\" "
                     "aria-label=\"filter the rows of {}\" hidden>\n"),
                     escape(t.id), escape(t.caption.empty() ? t.id : t.caption));
  }
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<table class=\"sortable\" id=\"{}\">"), escape(t.id));
  if (!t.caption.empty()) s += "<caption>" + escape(t.caption) + "</caption>";
  s += "<thead><tr>";
  for (const Column& c : t.columns)
    fmt::format_to(std::back_inserter(s), FMT_COMPILE("<th data-type=\"{}\"{}>{}</th>"), c.numeric ? "number" : "text", c.numeric ? " class=\"n\"" : "",
                     escape(c.label));
  s += "</tr></thead><tbody>\n";
  std::vector<const Row*> order;
  for (const Row& r : t.rows) order.push_back(&r);
  std::stable_sort(order.begin(), order.end(), [](const Row* a, const Row* b) { return a->failing && !b->failing; });
  for (const Row* r : order) {
    s += "<tr";
    if (!r->id.empty()) s += " id=\"" + escape(r->id) + "\"";
    if (r->failing) s += " class=\"failing\"";
    if (!r->detail.empty()) s += " data-detail=\"" + escape(r->detail) + "\"";
    if (!r->why.empty()) s += " title=\"" + escape(r->why) + "\"";
    s += ">";
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      const Cell c = i < r->cells.size() ? r->cells[i] : Cell{};
      std::string sort_key;
      if (c.sort) sort_key = fmt::format("{}", *c.sort);
      else if (!t.columns[i].numeric && !c.html.empty()) sort_key = c.html;
      fmt::format_to(std::back_inserter(s), FMT_COMPILE("<td{}{}>"), t.columns[i].numeric ? " class=\"n\"" : "",
                       sort_key.empty() ? std::string() : " data-sort=\"" + escape(sort_key) + "\"");
      if (i == 0 && r->failing) s += "<span class=\"sign\" title=\"" + escape(r->why) + "\">&#9888; FAIL</span> ";
      s += c.html;
      if (i == 0 && !r->detail.empty()) s += " <a href=\"#" + escape(r->detail) + "\">histogram</a>";
      s += "</td>";
    }
    s += "</tr>\n";
  }
  s += "</tbody></table>\n";
  fmt::format_to(std::back_inserter(s), FMT_COMPILE("<div class=\"detail\" id=\"{}-detail\" hidden></div>\n"), escape(t.id));
  return s;
}

std::string prefix_ids(const std::string& body, const std::string& prefix) {
  static constexpr const char* kRefs[] = {" id=\"", "href=\"#", "data-detail=\"", "data-plot=\"", "url(#"};
  const std::string p = escape(prefix);
  std::string out;
  out.reserve(body.size() + body.size() / 20);
  std::size_t at = 0;
  while (at < body.size()) {
    std::size_t next = std::string::npos, len = 0;
    for (const char* r : kRefs) {
      const std::size_t f = body.find(r, at);
      if (f < next) next = f, len = std::char_traits<char>::length(r);
    }
    if (next == std::string::npos) {
      out.append(body, at, std::string::npos);
      break;
    }
    out.append(body, at, next + len - at);
    out += p;
    at = next + len;
  }
  return out;
}

std::string render(const ZoomData& d) {
  // The text of the object {labels, rows, xlabel, ylabel} as nlohmann::json's dump() writes
  // it (its members in key order), each number written by dump's own serializer as it is
  // read, without a JSON value per row.
  std::string text = "{\"labels\":" + nlohmann::json(d.labels).dump() + ",\"rows\":[";
  {
    nlohmann::detail::serializer<nlohmann::json> numbers(nlohmann::detail::output_adapter<char, std::string>(text), ' ');
    for (std::size_t r = 0; r < d.rows.size(); ++r) {
      text += r == 0 ? "[" : ",[";
      for (std::size_t i = 0; i < d.rows[r].size(); ++i) {
        if (i > 0) text += ',';
        const double v = d.rows[r][i];
        if (std::isfinite(v)) {
          numbers.dump(nlohmann::json(v), false, false, 0);
        } else {
          text += "null";
        }
      }
      text += ']';
    }
  }
  text += "],\"xlabel\":" + nlohmann::json(d.x_label).dump() + ",\"ylabel\":" + nlohmann::json(d.y_label).dump() + "}";
  // "</" cannot end the script element: JSON allows "<\/".
  for (std::size_t at = text.find("</"); at != std::string::npos; at = text.find("</", at + 3)) text.replace(at, 2, "<\\/");
  return fmt::format("<script type=\"application/json\" class=\"zoom-data\" data-plot=\"{}\">{}</script>\n",
                     escape(d.plot_id), text);
}

std::string render_signal_plots(const std::string& id_prefix, const std::string& title_prefix,
                                const std::vector<SignalSeries>& signals, const std::vector<Marker>& markers,
                                const Axis& x) {
  std::vector<std::vector<const SignalSeries*>> groups;
  std::map<std::string, std::size_t> by_unit;
  for (const SignalSeries& t : signals) {
    if (t.step) {
      groups.push_back({&t});
      continue;
    }
    const auto [it, fresh] = by_unit.emplace(t.unit, groups.size());
    if (fresh) groups.emplace_back();
    groups[it->second].push_back(&t);
  }
  std::string o;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    LinePlot p;
    p.id = fmt::format("{}-{}", id_prefix, g);
    std::string names;
    for (const SignalSeries* t : groups[g]) names += (names.empty() ? "" : ", ") + t->name;
    p.title = title_prefix + names;
    p.x = x;
    const SignalSeries& first = *groups[g].front();
    p.y = {groups[g].size() == 1 ? first.signal : first.unit.empty() ? "value" : "signal", first.unit};
    p.height = first.step ? 180 : 240;
    ZoomData z{p.id, {"time [s]"}, {}, x.text(), p.y.text()};
    for (const SignalSeries* t : groups[g]) {
      p.series.push_back({t->name, "", t->points, t->step, t->name});
      z.labels.push_back(t->name);
    }
    // Zoom rows: every time of any series, the others' values empty there.
    for (std::size_t k = 0; k < groups[g].size(); ++k)
      for (const auto& [t, v] : groups[g][k]->points) {
        std::vector<double> row(groups[g].size() + 1, std::nan(""));
        row[0] = t;
        row[k + 1] = v;
        z.rows.push_back(std::move(row));
      }
    std::stable_sort(z.rows.begin(), z.rows.end(), [](const auto& a, const auto& b) { return a[0] < b[0]; });
    p.markers = markers;
    o += render(p) + render(z);
  }
  return o;
}

}  // namespace hil::analyzer::html
