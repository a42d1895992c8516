// Above 800 lines: the engine's per-frame accumulation (add), the exact merge of parallel
// chunks (merge) and the final figures (finish) work on the same private state (IdState,
// NodeState, WindowAcc, LoadSummary), defined here so that it stays out of metrics.hpp.
#include "analyzer/metrics.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "analyzer/inputs.hpp"
#include "analyzer/rta.hpp"

namespace hil::analyzer {
namespace {

constexpr TimeNs kMaxWindowNs = 4'000'000'000;  // busy ns of a window fits in 32 bits
constexpr std::uint32_t kWireErrorClasses = CAN_ERR_PROT | CAN_ERR_ACK | CAN_ERR_BUSERROR;
// Error signal on the wire: flag, delimiter, intermission; worst case adds superposition.
constexpr int kErrorSignalBits = can::kErrorFlagBits + can::kErrorDelimiterBits + can::kIntermissionBits;
constexpr int kErrorSignalBitsWorst = kErrorSignalBits + can::kMaxErrorSuperpositionBits;

TimeNs floor_div(TimeNs a, TimeNs b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// floor(load x 2^64) for 0 <= load < 2^20, exactly as a conversion of
// std::ldexp(load, 64) to 128 bits gives it, in two 32-bit halves of double arithmetic
// (every step exact) instead of a library call per window.
UInt128 fixed_point_64(float load) {
  const double high = static_cast<double>(load) * 4294967296.0;  // x 2^32, < 2^52
  const auto whole = static_cast<std::uint64_t>(high);
  const auto low = static_cast<std::uint64_t>((high - static_cast<double>(whole)) * 4294967296.0);
  return (static_cast<UInt128>(whole) << 32) + low;
}

LatencyStats stats_of(const DurationHistogram& h, LatencyStats::Method method) {
  LatencyStats s;
  if (h.count() == 0) return s;
  s.method = method;
  s.samples = h.count();
  s.min_ns = h.min();
  s.max_ns = h.max();
  s.mean_ns = h.mean();
  s.p50_ns = h.quantile(0.50);
  s.p90_ns = h.quantile(0.90);
  s.p99_ns = h.quantile(0.99);
  return s;
}

}  // namespace

const char* to_string(LatencyStats::Method method) {
  switch (method) {
    case LatencyStats::Method::none: return "none";
    case LatencyStats::Method::exact: return "exact";
    case LatencyStats::Method::estimated: return "estimated";
  }
  return "none";
}

const char* error_class_name(int bit) {
  static constexpr const char* kNames[kErrorClassBits] = {
      "tx-timeout", "lostarb", "crtl", "prot", "trx", "ack", "busoff", "buserror", "restarted", "cnt"};
  return bit >= 0 && bit < kErrorClassBits ? kNames[bit] : "unknown";
}

const IdMetrics* Metrics::find(std::uint32_t id, bool extended) const {
  for (const IdMetrics& m : ids)
    if (m.id == id && m.extended == extended) return &m;
  return nullptr;
}

struct MetricsEngine::IdState {
  IdMetrics m;
  // Period sums shifted by the first period (no division per frame, and the squares stay
  // small: deviations from the first period, not absolute periods).
  TimeNs shift = 0;
  Int128 sum_d = 0;            // exact, so that merged chunks give the sums of one pass
  UInt128 sum_d2 = 0;
  bool sum_overflow = false;   // sum_d2 beyond 128 bits (periods of centuries): the doubles count
  double sum_d_f = 0, sum_d2_f = 0;
  TimeNs cycle = 0;              // 0: unknown
  TimeNs offset_min = 0, offset_max = 0;
  // The schedule index k of the last instance and k x cycle, for the cycle `sched_cycle`
  // (0: none yet): the next k is this one or the one after unless instances were missed,
  // so that most frames need no division.
  TimeNs sched_k = 0, sched_base = 0, sched_cycle = 0;
  TimeNs prev_busy_end = kNoTime;
  std::uint64_t last_payload = 0;  // the last frame's bytes, shape and exact length
  std::uint32_t last_shape = 0;
  int last_bits = 0;
  // What each header (DLC + 16 x RTR) gives the exact length, set by its first frame.
  std::array<can::ExactHeader, 32> headers{};
  std::unique_ptr<DurationHistogram> latency_exact, response_exact, latency_estimated,
      response_estimated;
  std::unique_ptr<DurationHistogram> periods;  // allocated with the second frame
};

struct MetricsEngine::NodeHistory {
  static constexpr std::size_t kSize = 32;
  std::array<TimeNs, kSize> sof{};
  std::array<std::uint32_t, kSize> id{};
  std::uint64_t count = 0;
};

struct MetricsEngine::NodeState {
  NodeErrors e;
  TimeNs bus_off_start = 0;
};

// The statistics of the windows closed so far, summarised on the fly: memory does not
// depend on how many windows the trace spans. Quantiles come from a histogram of loads
// with 2^16 bins per unit load, each bin remembering the largest load it holds, so a
// quantile is the exact value whenever its bin holds one distinct load (and otherwise an
// upper bound within 1/65536 of it). Idle windows are added in bulk.
struct MetricsEngine::LoadSummary {
  static constexpr int kBins = 1 << 16;
  std::int64_t next = 0;            // windows [0, next) are summarised
  std::int64_t first = 0;           // the first window this summary may count (a chunk's first)
  std::uint64_t counted = 0;
  // Sum of the loads: exact in fixed point (2^-64) for loads below 2^20, which every load
  // of a real trace is (a nonzero float load is at least 2^-32: 1 ns of a 4 s window),
  // so that merged chunks give the very sum of one pass; larger loads in a double.
  UInt128 sum_fixed = 0;
  double sum_large = 0;
  float peak = 0;
  std::int64_t peak_index = -1;
  // Count and largest load of each bin side by side: one cache line per window counted.
  struct Bin {
    std::uint64_t count = 0;
    float max = 0;
  };
  std::vector<Bin> bins = std::vector<Bin>(kBins + 1);
  // The bins that hold a window: [bin_lo, bin_hi], empty while bin_lo > bin_hi. The merge
  // of chunks and the quantiles walk only those (a trace's loads span a few of the 2^16).
  std::size_t bin_lo = kBins + 1, bin_hi = 0;
  // The best-covered window left out (covered less than half): the statistics of a trace
  // shorter than half a window are those of the window covering most of it.
  TimeNs best_cover = -1;
  float best_load = 0;
  std::int64_t best_index = 0;
  // The plot series: the max load of each group of `group` windows, at most `cap` points.
  std::size_t cap = 8192;
  std::int64_t group = 1;
  std::vector<float> points;

  // index / group, by a shift for the windows' indices (>= 0; group is a power of two).
  std::int64_t point_of(std::int64_t index) const {
    return index >= 0 ? index >> std::countr_zero(static_cast<std::uint64_t>(group)) : index / group;
  }

  void plot(std::int64_t index, float load) {
    while (point_of(index) >= static_cast<std::int64_t>(cap)) {  // halve the resolution
      const std::size_t n = (points.size() + 1) / 2;
      for (std::size_t i = 0; i < n; ++i)
        points[i] = std::max(points[2 * i], 2 * i + 1 < points.size() ? points[2 * i + 1] : 0.0F);
      points.resize(n);
      group *= 2;
    }
    const auto k = static_cast<std::size_t>(point_of(index));
    if (k >= points.size()) points.resize(k + 1, 0.0F);
    points[k] = std::max(points[k], load);
  }

