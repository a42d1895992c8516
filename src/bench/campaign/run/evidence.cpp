#include "bench/campaign/run/evidence.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "analyzer/html_plot.hpp"
#include "can/signal_codec.hpp"

namespace hil::bench::run {

std::vector<SignalTrace> decode_signals(const Catalogue& catalogue, const std::vector<Scenario::PlotSignal>& signals,
                                        const std::vector<can::TimedFrame>& frames) {
  std::vector<SignalTrace> out;
  struct Source {
    const can::Message* message;
    const can::Signal* signal;
  };
  std::vector<Source> sources;
  for (const Scenario::PlotSignal& ps : signals) {
    const can::Message* m = catalogue.db().find(std::string_view(ps.message));
    const can::Signal* sig = m ? m->find_signal(ps.signal) : nullptr;
    if (!sig) continue;  // check_plot_signals refused the campaign before the run
    SignalTrace t;
    t.message = ps.message;
    t.signal = ps.signal;
    t.unit = sig->unit;
    t.step = sig->value_type == can::SignalValueType::integer && sig->factor == 1.0 && sig->length <= 8;
    out.push_back(std::move(t));
    sources.push_back({m, sig});
  }
  double last_t = 0;
  for (const can::TimedFrame& tf : frames) {
    if (!tf.frame.is_data()) continue;
    last_t = std::max(last_t, static_cast<double>(tf.time_ns) / 1e9);
    for (std::size_t i = 0; i < sources.size(); ++i) {
      const can::Message& m = *sources[i].message;
      if (tf.frame.id != m.id || tf.frame.extended != m.extended) continue;
      double v = 0;
      try {
        v = can::decode_signal(*sources[i].signal, tf.frame.payload()).physical;
      } catch (const std::invalid_argument&) {
        continue;  // a frame too short for the signal
      }
      auto& pts = out[i].points;
      const double t = static_cast<double>(tf.time_ns) / 1e9;
      // Held values: keep the first of a run of equal values and the last before a change.
      if (pts.size() >= 2 && pts[pts.size() - 1].second == v && pts[pts.size() - 2].second == v) {
        pts.back().first = t;
      } else {
        pts.emplace_back(t, v);
      }
    }
  }
  // A held value (a task) holds to the end of the trace; a measured one ends with its
  // sender's last frame (a crashed node draws no line after it).
  for (SignalTrace& t : out) {
    auto& pts = t.points;
    if (!t.step || pts.empty() || pts.back().first >= last_t) continue;
    if (pts.size() >= 2 && pts[pts.size() - 2].second == pts.back().second) pts.back().first = last_t;
    else pts.emplace_back(last_t, pts.back().second);
  }
  return out;
}

namespace {

std::string describe(const Catalogue& catalogue, const can::TimedFrame& tf) {
  const can::Frame& f = tf.frame;
  std::string line = fmt::format("{:11.6f} s  ", static_cast<double>(tf.time_ns) / 1e9);
  if (f.kind == can::FrameKind::error) return line + "error frame";
  line += f.extended ? fmt::format("0x{:08X}", f.id) : fmt::format("0x{:03X}", f.id);
  Decoded d;
  if (!catalogue.decode(f, d)) {
    line += f.kind == can::FrameKind::remote ? "  remote" : "  (not in the catalogue)";
    for (const std::uint8_t b : f.payload()) line += fmt::format(" {:02X}", b);
    return line;
  }
  line += "  " + d.message->name + " ";
  for (const can::DecodedSignal& s : d.signals()) {
    line += fmt::format(" {}={}", s.signal->name, analyzer::html::format_number(s.value.physical, 6));
    if (const auto it = s.signal->value_descriptions.find(s.value.raw); it != s.signal->value_descriptions.end())
      line += " (" + it->second + ")";
    else if (!s.signal->unit.empty())
      line += " " + s.signal->unit;
  }
  return line;
}

}  // namespace

std::vector<std::string> trace_excerpt(const Catalogue& catalogue, const std::vector<can::TimedFrame>& frames,
                                       TimeNs at_ns, TimeNs half_ns, std::size_t max_lines) {
  const auto first = std::lower_bound(frames.begin(), frames.end(), at_ns - half_ns,
                                      [](const can::TimedFrame& tf, TimeNs t) { return tf.time_ns < t; });
  const auto last = std::upper_bound(first, frames.end(), at_ns + half_ns,
                                     [](TimeNs t, const can::TimedFrame& tf) { return t < tf.time_ns; });
  auto a = first, b = last;
  std::size_t dropped = 0;
  if (static_cast<std::size_t>(b - a) > max_lines) {
    // The nearest to the moment: a window of max_lines frames around it.
    const auto centre = std::lower_bound(a, b, at_ns, [](const can::TimedFrame& tf, TimeNs t) { return tf.time_ns < t; });
    const auto half = static_cast<std::ptrdiff_t>(max_lines / 2);
    a = centre - std::min(half, centre - first);
    b = std::min(last, a + static_cast<std::ptrdiff_t>(max_lines));
    dropped = static_cast<std::size_t>((last - first) - (b - a));
  }
  std::vector<std::string> out;
  for (auto it = a; it != b; ++it) out.push_back(describe(catalogue, *it));
  if (dropped) out.push_back(fmt::format("({} more frames within +-{} s not shown)", dropped, static_cast<double>(half_ns) / 1e9));
  return out;
}

std::vector<std::pair<double, double>> period_series(const can::Message& message,
                                                     const std::vector<can::TimedFrame>& frames, TimeNs bucket_ns) {
  std::vector<std::pair<double, double>> out;
  using Point = std::pair<double, double>;
  Point lo, hi;  // the shortest and the longest period of the bucket
  bool open = false;
  std::int64_t bucket = 0;
  const auto flush = [&] {
    if (!open) return;
    if (lo.first == hi.first) {
      out.push_back(lo);
    } else {
      out.push_back(lo.first < hi.first ? lo : hi);
      out.push_back(lo.first < hi.first ? hi : lo);
    }
  };
  TimeNs last = -1;
  for (const can::TimedFrame& tf : frames) {
    if (!tf.frame.is_data() || tf.frame.id != message.id || tf.frame.extended != message.extended) continue;
    if (last >= 0 && tf.time_ns >= last) {
      const Point p{static_cast<double>(tf.time_ns) / 1e9, static_cast<double>(tf.time_ns - last) / 1e6};
      const std::int64_t b = tf.time_ns / bucket_ns;
      if (!open || b != bucket) {
        flush();
        bucket = b;
        lo = hi = p;
        open = true;
      } else {
        if (p.second < lo.second) lo = p;
        if (p.second > hi.second) hi = p;
      }
    }
    last = tf.time_ns;
  }
  flush();
  return out;
}

double evidence_moment(const Scenario& sc, const ScenarioResult& s, const CriterionResult& c) {
  if (!c.messages.empty()) {
    const MessageFigures* worst = nullptr;
    double worst_ratio = 0;
    for (const MessageFigures& m : s.messages) {
      if (std::find(c.messages.begin(), c.messages.end(), m.name) == c.messages.end()) continue;
      if (m.cycle_ms <= 0 || m.count < 2) continue;
      const double ratio = m.period_max_ms / m.cycle_ms;
      if (ratio > worst_ratio) worst_ratio = ratio, worst = &m;
    }
    if (worst) return worst->longest_gap_at_s;
  }
  TimeNs first = -1;
  for (const Fault& f : sc.faults)
    if (first < 0 || f.at_ns < first) first = f.at_ns;
  if (first >= 0) return static_cast<double>(first) / 1e9;
  return s.sim_s;
}

}  // namespace hil::bench::run
