#include "analyzer/signals.hpp"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "can/signal_codec.hpp"
#include "yaml_input/reader.hpp"

namespace hil::analyzer {

std::optional<SignalName> parse_signal_name(std::string_view text) {
  const auto dot = text.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 == text.size() ||
      text.find('.', dot + 1) != std::string_view::npos)
    return std::nullopt;
  return SignalName{std::string(text.substr(0, dot)), std::string(text.substr(dot + 1))};
}

std::string signal_name_problem(const can::Database& db, const SignalName& name) {
  const can::Message* m = db.find(std::string_view(name.message));
  if (!m) {
    std::vector<std::string> names;
    for (const can::Message& msg : db.messages) names.push_back(msg.name);
    return fmt::format("unknown message '{}'{}", name.message, yaml_input::did_you_mean(name.message, names));
  }
  if (m->find_signal(name.signal)) return {};
  std::vector<std::string> names;
  for (const can::Signal& s : m->signals) names.push_back(s.name);
  return fmt::format("message {} has no signal '{}'{}", name.message, name.signal,
                     yaml_input::did_you_mean(name.signal, names));
}

std::vector<SignalName> default_plot_signals() {
  std::vector<SignalName> out;
  for (const char* text : kDefaultPlotSignals) out.push_back(*parse_signal_name(text));
  return out;
}

std::vector<SignalName> default_plot_signals(const can::Database& db) {
  std::vector<SignalName> out;
  for (const SignalName& n : default_plot_signals())
    if (signal_name_problem(db, n).empty()) out.push_back(n);
  return out;
}

SignalRecorder::SignalRecorder(const can::Database& db, const std::vector<SignalName>& names, std::size_t max_buckets)
    : names_(names), max_buckets_(std::max<std::size_t>(2, max_buckets)) {
  for (const SignalName& n : names_) {
    const can::Message* m = db.find(std::string_view(n.message));
    const can::Signal* s = m ? m->find_signal(n.signal) : nullptr;
    if (!s) throw std::invalid_argument("SignalRecorder: " + signal_name_problem(db, n));
    Track t;
    t.signal = s;
    t.unit = s->unit;
    t.step = s->value_type == can::SignalValueType::integer && s->factor == 1.0 && s->length <= 8;
    by_key_[m->extended ? (m->id | 0x80000000U) : m->id].push_back(tracks_.size());
    tracks_.push_back(std::move(t));
  }
}

void SignalRecorder::join(Bucket& into, const Bucket& later) {
  // Ties keep the earlier point: the same as one bucket that saw both in order.
  if (later.lo.v < into.lo.v) into.lo = later.lo;
  if (later.hi.v > into.hi.v) into.hi = later.hi;
  into.last = later.last;
}

void SignalRecorder::widen() {
  width_ns_ *= 2;
  for (Track& t : tracks_) {
    std::vector<Bucket> joined;
    joined.reserve(t.buckets.size() / 2 + 1);
    for (Bucket b : t.buckets) {
      b.index = b.index >= 0 ? b.index / 2 : -((-b.index + 1) / 2);  // floor(index / 2)
      if (!joined.empty() && joined.back().index == b.index) join(joined.back(), b);
      else joined.push_back(b);
    }
    t.buckets = std::move(joined);
  }
}

void SignalRecorder::put(Track& track, Point p) {
  const std::int64_t index = p.t >= 0 ? p.t / width_ns_ : -((-p.t + width_ns_ - 1) / width_ns_);
  if (!track.buckets.empty() && track.buckets.back().index >= index) {
    // Same bucket (or a record out of time order: joined to the last bucket).
    Bucket& b = track.buckets.back();
    if (p.v < b.lo.v) b.lo = p;
    if (p.v > b.hi.v) b.hi = p;
    b.last = p;
    return;
  }
  track.buckets.push_back({index, p, p, p, p});
  while (track.buckets.size() > max_buckets_) widen();
}

void SignalRecorder::add(const Record& record) {
  const can::Frame& f = record.frame.frame;
  if (!f.is_data()) return;
  const auto it = by_key_.find(f.extended ? (f.id | 0x80000000U) : f.id);
  if (it == by_key_.end()) return;
  for (const std::size_t k : it->second) {
    Track& t = tracks_[k];
    double v = 0;
    try {
      v = can::decode_signal(*t.signal, f.payload()).physical;
    } catch (const std::invalid_argument&) {
      continue;  // a frame too short for the signal
    }
    put(t, {record.frame.time_ns, v});
  }
}

void SignalRecorder::merge(const SignalRecorder& next) {
  if (next.tracks_.size() != tracks_.size()) throw std::invalid_argument("SignalRecorder::merge: other signals");
  SignalRecorder other = next;  // brought to this one's width (or this one to its)
  while (other.width_ns_ < width_ns_) other.widen();
  while (width_ns_ < other.width_ns_) widen();
  for (std::size_t k = 0; k < tracks_.size(); ++k) {
    std::vector<Bucket>& mine = tracks_[k].buckets;
    for (const Bucket& b : other.tracks_[k].buckets) {
      if (!mine.empty() && mine.back().index >= b.index) join(mine.back(), b);
      else mine.push_back(b);
    }
  }
  bool over = true;
  while (over) {
    over = false;
    for (const Track& t : tracks_) over = over || t.buckets.size() > max_buckets_;
    if (over) widen();
  }
}

std::vector<html::SignalSeries> SignalRecorder::series(TimeNs origin_ns) const {
  std::vector<html::SignalSeries> out;
  for (std::size_t k = 0; k < tracks_.size(); ++k) {
    const Track& t = tracks_[k];
    html::SignalSeries s{names_[k].text(), names_[k].signal, t.unit, t.step, {}};
    const auto at = [&](const Point& p) { return static_cast<double>(p.t - origin_ns) / 1e9; };
    for (const Bucket& b : t.buckets) {
      // first, the extremes in time order, last; each point once.
      std::vector<Point> pts{b.first, b.lo, b.hi, b.last};
      std::stable_sort(pts.begin(), pts.end(), [](const Point& a, const Point& c) { return a.t < c.t; });
      for (std::size_t i = 0; i < pts.size(); ++i) {
        if (i > 0 && pts[i].t == pts[i - 1].t && pts[i].v == pts[i - 1].v) continue;
        s.points.emplace_back(at(pts[i]), pts[i].v);
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace hil::analyzer