  void count(float load, std::uint64_t n, std::int64_t index) {
    const auto bin = static_cast<std::size_t>(std::clamp(static_cast<double>(load) * kBins, 0.0, double{kBins}));
    bins[bin].count += n;
    bins[bin].max = std::max(bins[bin].max, load);
    bin_lo = std::min(bin_lo, bin);
    bin_hi = std::max(bin_hi, bin);
    if (counted == 0 || load > peak) {
      peak = load;
      peak_index = index;
    }
    counted += n;
    if (load < 1048576.0F) {
      sum_fixed += fixed_point_64(load) * n;
    } else {
      sum_large += static_cast<double>(load) * static_cast<double>(n);
    }
  }

  double sum() const { return std::ldexp(static_cast<double>(sum_fixed), -64) + sum_large; }

  // The plot points at group `g` (>= group, a power of two).
  std::vector<float> points_at(std::int64_t g) const {
    std::vector<float> p = points;
    for (std::int64_t k = group; k < g; k *= 2) {
      const std::size_t n = (p.size() + 1) / 2;
      for (std::size_t i = 0; i < n; ++i) p[i] = std::max(p[2 * i], 2 * i + 1 < p.size() ? p[2 * i + 1] : 0.0F);
      p.resize(n);
    }
    return p;
  }

  // Appends `b`, the summary of windows [b.first, b.next), all after this one's.
  void absorb(const LoadSummary& b) {
    idle_until(b.first);
    for (std::size_t i = b.bin_lo; i <= b.bin_hi; ++i) {
      bins[i].count += b.bins[i].count;
      bins[i].max = std::max(bins[i].max, b.bins[i].max);
    }
    bin_lo = std::min(bin_lo, b.bin_lo);
    bin_hi = std::max(bin_hi, b.bin_hi);
    if (b.counted > 0 && (counted == 0 || b.peak > peak)) {
      peak = b.peak;
      peak_index = b.peak_index;
    }
    counted += b.counted;
    sum_fixed += b.sum_fixed;
    sum_large += b.sum_large;
    if (b.best_cover > best_cover) {
      best_cover = b.best_cover;
      best_load = b.best_load;
      best_index = b.best_index;
    }
    const std::int64_t g = std::max(group, b.group);
    std::vector<float> mine = points_at(g);
    const std::vector<float> theirs = b.points_at(g);
    if (mine.size() < theirs.size()) mine.resize(theirs.size(), 0.0F);
    for (std::size_t i = 0; i < theirs.size(); ++i) mine[i] = std::max(mine[i], theirs[i]);
    points = std::move(mine);
    group = g;
    next = std::max(next, b.next);
  }

  // Windows [next, index) were idle and are wholly inside the trace.
  void idle_until(std::int64_t index) {
    if (index <= next) return;
    count(0.0F, static_cast<std::uint64_t>(index - next), next);
    next = index;
  }

  // Window `index` (>= next) with `busy` ns of frames, `covered` ns inside the trace.
  void add(std::int64_t index, TimeNs busy, TimeNs covered, TimeNs size) {
    idle_until(index);
    const float load = covered > 0 ? static_cast<float>(static_cast<double>(busy) / static_cast<double>(covered)) : 0.0F;
    plot(index, load);
    if (2 * covered >= size) {
      count(load, 1, index);
    } else if (covered > best_cover) {
      best_cover = covered;
      best_load = load;
      best_index = index;
    }
    next = index + 1;
  }

  double quantile(double p) const {
    if (counted == 0) return 0;
    auto rank = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(counted)));
    rank = std::clamp<std::uint64_t>(rank, 1, counted);
    std::uint64_t seen = 0;
    for (std::size_t b = bin_lo; b <= bin_hi; ++b) {
      seen += bins[b].count;
      if (seen >= rank) return bins[b].max;
    }
    return peak;
  }
};

struct MetricsEngine::WindowAcc {
  static constexpr std::size_t kRecent = 64;  // closed windows a late record may still reach
  TimeNs size = 0;
  TimeNs origin = 0;
  std::int64_t current = 0;
  TimeNs current_busy = 0;
  TimeNs current_start = 0, current_end = 0;  // of window `current`, for the fast path
  // Closed windows not yet summarised (index, busy ns), sparse, in index order.
  std::deque<std::pair<std::int64_t, TimeNs>> recent;
  LoadSummary summary;
  std::uint64_t late_records = 0;             // busy time for windows already summarised
  bool has_current = true;                    // false: a chunk's engine before its first window
  // A chunk's engine (MetricsEngine::begin_continuation): segments of windows up to
  // `prelude_last` (which the previous chunk may share) are kept in order, with the number
  // of later windows entered before each, and replayed by merge().
  struct Held {
    std::int64_t index;
    TimeNs busy;
    std::uint64_t entered;
  };
  std::vector<Held> prelude;
  std::int64_t prelude_last = 0;
  std::uint64_t entered = 0;                  // windows entered after the prelude ones

  // Covered part of window `index` in a trace from start to end.
  TimeNs covered(std::int64_t index, TimeNs start, TimeNs end) const {
    const TimeNs ws = origin + index * size;
    return std::min(ws + size, end) - std::max(ws, start);
  }
  void summarise_oldest(TimeNs start, TimeNs end) {
    const auto& [index, busy] = recent.front();
    summary.add(index, busy, covered(index, start, end), size);
    recent.pop_front();
  }
  void add(std::int64_t index, TimeNs busy, TimeNs start, TimeNs end) {
    if (index == current) {
      current_busy += busy;
    } else if (index > current) {
      ++entered;
      recent.emplace_back(current, current_busy);
      current = index;
      current_busy = busy;
      current_start = origin + index * size;
      current_end = current_start + size;
    } else if (index >= summary.next) {  // a late record: its window is closed but still open to it
      const auto it = std::lower_bound(recent.begin(), recent.end(), std::make_pair(index, TimeNs{0}),
                                       [](const auto& a, const auto& b) { return a.first < b.first; });
      if (it != recent.end() && it->first == index) {
        it->second += busy;
      } else {
        ++entered;
        recent.insert(it, {index, busy});
      }
    } else {
      ++late_records;
    }
    while (recent.size() > kRecent) summarise_oldest(start, end);
  }
};

[[gnu::always_inline]] inline TimeNs MetricsEngine::duration_ns(std::int64_t bits) const {
  if (bit_ns_ > 0) return bits * bit_ns_;  // the usual bitrates divide 1 s exactly
  return (bits * 1'000'000'000LL + config_.bitrate_bps / 2) / config_.bitrate_bps;
}

[[gnu::always_inline]] inline TimeNs MetricsEngine::duration_ns(const can::PhaseBits& bits) const {
  if (bits.data == 0) return duration_ns(bits.nominal);
  const TimeNs data = data_bit_ns_ > 0
                          ? bits.data * data_bit_ns_
                          : (bits.data * 1'000'000'000LL + config_.data_bitrate_bps / 2) / config_.data_bitrate_bps;
  return duration_ns(bits.nominal) + data;
}

MetricsEngine::MetricsEngine(MetricsConfig config) : config_(std::move(config)) {
  if (config_.bitrate_bps <= 0) throw std::invalid_argument("bitrate must be positive");
  if (1'000'000'000LL % config_.bitrate_bps == 0) bit_ns_ = 1'000'000'000LL / config_.bitrate_bps;
  if (config_.data_bitrate_bps < 0) throw std::invalid_argument("data bitrate must be positive");
  if (config_.data_bitrate_bps == 0) config_.data_bitrate_bps = config_.bitrate_bps;
  if (1'000'000'000LL % config_.data_bitrate_bps == 0) data_bit_ns_ = 1'000'000'000LL / config_.data_bitrate_bps;
  for (TimeNs w : config_.windows_ns)
    if (w <= 0 || w > kMaxWindowNs)
      throw std::invalid_argument(fmt::format("window of {} ns outside (0, 4 s]", w));
  tolerance_ns_ = config_.back_to_back_tolerance_ns >= 0 ? config_.back_to_back_tolerance_ns
                                                         : duration_ns(2);
  for (unsigned k = 0; k < 64; ++k) {
    const bool extended = (k & 32U) != 0;
    const bool brs = (k & 16U) != 0;
    const int n = can::fd_dlc_to_length(static_cast<std::uint8_t>(k & 15U));
    fixed_[k] = {can::fd_frame_bits_fixed(extended, n, brs, true, config_.fd_format),
                 can::fd_frame_bits_fixed(extended, n, brs, false, config_.fd_format)};
  }
  for (const bool extended : {false, true}) {
    for (int n = 0; n <= can::kMaxDlc; ++n) {
      fixed_[shape_of_classical(extended, n)] = {can::PhaseBits{can::frame_bits_worst_case(extended, n), 0},
                                                 can::PhaseBits{can::frame_bits_no_stuffing(extended, n), 0}};
    }
  }
  bus_.bitrate_bps = config_.bitrate_bps;
  bus_.data_bitrate_bps = config_.data_bitrate_bps;
  bus_.fd_format = config_.fd_format;
  bus_.mode = config_.mode;
  if (config_.max_series_points < 2) throw std::invalid_argument("max_series_points must be at least 2");
  // Room for every window size first: a WindowAcc (its deque) has no noexcept move, so a
  // growing vector would copy each one's 1 MiB of load bins (3 MiB per engine, and per
  // chunk with -j N).
  windows_.reserve(config_.windows_ns.size());
  for (TimeNs w : config_.windows_ns) {
    WindowAcc acc;
    acc.size = w;
    acc.summary.cap = config_.max_series_points;
    windows_.push_back(std::move(acc));
  }
}

MetricsEngine::~MetricsEngine() = default;

void MetricsEngine::set_cycle_time(std::uint32_t id, bool extended, TimeNs cycle_ns) {
  const std::int32_t index = extended ? (extended_index_.count(id) ? extended_index_[id] : 0)
                                      : (id <= can::kMaxStandardId ? standard_index_[id] : 0);
  if (index > 0) {
    ids_[static_cast<std::size_t>(index - 1)]->cycle = cycle_ns;
  } else {
    (extended ? pending_cycles_ext_ : pending_cycles_)[id] = cycle_ns;
  }
}

// Inline in add(): the lookup of every frame; an identifier's first frame calls new_id().
[[gnu::always_inline]] inline MetricsEngine::IdState& MetricsEngine::id_state(std::uint32_t id, bool extended) {
  std::int32_t* slot;
  if (!extended) {
    slot = &standard_index_[id];
  } else {
    slot = &extended_index_[id];
  }
  if (*slot == 0) [[unlikely]] new_id(slot, id, extended);
  return *ids_[static_cast<std::size_t>(*slot - 1)];
}

void MetricsEngine::new_id(std::int32_t* slot, std::uint32_t id, bool extended) {
  auto s = std::make_unique<IdState>();
  s->m.id = id;
  s->m.extended = extended;
  auto& pending = extended ? pending_cycles_ext_ : pending_cycles_;
  if (auto it = pending.find(id); it != pending.end()) s->cycle = it->second;
  ids_.push_back(std::move(s));
  *slot = static_cast<std::int32_t>(ids_.size());
}

MetricsEngine::NodeState& MetricsEngine::node_state(int node) {
  const std::size_t index = static_cast<std::size_t>(node + 1);
  if (index >= nodes_.size()) nodes_.resize(index + 1);
  if (!nodes_[index]) {
    nodes_[index] = std::make_unique<NodeState>();
    nodes_[index]->e.node = node;
  }
  return *nodes_[index];
}

void MetricsEngine::start_windows(TimeNs start) {
  for (std::size_t i = 0; i < windows_.size(); ++i) {
    WindowAcc& w = windows_[i];
    // The grid: multiples of the window from time 0, from the first frame of the trace.
    w.origin = cont_.origins.size() == windows_.size() ? cont_.origins[i] : floor_div(start, w.size) * w.size;
    w.current_start = w.origin;
    w.current_end = w.origin + w.size;
    if (cont_.on) {
      w.has_current = false;
      w.prelude_last = floor_div(cont_.first_end + duration_ns(can::kIntermissionBits) - 1 - w.origin, w.size);
    }
  }
  windows_started_ = true;
}

// Inline in add(): most frames lie inside the open window of every window size.
[[gnu::always_inline]] inline void MetricsEngine::add_busy(TimeNs start, TimeNs end) {
  if (start >= fast_start_ && end <= fast_end_) {
    fast_busy_ += end - start;
    return;
  }
  add_busy_slow(start, end);
}

void MetricsEngine::flush_fast_busy() {
  if (fast_busy_ == 0) return;
  for (WindowAcc& w : windows_) w.current_busy += fast_busy_;
  fast_busy_ = 0;
}

void MetricsEngine::add_busy_slow(TimeNs start, TimeNs end) {
  flush_fast_busy();
  if (cont_.on && cont_.first_busy_start == kNoTime) cont_.first_busy_start = start;
  if (!windows_started_) [[unlikely]] start_windows(start);
  add_busy_windows(start, end);
  // The open windows of every size, for the fast path; empty while a chunk's engine has
  // not entered its first window of some size.
  fast_start_ = std::numeric_limits<TimeNs>::min();
  fast_end_ = std::numeric_limits<TimeNs>::max();
  for (const WindowAcc& w : windows_) {
    if (!w.has_current) {
      fast_start_ = 0;
      fast_end_ = -1;
      break;
    }
    fast_start_ = std::max(fast_start_, w.current_start);
    fast_end_ = std::min(fast_end_, w.current_end);
  }
}

void MetricsEngine::add_busy_windows(TimeNs start, TimeNs end) {
  for (WindowAcc& w : windows_) {
    if (w.has_current && start >= w.current_start && end <= w.current_end) {  // inside the open window
      w.current_busy += end - start;
      continue;
    }
    TimeNs a = std::max(start, w.origin);
    while (a < end) {
      const std::int64_t index = (a - w.origin) / w.size;
      const TimeNs seg_end = std::min(end, w.origin + (index + 1) * w.size);
      add_segment(w, index, seg_end - a, std::max(bus_.end_ns, end));
      a = seg_end;
    }
  }
}

void MetricsEngine::add_segment(WindowAcc& w, std::int64_t index, TimeNs busy, TimeNs end) {
  if (cont_.on) {
    if (index <= w.prelude_last) {  // a window the chunk before may share: settled by merge()
      if (w.prelude.size() >= (std::size_t{1} << 20)) cont_.unmergeable = true;
      w.prelude.push_back({index, busy, w.entered});
      return;
    }
    if (!w.has_current) {
      w.has_current = true;
      w.current = index;
      w.current_busy = busy;
      w.current_start = w.origin + index * w.size;
      w.current_end = w.current_start + w.size;
      w.summary.next = index;
      w.summary.first = index;
      ++w.entered;
      return;
    }
    if (index < w.summary.first) cont_.unmergeable = true;  // one pass might still have taken it
  }
  // A chunk after the first covers its windows wholly on the left (the trace began before).
  w.add(index, busy, cont_.on ? kNoTime : bus_.start_ns, end);
}

void MetricsEngine::add_source(FrameSource& source) {
  sources_.push_back(source.name());
  Record r;
  if (can::CandumpReader* candump = candump_reader_of(source)) {  // no virtual call per record
    while (candump->next(r.frame)) add(r);
    return;
  }
  while (source.next(r)) add(r);
}

void MetricsEngine::add(const Record& record) {
  const can::Frame& f = record.frame.frame;
  const TimeNs end = record.frame.time_ns;
  if (any_ && end < last_time_) ++bus_.out_of_order;
  if (cont_.on) {
    if (!cont_.started) {
      cont_.started = true;
      cont_.first_end = end;
      cont_.min_end = end;
    }
    cont_.min_end = std::min(cont_.min_end, end);
  }
  if (f.is_error()) {
    add_error(record, end);
    last_time_ = std::max(last_time_, end);
    any_ = true;
    return;
  }

  // Lengths in the three modes, the wire interval [sof, end + intermission).
  const int n = static_cast<int>(f.data_length());
  IdState& s = id_state(f.id, f.extended);
  can::PhaseBits exact;
  std::size_t frame_shape;
  if (f.is_fd()) {
    // CAN FD: per phase, no reuse (the payload is up to 64 bytes; the fast path is cheap).
    // Inline for a data frame; a remote frame marked FD is refused as before (it throws).
    exact = f.is_data() ? can::fd_data_frame_bits_exact(f, config_.fd_format)
                        : can::fd_frame_bits_exact(f, config_.fd_format);
    frame_shape = (f.extended ? 32U : 0U) | (f.brs ? 16U : 0U) | (f.dlc & 15U);
    ++bus_.fd_frames;
    if (f.brs) ++bus_.brs_frames;
    s.m.fd = true;
    s.m.brs = s.m.brs || f.brs;
  } else {
    // Exact length (table-driven in src/can), reused when an identifier repeats its last
    // payload, as cyclic status messages often do; else counted from the data bytes on,
    // from what the identifier's header with this DLC gave its first frame.
    std::uint64_t payload = 0;
    std::memcpy(&payload, f.data.data(), sizeof payload);  // bytes beyond dlc are zero
    const std::uint32_t shape = static_cast<std::uint32_t>(f.dlc) | (f.is_remote() ? 0x100U : 0U);
    if (s.last_bits > 0 && payload == s.last_payload && shape == s.last_shape) {
      exact.nominal = s.last_bits;
    } else {
      if (f.dlc > can::kMaxDlcCode) [[unlikely]] {
        exact.nominal = can::frame_bits_exact(f);  // refused: it throws
      } else {
        can::ExactHeader& header = s.headers[f.dlc | (f.is_remote() ? 16U : 0U)];
        if (header.known_bits == 0) [[unlikely]] header = can::exact_header(f);
        exact.nominal = can::frame_bits_exact(header, f.data.data());
      }
      s.last_bits = exact.nominal;
      s.last_payload = payload;
      s.last_shape = shape;
    }
    frame_shape = shape_of_classical(f.extended, n);
  }
  ++shape_frames_[frame_shape];
  const int bits_exact = exact.total();
  const TimeNs tail = duration_ns(can::kIntermissionBits);
  // SOF .. end of frame: the exact length without the (nominal) intermission.
  const TimeNs frame_ns = duration_ns(can::PhaseBits{exact.nominal - can::kIntermissionBits, exact.data});
  const TimeNs sof = record.sof_ns != kNoTime ? record.sof_ns : end - frame_ns;
  const TimeNs busy_end = end + tail;

  ++bus_.frames;
  if (f.is_remote()) ++bus_.remote_frames;
  if (f.extended) ++bus_.extended_frames;
  bus_.bits_exact += static_cast<std::uint64_t>(bits_exact);
  bus_.bits_nominal += static_cast<std::uint64_t>(exact.nominal);
  bus_.bits_data += static_cast<std::uint64_t>(exact.data);
  bus_.bits_exact_canbusload += static_cast<std::uint64_t>(
      f.is_remote() && f.dlc > 0 ? can::canbusload_frame_bits(f, can::LengthMode::exact) : bits_exact);
  if (bus_.frames == 1) {
    bus_.start_ns = sof;
    bus_.end_ns = busy_end;
  } else {
    bus_.start_ns = std::min(bus_.start_ns, sof);
    bus_.end_ns = std::max(bus_.end_ns, busy_end);
  }
  // The mode's length, ending where the frame ends (exact: from SOF).
  const TimeNs busy_start =
      config_.mode == can::LengthMode::exact
          ? sof
          : busy_end - duration_ns(fixed_[frame_shape][config_.mode == can::LengthMode::worst_case ? 0 : 1]);
  add_busy(busy_start, busy_end);
  const bool run_break = busy_end_ == kNoTime || sof - busy_end_ > tolerance_ns_;
  if (run_break) run_start_ = sof;
  if (cont_.on) {
    if (cont_.first_sof == kNoTime) {
      cont_.first_sof = sof;  // whether it breaks the run of the chunk before is for merge()
    } else if (run_break) {
      cont_.prefix = false;
    }
  }

  // Per identifier: periods, schedule, latency.
  IdMetrics& m = s.m;
  if (m.count == 0) {
    m.first_ns = end;
    m.last_ns = end;
  } else {
    const TimeNs p = end - m.last_ns;
    if (p < 0) {
      ++m.out_of_order;
    } else {
      ++m.periods;
      if (m.periods == 1) s.shift = p;
      if (!s.periods) s.periods = std::make_unique<DurationHistogram>();
      s.periods->add(p);
      const TimeNs d = p - s.shift;  // both >= 0: no overflow
      const double df = static_cast<double>(d);
      s.sum_d_f += df;
      s.sum_d2_f += df * df;
      s.sum_d += d;
      const UInt128 ad = d < 0 ? static_cast<UInt128>(-static_cast<Int128>(d)) : static_cast<UInt128>(d);
      if (__builtin_add_overflow(s.sum_d2, ad * ad, &s.sum_d2)) s.sum_overflow = true;
      if (m.periods == 1 || p < m.period_min_ns) m.period_min_ns = p;
      if (m.periods == 1 || p > m.period_max_ns) {
        m.period_max_ns = p;
        m.longest_gap_at_ns = end;
      }
      if (s.cycle > 0) {
        const TimeNs t = s.cycle;
        if (2 * p >= 3 * t) {
          m.missed += static_cast<std::uint64_t>((p + t / 2) / t - 1);
        } else if (static_cast<double>(p) > static_cast<double>(t) * (1.0 + config_.late_tolerance)) {
          ++m.late;
        }
        const TimeNs since = end - m.first_ns;  // >= every earlier instance's
        // k = (since + t / 2) / t, from the k before: since + t / 2 - k x t was in [0, t)
        // for the instance before and has grown by at most this period since.
        TimeNs k;
        const TimeNs u = since + t / 2 - s.sched_base;
        if (s.sched_cycle == t && u < t) {
          k = s.sched_k;
        } else if (s.sched_cycle == t && u < 2 * t) {
          k = s.sched_k + 1;
        } else {
          k = (since + t / 2) / t;
        }
        s.sched_k = k;
        s.sched_base = k * t;
        s.sched_cycle = t;
        const TimeNs offset = since - k * t;
        s.offset_min = std::min(s.offset_min, offset);
        s.offset_max = std::max(s.offset_max, offset);
      }
    }
    m.last_ns = std::max(m.last_ns, end);
  }
  ++m.count;
  if (f.is_remote()) ++m.remote_count;
  m.dlc = f.dlc;
  m.max_data_bytes = std::max(m.max_data_bytes, n);
  m.bits_exact += static_cast<std::uint64_t>(bits_exact);

  if (record.queued_ns != kNoTime) {
    if (cont_.on) cont_.unmergeable = true;  // the node histories span chunks
    if (!s.latency_exact) {
      s.latency_exact = std::make_unique<DurationHistogram>();
      s.response_exact = std::make_unique<DurationHistogram>();
    }
    const TimeNs latency = sof - record.queued_ns;
    s.latency_exact->add(latency);
    const TimeNs response = end - record.queued_ns;
    s.response_exact->add(response);
    any_exact_ = true;
    if (record.node >= 0) {
      const auto node = static_cast<std::size_t>(record.node);
      if (history_.size() <= node) history_.resize(node + 1);
      NodeHistory& h = history_[node];
      if (!m.worst_response || response > m.worst_response->end_ns - m.worst_response->queued_ns) {
        IdMetrics::WorstInstance w;
        w.queued_ns = record.queued_ns;
        w.sof_ns = sof;
        w.end_ns = end;
        w.node = record.node;
        const std::size_t kept = static_cast<std::size_t>(std::min<std::uint64_t>(h.count, NodeHistory::kSize));
        for (std::size_t back = kept; back-- > 0;) {  // oldest first
          const std::size_t at = static_cast<std::size_t>((h.count - 1 - back) % NodeHistory::kSize);
          if (h.sof[at] >= record.queued_ns && h.sof[at] < sof) w.ahead_same_node.push_back(h.id[at]);
        }
        w.ahead_truncated = kept == NodeHistory::kSize && h.sof[h.count % NodeHistory::kSize] >= record.queued_ns;
        m.worst_response = std::move(w);
      }
      const std::size_t at = static_cast<std::size_t>(h.count % NodeHistory::kSize);
      h.sof[at] = sof;
      h.id[at] = f.extended ? (f.id | 0x80000000U) : f.id;
      ++h.count;
    }
  } else if (cont_.on && cont_.prefix) {
    // The busy run may have begun in the chunk before: merge() settles it.
    cont_.deferred.push_back({&s, sof, end, s.prev_busy_end});
    any_estimated_ = true;
  } else {
    // Estimated from the busy period before SOF (see metrics.hpp).
    TimeNs pending_from = run_start_;
    if (s.prev_busy_end != kNoTime) pending_from = std::max(pending_from, s.prev_busy_end);
    const TimeNs latency = std::max<TimeNs>(0, sof - pending_from);
    if (!s.latency_estimated) {
      s.latency_estimated = std::make_unique<DurationHistogram>();
      s.response_estimated = std::make_unique<DurationHistogram>();
    }
    s.latency_estimated->add(latency);
    s.response_estimated->add(latency + (end - sof));
    any_estimated_ = true;
  }
  busy_end_ = busy_end_ == kNoTime ? busy_end : std::max(busy_end_, busy_end);
  s.prev_busy_end = busy_end;

  // A node sending again has left bus-off.
  if (record.node >= 0 && static_cast<std::size_t>(record.node + 1) < nodes_.size() &&
      nodes_[static_cast<std::size_t>(record.node + 1)]) {
    NodeState& ns = *nodes_[static_cast<std::size_t>(record.node + 1)];
    if (ns.e.state == can::ControllerState::bus_off)
      set_node_state(ns, can::ControllerState::error_active, sof, -1, -1);
  }
  last_time_ = std::max(last_time_, end);
  any_ = true;
}

void MetricsEngine::set_node_state(NodeState& n, can::ControllerState to, TimeNs t, int tec, int rec) {
  if (n.e.state == to) return;
  if (errors_.transitions.size() < config_.max_error_events) {
    errors_.transitions.push_back({t, n.e.node, n.e.state, to, tec, rec});
  } else {
    ++errors_.transitions_dropped;
  }
  if (to == can::ControllerState::bus_off) {
    n.bus_off_start = t;
    ++n.e.bus_off_count;
  } else if (n.e.state == can::ControllerState::bus_off) {
    const TimeNs d = t - n.bus_off_start;
    if (errors_.bus_off.size() < config_.max_error_events) {
      errors_.bus_off.push_back({n.e.node, n.bus_off_start, t, false});
    } else {
      ++errors_.bus_off_dropped;
    }
    n.e.bus_off_total_ns += d;
    n.e.bus_off_max_ns = std::max(n.e.bus_off_max_ns, d);
  }
  n.e.state = to;
}

void MetricsEngine::add_error(const Record& record, TimeNs end) {
  const can::ErrorInfo info = can::ErrorInfo::from_frame(record.frame.frame);
  ++errors_.error_frames;
  ++bus_.error_frames;
  for (int b = 0; b < kErrorClassBits; ++b)
    if (info.error_class & (1U << b)) ++errors_.by_class[static_cast<std::size_t>(b)];
  if (info.error_class & CAN_ERR_PROT)
    for (int b = 0; b < 8; ++b)
      if (info.protocol_type & (1U << b)) ++errors_.protocol_types[static_cast<std::size_t>(b)];
  if (info.error_class & kWireErrorClasses) {
    ++errors_.bus_errors;
    bus_.error_bits += static_cast<std::uint64_t>(
        config_.mode == can::LengthMode::worst_case ? kErrorSignalBitsWorst : kErrorSignalBits);
  }
  if (errors_.events.size() < config_.max_error_events) {
    errors_.events.push_back({end, record.node, info.error_class});
  } else {
    ++errors_.events_dropped;
  }

  NodeState& n = node_state(record.node);
  ++n.e.error_frames;
  int tec = -1, rec = -1;
  can::ControllerState to = n.e.state;
  if (info.has_counters()) {
    tec = info.tx_error_count;
    rec = info.rx_error_count;
    n.e.last_tec = tec;
    n.e.last_rec = rec;
    n.e.max_tec = std::max(n.e.max_tec, tec);
    n.e.max_rec = std::max(n.e.max_rec, rec);
    to = can::state_for_counters(tec, rec);
  }
  if (info.error_class & CAN_ERR_CRTL) {
    const std::uint8_t c = info.controller;
    if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
      to = can::ControllerState::error_passive;
    } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
      to = can::ControllerState::error_warning;
    } else if (c & CAN_ERR_CRTL_ACTIVE) {
      to = can::ControllerState::error_active;
    }
  }
  if (info.error_class & CAN_ERR_RESTARTED) to = can::ControllerState::error_active;
  if (info.error_class & CAN_ERR_BUSOFF) to = can::ControllerState::bus_off;
  // Counters alone never take a node out of bus-off (the kernel reports recovery).
  if (n.e.state == can::ControllerState::bus_off && !(info.error_class & (CAN_ERR_RESTARTED | CAN_ERR_CRTL)))
    to = can::ControllerState::bus_off;
  set_node_state(n, to, end, tec, rec);
}

void MetricsEngine::begin_continuation(std::vector<TimeNs> window_origins) {
  if (any_) throw std::logic_error("begin_continuation after the first record");
  cont_ = Continuation{};
  cont_.on = true;
  cont_.origins = std::move(window_origins);
}

std::vector<TimeNs> MetricsEngine::window_origins() const {
  std::vector<TimeNs> out;
  if (!windows_started_) return out;
  for (const WindowAcc& w : windows_) out.push_back(w.origin);
  return out;
}

namespace {
// k of the nominal schedule for a time `since` after the first instance (as add() rounds).
TimeNs schedule_k(TimeNs since, TimeNs t) { return floor_div(since + t / 2, t); }
}  // namespace

bool MetricsEngine::merge(MetricsEngine& b) {
  flush_fast_busy();
  b.flush_fast_busy();
  fast_start_ = 0;  // the windows change: the next busy interval takes the slow path
  fast_end_ = -1;
  if (!b.cont_.on || b.cont_.unmergeable || any_exact_ || b.any_exact_) return false;
  if (config_.bitrate_bps != b.config_.bitrate_bps || config_.data_bitrate_bps != b.config_.data_bitrate_bps ||
      config_.mode != b.config_.mode || config_.windows_ns != b.config_.windows_ns)
    return false;
  if (!b.any_) return true;
  // One pass would have seen every record of `b` in order after ours.
  if (any_ && b.cont_.min_end < last_time_) return false;
  if (bus_.frames > 0 && b.bus_.frames > 0 && b.bus_.start_ns < bus_.start_ns) return false;
  for (const auto& np : nodes_)
    if (np && np->e.state != can::ControllerState::error_active) return false;

  // The bus.
  const bool had_frames = bus_.frames > 0;
  if (b.bus_.frames > 0) {
    if (!had_frames) {
      bus_.start_ns = b.bus_.start_ns;
      bus_.end_ns = b.bus_.end_ns;
    } else {
      bus_.start_ns = std::min(bus_.start_ns, b.bus_.start_ns);
      bus_.end_ns = std::max(bus_.end_ns, b.bus_.end_ns);
    }
  }
  bus_.frames += b.bus_.frames;
  bus_.fd_frames += b.bus_.fd_frames;
  bus_.brs_frames += b.bus_.brs_frames;
  bus_.remote_frames += b.bus_.remote_frames;
  bus_.extended_frames += b.bus_.extended_frames;
  bus_.error_frames += b.bus_.error_frames;
  bus_.bits_exact += b.bus_.bits_exact;
  bus_.bits_nominal += b.bus_.bits_nominal;
  bus_.bits_data += b.bus_.bits_data;
  bus_.bits_exact_canbusload += b.bus_.bits_exact_canbusload;
  bus_.error_bits += b.bus_.error_bits;
  bus_.out_of_order += b.bus_.out_of_order;
  for (std::size_t k = 0; k < kShapes; ++k) shape_frames_[k] += b.shape_frames_[k];

  // The windows: replay the segments `b` held back, then append its own windows.
  if (b.windows_started_) {
    for (std::size_t i = 0; i < windows_.size(); ++i) {
      WindowAcc& w = windows_[i];
      WindowAcc& o = b.windows_[i];
      if (!windows_started_) {
        // Our trace had no frame yet: the grid is the one of `b`'s first frame.
        if (floor_div(b.cont_.first_busy_start, w.size) * w.size != o.origin) return false;
        if (o.prelude.empty() || o.prelude.front().index != 0) return false;
        w.origin = o.origin;
        w.current = 0;
        w.current_start = w.origin;
        w.current_end = w.origin + w.size;
      } else if (w.origin != o.origin || w.current > o.prelude_last) {
        return false;
      }
      const TimeNs end_now = bus_.end_ns;
      for (const WindowAcc::Held& h : o.prelude) {
        // One pass would have entered h.entered later windows before this segment: it is
        // the same segment only if those entries would not have summarised its window.
        const std::size_t size = w.recent.size() + 1;  // + the open window
        const std::size_t extra = size + h.entered > WindowAcc::kRecent + 1 ? size + h.entered - WindowAcc::kRecent - 1 : 0;
        if (extra > 0) {
          if (extra > w.recent.size()) return false;
          if (h.index <= w.recent[extra - 1].first) return false;
        }
        w.add(h.index, h.busy, bus_.start_ns, end_now);
      }
      if (o.has_current) {
        if (o.summary.first <= w.current) return false;
        // Every window of ours is older than every window of `b`'s: summarise ours (wholly
        // covered on the right, `b` has frames after them), then append `b`'s.
        for (const auto& [index, busy] : w.recent)
          w.summary.add(index, busy, w.covered(index, bus_.start_ns, std::numeric_limits<TimeNs>::max()), w.size);
        w.recent.clear();
        if (w.current >= w.summary.next)
          w.summary.add(w.current, w.current_busy,
                        w.covered(w.current, bus_.start_ns, std::numeric_limits<TimeNs>::max()), w.size);
        w.summary.absorb(o.summary);
        w.recent = std::move(o.recent);
        w.current = o.current;
        w.current_busy = o.current_busy;
        w.current_start = o.current_start;
        w.current_end = o.current_end;
      }
      w.late_records += o.late_records;
    }
    windows_started_ = true;
  }

  // The busy run the first frames of `b` belong to, for their deferred latencies.
  const TimeNs run_start_b =
      busy_end_ == kNoTime || b.cont_.first_sof - busy_end_ > tolerance_ns_ ? b.cont_.first_sof : run_start_;

  // Per identifier.
  for (auto& op : b.ids_) {
    IdState& o = *op;
    IdState* mine = nullptr;
    {
      const std::int32_t slot = o.m.extended ? (extended_index_.count(o.m.id) ? extended_index_[o.m.id] : 0)
                                             : standard_index_[o.m.id];
      if (slot > 0) mine = ids_[static_cast<std::size_t>(slot - 1)].get();
    }
    if (!mine) continue;  // new to us: moved below, after the deferred latencies
    IdState& s = *mine;
    IdMetrics& m = s.m;
    const IdMetrics& n = o.m;
    s.sched_cycle = 0;  // the next k from a division
    if (n.count > 0) {
      const TimeNs p = n.first_ns - m.last_ns;  // >= 0: b's records are not earlier than ours
      // The period across the cut, then b's periods (rebased on our first period).
      const std::uint64_t periods_before = m.periods;
      ++m.periods;
      if (periods_before == 0) s.shift = p;
      const auto add_period_sum = [&](TimeNs d) {
        s.sum_d += d;
        const UInt128 ad = d < 0 ? static_cast<UInt128>(-static_cast<Int128>(d)) : static_cast<UInt128>(d);
        if (__builtin_add_overflow(s.sum_d2, ad * ad, &s.sum_d2)) s.sum_overflow = true;
        s.sum_d_f += static_cast<double>(d);
        s.sum_d2_f += static_cast<double>(d) * static_cast<double>(d);
      };
      add_period_sum(p - s.shift);
      if (!s.periods) s.periods = std::make_unique<DurationHistogram>();
      s.periods->add(p);
      if (periods_before == 0 || p < m.period_min_ns) m.period_min_ns = p;
      if (periods_before == 0 || p > m.period_max_ns) {
        m.period_max_ns = p;
        m.longest_gap_at_ns = n.first_ns;
      }
      if (s.cycle > 0) {
        const TimeNs t = s.cycle;
        if (2 * p >= 3 * t) {
          m.missed += static_cast<std::uint64_t>((p + t / 2) / t - 1);
        } else if (static_cast<double>(p) > static_cast<double>(t) * (1.0 + config_.late_tolerance)) {
          ++m.late;
        }
        // b's offsets were taken against its own first instance: shift them by the
        // distance D between the first instances, if no offset crosses a rounding edge.
        const TimeNs D = n.first_ns - m.first_ns;
        const TimeNs k_lo = schedule_k(o.offset_min + D, t), k_hi = schedule_k(o.offset_max + D, t);
        if (k_lo != k_hi) return false;
        s.offset_min = std::min(s.offset_min, o.offset_min + D - k_lo * t);
        s.offset_max = std::max(s.offset_max, o.offset_max + D - k_lo * t);
      }
      if (n.periods > 0) {
        if (o.sum_overflow) return false;
        if (o.periods) s.periods->merge(*o.periods);
        // sum (d_b + c) and sum (d_b + c)^2 with c = b's shift - ours, exactly.
        const Int128 c = static_cast<Int128>(o.shift) - static_cast<Int128>(s.shift);
        const Int128 np = static_cast<Int128>(n.periods);
        s.sum_d += o.sum_d + np * c;
        const Int128 cross = 2 * c * o.sum_d + np * c * c;  // may be negative
        if (cross < 0 && static_cast<UInt128>(-cross) > o.sum_d2) return false;  // cannot happen exactly
        const UInt128 add = cross >= 0 ? o.sum_d2 + static_cast<UInt128>(cross) : o.sum_d2 - static_cast<UInt128>(-cross);
        if (__builtin_add_overflow(s.sum_d2, add, &s.sum_d2)) s.sum_overflow = true;
        if (s.sum_overflow) return false;
        m.periods += n.periods;
        if (n.period_min_ns < m.period_min_ns) m.period_min_ns = n.period_min_ns;
        if (n.period_max_ns > m.period_max_ns) {
          m.period_max_ns = n.period_max_ns;
          m.longest_gap_at_ns = n.longest_gap_at_ns;
        }
        m.missed += n.missed;
        m.late += n.late;
      }
      m.last_ns = std::max(m.last_ns, n.last_ns);
      m.count += n.count;
      m.remote_count += n.remote_count;
      m.dlc = n.dlc;
      m.max_data_bytes = std::max(m.max_data_bytes, n.max_data_bytes);
      m.bits_exact += n.bits_exact;
      m.out_of_order += n.out_of_order;
      m.fd = m.fd || n.fd;
      m.brs = m.brs || n.brs;
    }
  }
  // Deferred latencies (they read our per-identifier state before b's), then the
  // identifiers' histograms and last instances.
  for (const Deferred& d : b.cont_.deferred) {
    TimeNs prev = d.prev_busy_end;
    IdState* mine = nullptr;
    {
      const std::uint32_t id = d.id->m.id;
      const std::int32_t slot = d.id->m.extended ? (extended_index_.count(id) ? extended_index_[id] : 0) : standard_index_[id];
      if (slot > 0) mine = ids_[static_cast<std::size_t>(slot - 1)].get();
    }
    if (prev == kNoTime && mine) prev = mine->prev_busy_end;
    TimeNs pending_from = run_start_b;
    if (prev != kNoTime) pending_from = std::max(pending_from, prev);
    const TimeNs latency = std::max<TimeNs>(0, d.sof - pending_from);
    if (!d.id->latency_estimated) {
      d.id->latency_estimated = std::make_unique<DurationHistogram>();
      d.id->response_estimated = std::make_unique<DurationHistogram>();
    }
    d.id->latency_estimated->add(latency);
    d.id->response_estimated->add(latency + (d.end - d.sof));
  }
  for (auto& op : b.ids_) {
    IdState& o = *op;
    std::int32_t* slot = o.m.extended ? &extended_index_[o.m.id] : &standard_index_[o.m.id];
    if (*slot == 0) {  // new to us: b's state is the whole story
      ids_.push_back(std::move(op));
      *slot = static_cast<std::int32_t>(ids_.size());
      continue;
    }
    IdState& s = *ids_[static_cast<std::size_t>(*slot - 1)];
    if (o.latency_estimated) {
      if (!s.latency_estimated) {
        s.latency_estimated = std::make_unique<DurationHistogram>();
        s.response_estimated = std::make_unique<DurationHistogram>();
      }
      s.latency_estimated->merge(*o.latency_estimated);
      s.response_estimated->merge(*o.response_estimated);
    }
    if (o.m.count > 0) s.prev_busy_end = o.prev_busy_end;
  }
  b.ids_.clear();

  // The end state of the busy runs.
  if (b.cont_.first_sof != kNoTime) {
    if (b.cont_.prefix) run_start_ = run_start_b;
    else run_start_ = b.run_start_;
    busy_end_ = busy_end_ == kNoTime ? b.busy_end_ : std::max(busy_end_, b.busy_end_);
  }

  // Errors: b's nodes started error-active, as ours all are at the cut.
  errors_.error_frames += b.errors_.error_frames;
  errors_.bus_errors += b.errors_.bus_errors;
  for (std::size_t i = 0; i < errors_.by_class.size(); ++i) errors_.by_class[i] += b.errors_.by_class[i];
  for (std::size_t i = 0; i < errors_.protocol_types.size(); ++i)
    errors_.protocol_types[i] += b.errors_.protocol_types[i];
  const auto append = [&](auto& mine, const auto& theirs, std::uint64_t& dropped, std::uint64_t theirs_dropped) {
    for (const auto& e : theirs) {
      if (mine.size() < config_.max_error_events) {
        mine.push_back(e);
      } else {
        ++dropped;
      }
    }
    dropped += theirs_dropped;
  };
  append(errors_.events, b.errors_.events, errors_.events_dropped, b.errors_.events_dropped);
  append(errors_.transitions, b.errors_.transitions, errors_.transitions_dropped, b.errors_.transitions_dropped);
  append(errors_.bus_off, b.errors_.bus_off, errors_.bus_off_dropped, b.errors_.bus_off_dropped);
  if (b.nodes_.size() > nodes_.size()) nodes_.resize(b.nodes_.size());
  for (std::size_t i = 0; i < b.nodes_.size(); ++i) {
    if (!b.nodes_[i]) continue;
    if (!nodes_[i]) {
      nodes_[i] = std::move(b.nodes_[i]);
      continue;
    }
    NodeErrors& e = nodes_[i]->e;
    const NodeErrors& x = b.nodes_[i]->e;
    e.error_frames += x.error_frames;
    e.max_tec = std::max(e.max_tec, x.max_tec);
    e.max_rec = std::max(e.max_rec, x.max_rec);
    if (x.last_tec >= 0 || x.last_rec >= 0) {
      e.last_tec = x.last_tec;
      e.last_rec = x.last_rec;
    }
    e.state = x.state;
    e.bus_off_count += x.bus_off_count;
    e.bus_off_total_ns += x.bus_off_total_ns;
    e.bus_off_max_ns = std::max(e.bus_off_max_ns, x.bus_off_max_ns);
    nodes_[i]->bus_off_start = b.nodes_[i]->bus_off_start;
  }

  any_estimated_ = any_estimated_ || b.any_estimated_;
  last_time_ = any_ ? std::max(last_time_, b.last_time_) : b.last_time_;
  any_ = true;
  return true;
}

MetricsEngine::ShapeSums MetricsEngine::shape_sums() const {
  ShapeSums sums;
  for (std::size_t k = 0; k < kShapes; ++k) {
    const std::uint64_t frames = shape_frames_[k];
    if (frames == 0) continue;
    for (std::size_t m = 0; m < 2; ++m) {
      sums.nominal[m] += frames * static_cast<std::uint64_t>(fixed_[k][m].nominal);
      sums.data[m] += frames * static_cast<std::uint64_t>(fixed_[k][m].data);
    }
  }
  sums.worst_total = sums.nominal[0] + sums.data[0];
  sums.plain_total = sums.nominal[1] + sums.data[1];
  return sums;
}

Metrics MetricsEngine::finish() const {
  Metrics out;
  out.bus = bus_;
  out.errors = errors_;
  out.sources = sources_;
  BusMetrics& bus = out.bus;
  const ShapeSums shapes = shape_sums();
  bus.bits_worst_case = shapes.worst_total;
  bus.bits_no_stuffing = shapes.plain_total;
  bus.duration_ns = bus.frames ? bus.end_ns - bus.start_ns : 0;
  if (bus.duration_ns > 0) {
    const double seconds = static_cast<double>(bus.duration_ns) * 1e-9;
    const double capacity = seconds * static_cast<double>(config_.bitrate_bps);
    // Busy time in nominal bit times: data-phase bits scaled by the rate ratio.
    const double ratio = static_cast<double>(config_.bitrate_bps) / static_cast<double>(config_.data_bitrate_bps);
    const std::array<std::uint64_t, 3> busy_nominal{bus_.bits_nominal, shapes.nominal[0], shapes.nominal[1]};
    const std::array<std::uint64_t, 3> busy_data{bus_.bits_data, shapes.data[0], shapes.data[1]};
    const auto busy = [&](std::size_t m) {
      return static_cast<double>(busy_nominal[m]) + static_cast<double>(busy_data[m]) * ratio;
    };
    bus.load_mean_exact = busy(0) / capacity;
    bus.load_mean_worst_case = busy(1) / capacity;
    bus.load_mean_no_stuffing = busy(2) / capacity;
    bus.error_load = static_cast<double>(bus.error_bits) / capacity;
  }
  bus.load_mean = config_.mode == can::LengthMode::exact        ? bus.load_mean_exact
                  : config_.mode == can::LengthMode::worst_case ? bus.load_mean_worst_case
                                                                : bus.load_mean_no_stuffing;

  for (const WindowAcc& w : windows_) {
    WindowSeries series;
    series.window_ns = w.size;
    series.origin_ns = w.origin;
    series.late_records = w.late_records;
    if (bus.frames > 0) {
      // The windows not yet summarised, then the open one (its coverage ends with the trace).
      LoadSummary sum = w.summary;
      for (const auto& [index, busy] : w.recent) sum.add(index, busy, w.covered(index, bus.start_ns, bus.end_ns), w.size);
      if (w.current >= sum.next)
        sum.add(w.current, w.current_busy + fast_busy_, w.covered(w.current, bus.start_ns, bus.end_ns), w.size);
      if (sum.counted == 0 && sum.best_cover >= 0) {
        // A trace shorter than half the window: its statistics are those of the window
        // that covers most of it.
        sum.count(sum.best_load, 1, sum.best_index);
      }
      series.windows_counted = sum.counted;
      series.peak = sum.peak;
      series.peak_start_ns = w.origin + sum.peak_index * w.size;
      if (sum.counted > 0) {
        series.mean = sum.sum() / static_cast<double>(sum.counted);
        series.p50 = sum.quantile(0.50);
        series.p90 = sum.quantile(0.90);
        series.p95 = sum.quantile(0.95);
        series.p99 = sum.quantile(0.99);
      }
      series.group = sum.group;
      series.load = std::move(sum.points);
    }
    bus.windows.push_back(std::move(series));
  }

  for (const auto& sp : ids_) {
    const IdState& s = *sp;
    IdMetrics m = s.m;
    if (m.periods > 0) {
      const double n = static_cast<double>(m.periods);
      const double sum_d = s.sum_overflow ? s.sum_d_f : static_cast<double>(s.sum_d);
      const double sum_d2 = s.sum_overflow ? s.sum_d2_f : static_cast<double>(s.sum_d2);
      const double mean_d = sum_d / n;
      m.period_mean_ns = static_cast<double>(s.shift) + mean_d;
      m.jitter_std_ns = std::sqrt(std::max(0.0, sum_d2 / n - mean_d * mean_d));
      m.jitter_pp_ns = m.period_max_ns - m.period_min_ns;
      m.longest_gap_ns = m.period_max_ns;
      if (m.last_ns > m.first_ns)
        m.rate_hz = static_cast<double>(m.periods) / (static_cast<double>(m.last_ns - m.first_ns) * 1e-9);
    }
    if (s.cycle > 0) {
      m.cycle_ns = s.cycle;
      m.release_jitter_ns = s.offset_max - s.offset_min;
    }
    if (s.latency_exact) {
      m.latency = stats_of(*s.latency_exact, LatencyStats::Method::exact);
      m.response = stats_of(*s.response_exact, LatencyStats::Method::exact);
    } else if (s.latency_estimated) {
      m.latency = stats_of(*s.latency_estimated, LatencyStats::Method::estimated);
      m.response = stats_of(*s.response_estimated, LatencyStats::Method::estimated);
    }
    constexpr int kReportBins = 30;
    if (s.periods) m.period_bins = linear_bins(*s.periods, kReportBins);
    if (s.latency_exact) m.latency_bins = linear_bins(*s.latency_exact, kReportBins);
    else if (s.latency_estimated) m.latency_bins = linear_bins(*s.latency_estimated, kReportBins);
    out.ids.push_back(std::move(m));
  }
  std::sort(out.ids.begin(), out.ids.end(), [](const IdMetrics& a, const IdMetrics& b) {
    return higher_priority(a.id, a.extended, b.id, b.extended);
  });

  for (const auto& np : nodes_) {
    if (!np) continue;
    NodeErrors e = np->e;
    if (e.state == can::ControllerState::bus_off) {
      const TimeNs end = std::max(last_time_, np->bus_off_start);
      out.errors.bus_off.push_back({e.node, np->bus_off_start, end, true});
      e.bus_off_total_ns += end - np->bus_off_start;
      e.bus_off_max_ns = std::max(e.bus_off_max_ns, end - np->bus_off_start);
    }
    out.errors.nodes.push_back(e);
  }
  // All latency samples of the method reported (exact where any record had a queue time).
  for (const auto& sp : ids_) {
    const auto& h = any_exact_ ? sp->latency_exact : sp->latency_estimated;
    if (h) out.latency_all.merge(*h);
  }
  out.latency_method = any_exact_ ? LatencyStats::Method::exact
                       : any_estimated_ ? LatencyStats::Method::estimated
                                        : LatencyStats::Method::none;
  return out;
}

}  // namespace hil::analyzer
