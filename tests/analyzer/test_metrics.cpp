// The metrics engine on hand-built traces. Frame lengths come from the test's own
// string-of-bits encoder (reference_bits.hpp); all expected figures are derived below.

#include "analyzer/metrics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <span>
#include <tuple>
#include <vector>

#include "reference_bits.hpp"

namespace hil::analyzer {
namespace {

constexpr TimeNs kUs = 1'000;
constexpr TimeNs kMs = 1'000'000;
constexpr TimeNs kBit = 8 * kUs;  // 125 kbit/s

can::Frame data_frame(std::uint32_t id, std::vector<std::uint8_t> bytes) {
  return can::Frame::make_data(id, bytes);
}

// A record whose frame starts at `sof` (the record's time is its end: sof + (L - 3) bits).
Record at_sof(const can::Frame& f, TimeNs sof, int node = -1) {
  Record r;
  r.frame.frame = f;
  r.frame.time_ns = sof + (reference_bits(f) - 3) * kBit;
  r.node = static_cast<std::int16_t>(node);
  return r;
}

Record at_end(const can::Frame& f, TimeNs end, int node = -1) {
  Record r;
  r.frame.frame = f;
  r.frame.time_ns = end;
  r.node = static_cast<std::int16_t>(node);
  return r;
}

Record error_record(TimeNs t, int node, std::uint32_t error_class, std::uint8_t ctrl = 0,
                    std::uint8_t prot = 0, int tec = 0, int rec = 0) {
  can::ErrorInfo info;
  info.error_class = error_class;
  info.controller = ctrl;
  info.protocol_type = prot;
  info.tx_error_count = static_cast<std::uint8_t>(tec);
  info.rx_error_count = static_cast<std::uint8_t>(rec);
  return at_end(info.to_frame(), t, node);
}

// 50 frames of ID 0x100 with DLC k % 9 and varying bytes, SOF every 2 ms from 0, then one
// more at 100 ms. 10 ms windows: window i (0..9) holds frames 5i..5i+4 entirely (the
// longest, 8 bytes, is at most 160 bits = 1.28 ms < 2 ms) and is fully covered; window 10
// is covered only for frame 50's length (< 5 ms) and is left out of the statistics.
TEST(Metrics, BusLoadInThreeModesAndWindows) {
  MetricsConfig config;
  config.windows_ns = {10 * kMs};
  MetricsEngine engine(config);
  std::vector<int> lengths;
  std::uint64_t worst = 0, plain = 0, exact = 0;
  for (int k = 0; k <= 50; ++k) {
    std::vector<std::uint8_t> bytes;
    for (int i = 0; i < k % 9; ++i) bytes.push_back(static_cast<std::uint8_t>(k * 37 + i * 11));
    const can::Frame f = data_frame(0x100, bytes);
    lengths.push_back(reference_bits(f));
    exact += static_cast<std::uint64_t>(lengths.back());
    worst += static_cast<std::uint64_t>(55 + 10 * (k % 9));
    plain += static_cast<std::uint64_t>(47 + 8 * (k % 9));
    engine.add(at_sof(f, k * 2 * kMs));
  }
  const Metrics m = engine.finish();
  EXPECT_EQ(m.bus.frames, 51U);
  EXPECT_EQ(m.bus.bits_exact, exact);
  EXPECT_EQ(m.bus.bits_worst_case, worst);
  EXPECT_EQ(m.bus.bits_no_stuffing, plain);
  // The trace spans the first SOF (0) to the end of the last intermission.
  const TimeNs span = 100 * kMs + lengths[50] * kBit;
  EXPECT_EQ(m.bus.start_ns, 0);
  EXPECT_EQ(m.bus.end_ns, span);
  // Mean load = bits / (span x bitrate) = bits x 8 us / span.
  EXPECT_NEAR(m.bus.load_mean_exact, static_cast<double>(exact * kBit) / static_cast<double>(span), 1e-12);
  EXPECT_NEAR(m.bus.load_mean_worst_case, static_cast<double>(worst * kBit) / static_cast<double>(span), 1e-12);
  EXPECT_NEAR(m.bus.load_mean_no_stuffing, static_cast<double>(plain * kBit) / static_cast<double>(span), 1e-12);
  EXPECT_DOUBLE_EQ(m.bus.load_mean, m.bus.load_mean_exact);

  ASSERT_EQ(m.bus.windows.size(), 1U);
  const WindowSeries& w = m.bus.windows[0];
  ASSERT_EQ(w.load.size(), 11U);
  EXPECT_EQ(w.group, 1);
  EXPECT_EQ(w.windows_counted, 10U);  // the last, covered less than half, left out
  std::vector<double> expected;
  for (int i = 0; i < 10; ++i) {
    int bits = 0;
    for (int k = 5 * i; k < 5 * i + 5; ++k) bits += lengths[static_cast<std::size_t>(k)];
    expected.push_back(static_cast<double>(bits * kBit) / static_cast<double>(10 * kMs));
    EXPECT_NEAR(w.load[static_cast<std::size_t>(i)], expected.back(), 1e-6) << "window " << i;
  }
  double sum = 0;
  for (double e : expected) sum += e;
  EXPECT_NEAR(w.mean, sum / 10, 1e-6);
  std::vector<double> sorted = expected;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_NEAR(w.peak, sorted.back(), 1e-6);
  EXPECT_NEAR(w.p50, sorted[4], 1e-6);   // nearest rank ceil(0.5 x 10) = 5th
  EXPECT_NEAR(w.p90, sorted[8], 1e-6);   // ceil(9) = 9th
  EXPECT_NEAR(w.p99, sorted[9], 1e-6);   // ceil(9.9) = 10th
}

// Eight frames of ID 0x100, SOF at 2k ms + 500 us (k = 0..7), DLC k, windows of 10 ms,
// 100 ms and 1 s, in exact and in worst-case mode (whose busy interval, the worst-case
// length, ends where the frame's intermission ends). No frame reaches a window edge: the
// 10 ms window [0, 10) holds frames 0..4 and is covered from the first SOF (0.5 ms);
// [10, 20) holds frames 5..7 and is covered up to the end of the trace, as are the only
// windows of 100 ms and 1 s, which hold every frame. Those open windows are summed in
// finish() from frames that never closed a window: their loads must hold every frame.
TEST(Metrics, TheOpenWindowsOfEverySizeHoldEveryFrameInThem) {
  for (const can::LengthMode mode : {can::LengthMode::exact, can::LengthMode::worst_case}) {
    MetricsConfig config;
    config.windows_ns = {10 * kMs, 100 * kMs, 1'000 * kMs};
    config.mode = mode;
    MetricsEngine engine(config);
    std::vector<TimeNs> busy;  // ns of each frame in the mode's length
    TimeNs end = 0;
    for (int k = 0; k < 8; ++k) {
      std::vector<std::uint8_t> bytes;
      for (int i = 0; i < k; ++i) bytes.push_back(static_cast<std::uint8_t>(0x3C + k * 29 + i * 7));
      const can::Frame f = data_frame(0x100, bytes);
      const TimeNs sof = 2 * k * kMs + 500 * kUs;
      const int bits = mode == can::LengthMode::exact ? reference_bits(f) : 55 + 10 * k;
      busy.push_back(bits * kBit);
      end = sof + reference_bits(f) * kBit;  // end of the intermission
      engine.add(at_sof(f, sof));
    }
    const Metrics m = engine.finish();
    ASSERT_EQ(m.bus.windows.size(), 3U);
    EXPECT_EQ(m.bus.end_ns, end);
    const auto sum = [&](int from, int to) {
      TimeNs t = 0;
      for (int k = from; k <= to; ++k) t += busy[static_cast<std::size_t>(k)];
      return static_cast<double>(t);
    };
    const WindowSeries& w10 = m.bus.windows[0];
    ASSERT_EQ(w10.load.size(), 2U);
    EXPECT_NEAR(w10.load[0], sum(0, 4) / static_cast<double>(9'500 * kUs), 1e-6) << can::to_string(mode);
    EXPECT_NEAR(w10.load[1], sum(5, 7) / static_cast<double>(end - 10 * kMs), 1e-6) << can::to_string(mode);
    for (std::size_t i = 1; i < 3; ++i) {
      const WindowSeries& w = m.bus.windows[i];
      ASSERT_EQ(w.load.size(), 1U);
      EXPECT_NEAR(w.load[0], sum(0, 7) / static_cast<double>(end - 500 * kUs), 1e-6) << can::to_string(mode);
      EXPECT_NEAR(w.peak, w.load[0], 1e-6);
    }
  }
}

// A frame straddling a window edge is split exactly. A: 8 zero bytes at SOF 9.5 ms;
// B: 8 bytes 0x55 at SOF 25 ms. Window [10, 20) ms holds A's tail, L_A x 8 us - 500 us,
// and is fully covered; window [0, 10) is covered 0.5 ms (left out); window [20, 30) is
// covered from 20 ms to B's end 25 ms + L_B x 8 us (>= 5 ms: counted).
TEST(Metrics, FrameStraddlingWindowEdgeIsSplit) {
  MetricsConfig config;
  config.windows_ns = {10 * kMs};
  MetricsEngine engine(config);
  const can::Frame a = data_frame(0x10, {0, 0, 0, 0, 0, 0, 0, 0});
  const can::Frame b = data_frame(0x20, {0x55, 0x55, 0x55, 0x55, 0x55, 0x55, 0x55, 0x55});
  engine.add(at_sof(a, 9'500 * kUs));
  engine.add(at_sof(b, 25 * kMs));
  const Metrics m = engine.finish();
  const WindowSeries& w = m.bus.windows[0];
  ASSERT_EQ(w.load.size(), 3U);
  EXPECT_EQ(w.origin_ns, 0);
  EXPECT_EQ(w.windows_counted, 2U);  // [0, 10) ms is covered 0.5 ms: left out
  const double la = static_cast<double>(reference_bits(a) * kBit - 500 * kUs) / static_cast<double>(10 * kMs);
  EXPECT_NEAR(w.load[1], la, 1e-6);
  const TimeNs lb = reference_bits(b) * kBit;
  EXPECT_NEAR(w.load[2], static_cast<double>(lb) / static_cast<double>(5 * kMs + lb), 1e-6);
  EXPECT_NEAR(w.load[0], 1.0, 1e-6);  // busy the whole 0.5 ms it covers
  EXPECT_NEAR(w.mean, (w.load[1] + w.load[2]) / 2, 1e-6);
  EXPECT_NEAR(w.peak, std::max(w.load[1], w.load[2]), 1e-6);
}

// ID 0x200 with nominal cycle 10 ms, ends at 0, 10, 22, 29, 40, 70 ms:
//   periods 10, 12, 7, 11, 30 ms: mean 70/5 = 14 ms, min 7, max 30 (longest gap, ending at
//   70 ms), peak-to-peak 23 ms; deviations -4, -2, -7, -3, 16 ms, squares sum
//   16+4+49+9+256 = 334, population std sqrt(334/5) = sqrt(66.8) ms.
//   late (10 % tolerance, p > 11 ms, p < 15 ms): the 12 ms period -> 1.
//   missed: 30 ms >= 15 ms -> round(30/10) - 1 = 2.
//   release offsets against 0 + k x 10 ms: 0, 0, +2, -1, 0, 0 -> peak-to-peak 3 ms.
//   rate: 5 periods / 70 ms = 71.43 Hz.
TEST(Metrics, PeriodJitterMissedLate) {
  MetricsEngine engine;
  engine.set_cycle_time(0x200, false, 10 * kMs);
  const can::Frame f = data_frame(0x200, {1, 2});
  for (TimeNs t : {0, 10, 22, 29, 40, 70}) engine.add(at_end(f, t * kMs));
  const Metrics m = engine.finish();
  const IdMetrics* s = m.find(0x200);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->count, 6U);
  EXPECT_EQ(s->periods, 5U);
  EXPECT_NEAR(s->period_mean_ns, 14.0 * kMs, 1e-3);
  EXPECT_EQ(s->period_min_ns, 7 * kMs);
  EXPECT_EQ(s->period_max_ns, 30 * kMs);
  EXPECT_EQ(s->jitter_pp_ns, 23 * kMs);
  EXPECT_NEAR(s->jitter_std_ns, std::sqrt(66.8) * kMs, 1e-3);
  EXPECT_EQ(s->longest_gap_ns, 30 * kMs);
  EXPECT_EQ(s->longest_gap_at_ns, 70 * kMs);
  EXPECT_EQ(s->late, 1U);
  EXPECT_EQ(s->missed, 2U);
  ASSERT_TRUE(s->release_jitter_ns.has_value());
  EXPECT_EQ(*s->release_jitter_ns, 3 * kMs);
  EXPECT_EQ(s->cycle_ns, 10 * kMs);
  EXPECT_NEAR(s->rate_hz, 5.0 / 0.070, 1e-9);
  EXPECT_EQ(s->dlc, 2);
}

// Release jitter over a long series released up to 10 % of the cycle early or late, with
// runs of missed instances and a cycle set anew halfway: the engine follows each
// instance's schedule index k from the one before, and must give what the definition
// gives, k_i = round((t_i - t_0) / T) (halves up) taken afresh for every instance.
TEST(Metrics, ReleaseJitterOfStrayingPeriodsAndMissedRunsIsTheDefinitions) {
  constexpr TimeNs kT = 10 * kMs;
  std::vector<TimeNs> ends;
  TimeNs k = 0;
  for (int i = 0; i < 400; ++i) {
    ends.push_back(5 * kMs + k * kT + ((i * 7919) % 21 - 10) * kT / 100);
    k += i % 37 == 36 ? 3 + i % 4 : 1;  // every 37th period 3 to 6 cycles long (missed)
  }
  const auto reference = [&](TimeNs cycle_from_half) {
    TimeNs lo = 0, hi = 0;
    for (std::size_t i = 1; i < ends.size(); ++i) {
      const TimeNs cycle = i >= ends.size() / 2 ? cycle_from_half : kT;
      const TimeNs since = ends[i] - ends[0];
      const TimeNs offset = since - ((since + cycle / 2) / cycle) * cycle;
      lo = std::min(lo, offset);
      hi = std::max(hi, offset);
    }
    return hi - lo;
  };
  for (const TimeNs second_cycle : {kT, 7 * kMs}) {
    MetricsEngine engine;
    engine.set_cycle_time(0x300, false, kT);
    const can::Frame f = data_frame(0x300, {7});
    for (std::size_t i = 0; i < ends.size(); ++i) {
      if (i == ends.size() / 2) engine.set_cycle_time(0x300, false, second_cycle);
      engine.add(at_end(f, ends[i]));
    }
    const auto result = engine.finish();  // find() points into it: it must outlive s
    const IdMetrics* s = result.find(0x300);
    ASSERT_NE(s, nullptr);
    ASSERT_TRUE(s->release_jitter_ns.has_value());
    EXPECT_EQ(*s->release_jitter_ns, reference(second_cycle)) << second_cycle;
  }
  // The failing side: an index that only ever steps by one instance, or that keeps the
  // first cycle after it was set anew, would give other figures on this series.
  TimeNs naive_lo = 0, naive_hi = 0;
  for (std::size_t i = 1; i < ends.size(); ++i) {
    const TimeNs offset = ends[i] - ends[0] - static_cast<TimeNs>(i) * kT;
    naive_lo = std::min(naive_lo, offset);
    naive_hi = std::max(naive_hi, offset);
  }
  EXPECT_NE(naive_hi - naive_lo, reference(kT));
  EXPECT_NE(reference(kT), reference(7 * kMs));
}

// Exact latency where queue times are known: latency = SOF - queued, response = end - queued.
//   #1 queued 0, SOF 100 us, end 1 ms: latency 100 us, response 1 ms.
//   #2 queued 10 ms, SOF 10.3 ms, end 11.2 ms: latency 300 us, response 1.2 ms.
TEST(Metrics, ExactLatencyFromQueueTimes) {
  MetricsEngine engine;
  const can::Frame f = data_frame(0x10, {1});
  Record r1 = at_end(f, 1 * kMs);
  r1.queued_ns = 0;
  r1.sof_ns = 100 * kUs;
  Record r2 = at_end(f, 11'200 * kUs);
  r2.queued_ns = 10 * kMs;
  r2.sof_ns = 10'300 * kUs;
  engine.add(r1);
  engine.add(r2);
  const Metrics m = engine.finish();
  const IdMetrics* s = m.find(0x10);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->latency.method, LatencyStats::Method::exact);
  EXPECT_EQ(s->latency.samples, 2U);
  EXPECT_EQ(s->latency.min_ns, 100 * kUs);
  EXPECT_EQ(s->latency.max_ns, 300 * kUs);
  EXPECT_NEAR(static_cast<double>(s->latency.p50_ns), 100e3, 100e3 / 64);
  EXPECT_EQ(s->response.max_ns, 1'200 * kUs);
  EXPECT_EQ(s->response.min_ns, 1 * kMs);
  EXPECT_EQ(m.latency_method, LatencyStats::Method::exact);
  // The bus start is the given SOF, not one derived from the length.
  EXPECT_EQ(m.bus.start_ns, 100 * kUs);
}

// Estimated latency from the busy period before SOF (no queue times):
//   A 0x100 DLC 0 at SOF 0, L_A bits by the reference encoder, so the bus is busy until
//     L_A x 8 us (intermission included); nothing before it: latency 0.
//   B 0x200 starts back-to-back at L_A x 8 us: pending at most since the run began at 0:
//     latency L_A x 8 us.
//   C 0x300 at 5 ms after an idle bus: 0.
//   D 0x100 back-to-back after C: the run began at 5 ms, A ended long before, so
//     latency = D.SOF - 5 ms = L_C x 8 us.
TEST(Metrics, EstimatedLatencyFromBusyPeriod) {
  MetricsEngine engine;
  const can::Frame a = data_frame(0x100, {});
  const can::Frame b = data_frame(0x200, {});
  const can::Frame c = data_frame(0x300, {7});
  const TimeNs la = reference_bits(a) * kBit;
  const TimeNs lc = reference_bits(c) * kBit;
  engine.add(at_sof(a, 0));
  engine.add(at_sof(b, la));
  engine.add(at_sof(c, 5 * kMs));
  engine.add(at_sof(a, 5 * kMs + lc));
  const Metrics m = engine.finish();
  EXPECT_EQ(m.latency_method, LatencyStats::Method::estimated);
  EXPECT_EQ(m.find(0x200)->latency.max_ns, la);
  EXPECT_EQ(m.find(0x200)->latency.method, LatencyStats::Method::estimated);
  EXPECT_EQ(m.find(0x300)->latency.max_ns, 0);
  EXPECT_EQ(m.find(0x100)->latency.min_ns, 0);
  EXPECT_EQ(m.find(0x100)->latency.max_ns, lc);
  // Estimated response = latency + SOF..end (L - 3 bits).
  EXPECT_EQ(m.find(0x200)->response.max_ns, la + (reference_bits(b) - 3) * kBit);
}

// Error classes, counters, state transitions and bus-off episodes:
//   node 3: 10 ms CRTL TX_WARNING + CNT tec 100 -> error-warning;
//           20 ms PROT (stuff) + CNT tec 130 -> error-passive (a wire error: 17 bits);
//           50 ms BUSOFF -> bus-off; 80 ms RESTARTED -> error-active: episode 30 ms.
//   node 6: 30 ms BUSOFF; a data frame from node 6 ending at 45 ms ends the episode at its
//           SOF, 45 ms - (L - 3) x 8 us.
//   node 5: 90 ms BUSOFF, still bus-off when the trace ends at 100 ms: open, 10 ms.
TEST(Metrics, ErrorsStatesAndBusOff) {
  MetricsEngine engine;
  const can::Frame f6 = data_frame(0x600, {});
  const TimeNs sof6 = 45 * kMs - (reference_bits(f6) - 3) * kBit;
  engine.add(error_record(10 * kMs, 3, CAN_ERR_CRTL | CAN_ERR_CNT, CAN_ERR_CRTL_TX_WARNING, 0, 100));
  engine.add(error_record(20 * kMs, 3, CAN_ERR_PROT | CAN_ERR_CNT, 0, CAN_ERR_PROT_STUFF, 130));
  engine.add(error_record(30 * kMs, 6, CAN_ERR_BUSOFF));
  engine.add(at_end(f6, 45 * kMs, 6));
  engine.add(error_record(50 * kMs, 3, CAN_ERR_BUSOFF));
  engine.add(error_record(80 * kMs, 3, CAN_ERR_RESTARTED));
  engine.add(error_record(90 * kMs, 5, CAN_ERR_BUSOFF));
  engine.add(at_end(data_frame(0x700, {}), 100 * kMs));
  const Metrics m = engine.finish();

  EXPECT_EQ(m.bus.error_frames, 6U);
  EXPECT_EQ(m.errors.bus_errors, 1U);
  EXPECT_EQ(m.bus.error_bits, 17U);
  EXPECT_EQ(m.errors.by_class[2], 1U);  // crtl
  EXPECT_EQ(m.errors.by_class[3], 1U);  // prot
  EXPECT_EQ(m.errors.by_class[6], 3U);  // busoff
  EXPECT_EQ(m.errors.by_class[8], 1U);  // restarted
  EXPECT_EQ(m.errors.by_class[9], 2U);  // cnt
  EXPECT_EQ(m.errors.protocol_types[2], 1U);  // CAN_ERR_PROT_STUFF = 0x04
  EXPECT_EQ(m.bus.frames, 2U);

  ASSERT_EQ(m.errors.transitions.size(), 7U);
  using S = can::ControllerState;
  EXPECT_EQ(m.errors.transitions[0].to, S::error_warning);
  EXPECT_EQ(m.errors.transitions[0].tec, 100);
  EXPECT_EQ(m.errors.transitions[1].to, S::error_passive);
  EXPECT_EQ(m.errors.transitions[2].node, 6);
  EXPECT_EQ(m.errors.transitions[3].node, 6);
  EXPECT_EQ(m.errors.transitions[3].to, S::error_active);
  EXPECT_EQ(m.errors.transitions[3].time_ns, sof6);

  ASSERT_EQ(m.errors.bus_off.size(), 3U);
  EXPECT_EQ(m.errors.bus_off[0].node, 6);
  EXPECT_EQ(m.errors.bus_off[0].duration_ns(), sof6 - 30 * kMs);
  EXPECT_EQ(m.errors.bus_off[1].node, 3);
  EXPECT_EQ(m.errors.bus_off[1].duration_ns(), 30 * kMs);
  EXPECT_FALSE(m.errors.bus_off[1].open);
  EXPECT_EQ(m.errors.bus_off[2].node, 5);
  EXPECT_TRUE(m.errors.bus_off[2].open);
  EXPECT_EQ(m.errors.bus_off[2].duration_ns(), 10 * kMs);

  const auto node = [&](int n) -> const NodeErrors* {
    for (const NodeErrors& e : m.errors.nodes)
      if (e.node == n) return &e;
    return nullptr;
  };
  ASSERT_NE(node(3), nullptr);
  EXPECT_EQ(node(3)->max_tec, 130);
  EXPECT_EQ(node(3)->bus_off_count, 1U);
  EXPECT_EQ(node(3)->state, S::error_active);
  EXPECT_EQ(node(5)->state, S::bus_off);
  EXPECT_EQ(node(5)->bus_off_max_ns, 10 * kMs);
  EXPECT_EQ(m.errors.events.size(), 6U);
}

// A record earlier than its predecessor is counted and kept out of the periods.
TEST(Metrics, OutOfOrderRecordsAreCountedNotUsed) {
  MetricsEngine engine;
  const can::Frame f = data_frame(0x100, {1});
  engine.add(at_end(f, 10 * kMs));
  engine.add(at_end(f, 9 * kMs));
  engine.add(at_end(f, 20 * kMs));
  const Metrics m = engine.finish();
  EXPECT_EQ(m.bus.out_of_order, 1U);
  const IdMetrics* s = m.find(0x100);
  EXPECT_EQ(s->out_of_order, 1U);
  EXPECT_EQ(s->periods, 1U);
  EXPECT_EQ(s->period_min_ns, 10 * kMs);  // 20 - 10, the 9 ms record skipped
}

// Memory is bounded by the work, not the span: two frames 10^6 s apart (10^8 windows of
// 10 ms) give a plot of at most max_series_points points and statistics over every window.
TEST(Metrics, WindowsOfALongSpanAreSummarisedNotStored) {
  MetricsConfig config;
  config.windows_ns = {10 * kMs, 1'000 * kMs};
  MetricsEngine engine(config);
  const can::Frame f = data_frame(0x100, {1, 2, 3, 4, 5, 6, 7, 8});
  engine.add(at_sof(f, 0));
  engine.add(at_sof(f, 1'000'000'000 * kMs));  // 10^6 s later
  const Metrics m = engine.finish();
  for (const WindowSeries& w : m.bus.windows) {
    EXPECT_LE(w.load.size(), config.max_series_points);
    EXPECT_GT(w.load.size(), config.max_series_points / 2);
    EXPECT_EQ(w.group & (w.group - 1), 0) << "a power of two";
    EXPECT_GE(static_cast<double>(w.load.size()) * static_cast<double>(w.point_ns()), 1e15);
    EXPECT_EQ(w.p50, 0.0);
    EXPECT_EQ(w.p99, 0.0);
    EXPECT_GT(w.peak, 0.0);
    EXPECT_EQ(w.peak_start_ns, 0);
  }
  // Every window between is idle and counted: 10^8 + 1 windows of 10 ms (the last one
  // covers the second frame only: less than half, left out).
  EXPECT_EQ(m.bus.windows[0].windows_counted, 100'000'000U);
  EXPECT_NEAR(m.bus.windows[0].mean, static_cast<double>(reference_bits(f) * kBit) / 1e15, 1e-15);
}

// A jump from time 0 to epoch time (as in logs that mix relative and absolute stamps).
TEST(Metrics, JumpToEpochTimeIsNotAnAllocation) {
  MetricsEngine engine;
  const can::Frame f = data_frame(0x100, {1});
  engine.add(at_end(f, 1 * kMs));
  engine.add(at_end(f, 1'734'000'000'000'000'000));
  const Metrics m = engine.finish();
  ASSERT_EQ(m.bus.windows.size(), 3U);
  for (const WindowSeries& w : m.bus.windows) EXPECT_LE(w.load.size(), MetricsConfig{}.max_series_points);
  EXPECT_EQ(m.bus.frames, 2U);
}

// Down-sampling keeps peaks: one busy window among 1000 shows in a 16-point plot at full
// height, in the point that covers it.
TEST(Metrics, DownsampledPlotKeepsThePeak) {
  MetricsConfig config;
  config.windows_ns = {10 * kMs};
  config.max_series_points = 16;
  MetricsEngine engine(config);
  const can::Frame f = data_frame(0x100, {0, 0, 0, 0, 0, 0, 0, 0});
  for (int k = 0; k < 1000; ++k) {
    engine.add(at_sof(f, k * 10 * kMs));
    if (k == 500)
      for (int i = 0; i < 20; ++i) engine.add(at_sof(f, k * 10 * kMs + (i + 1) * 400 * kUs));
  }
  const Metrics m = engine.finish();
  const WindowSeries& w = m.bus.windows[0];
  EXPECT_LE(w.load.size(), 16U);
  EXPECT_EQ(w.group, 64);  // 1000 windows: 16 points of 64
  EXPECT_EQ(w.peak_start_ns, 500 * 10 * kMs);
  EXPECT_GT(w.peak, 0.5);
  EXPECT_NEAR(w.load[500 / 64], w.peak, 1e-6);
  for (std::size_t i = 0; i + 1 < w.load.size(); ++i)  // the last holds the edge window
    EXPECT_LE(w.load[i], w.peak + 1e-6) << "point " << i;
  EXPECT_EQ(w.windows_counted, 999U);  // the last window is covered less than half
}

// A late record still reaches a window closed a few windows ago; one for a window long
// summarised is counted, not added.
TEST(Metrics, LateRecordsReachRecentWindowsOnly) {
  MetricsConfig config;
  config.windows_ns = {10 * kMs};
  MetricsEngine engine(config);
  const can::Frame f = data_frame(0x100, {1});
  engine.add(at_sof(f, 0));
  engine.add(at_sof(f, 30 * kMs));
  engine.add(at_sof(f, 10 * kMs));  // window 1, closed but recent
  for (int k = 4; k < 200; ++k) engine.add(at_sof(f, k * 10 * kMs));
  engine.add(at_sof(f, 20 * kMs + 5 * kMs));  // window 2, long summarised
  const Metrics m = engine.finish();
  const WindowSeries& w = m.bus.windows[0];
  EXPECT_GT(w.load[1], 0.0F);
  EXPECT_EQ(w.load[2], 0.0F);
  EXPECT_EQ(w.late_records, 1U);
}

// canbusload -e counts a remote frame with DLC n as if it carried n zero bytes (with RTR
// set); the wire carries none. bits_exact follows the wire, bits_exact_canbusload follows
// canbusload: for one remote frame 0x123 DLC 4 they differ by the length of that
// phantom data field with its stuffing, computed here with the reference encoder on the
// equivalent bit string (RTR recessive, 4 zero bytes).
TEST(Metrics, CanbusloadCompatibleExactBits) {
  MetricsEngine engine;
  const can::Frame remote = can::Frame::make_remote(0x123, 4);
  engine.add(at_end(remote, 1 * kMs));
  engine.add(at_end(data_frame(0x124, {1, 2}), 2 * kMs));
  const Metrics m = engine.finish();
  const int wire = reference_bits(remote) + reference_bits(data_frame(0x124, {1, 2}));
  EXPECT_EQ(m.bus.bits_exact, static_cast<std::uint64_t>(wire));
  // The canbusload figure: the remote frame's bits with 4 zero data bytes on the wire.
  std::string phantom = bits_of(data_frame(0x123, {0, 0, 0, 0}));
  phantom[12] = '1';  // RTR recessive (SOF + 11 identifier bits precede it)
  const std::uint16_t crc = crc_of(phantom);
  for (int i = 14; i >= 0; --i) phantom += ((crc >> i) & 1U) ? '1' : '0';
  const int canbusload = stuffed_length(phantom) + 13 + reference_bits(data_frame(0x124, {1, 2}));
  EXPECT_EQ(m.bus.bits_exact_canbusload, static_cast<std::uint64_t>(canbusload));
  EXPECT_GT(m.bus.bits_exact_canbusload, m.bus.bits_exact);
}

// The exact length of a frame is counted from its data bytes on, from what its identifier's
// header with that DLC gave the first such frame: over seeded random traffic (identifiers
// sending several DLCs, remote frames, DLC 9..15, repeated and fresh payloads) every
// identifier's bits and the bus's are the sums of each frame's length measured alone.
TEST(Metrics, ExactBitsFromKeptHeadersAreEachFramesOwn) {
  std::mt19937_64 rng(20261218);
  MetricsEngine engine;
  std::map<std::pair<std::uint32_t, bool>, std::uint64_t> per_id;
  std::set<std::tuple<std::uint32_t, bool, int, bool>> headers;
  std::uint64_t bus = 0;
  std::size_t repeated_header_new_length = 0;
  std::map<std::tuple<std::uint32_t, bool, int, bool>, int> first_length;
  std::array<std::uint8_t, 8> bytes{};
  for (int i = 0; i < 20'000; ++i) {
    const std::uint64_t r = rng();
    const bool extended = (r & 1U) != 0;
    const std::uint32_t id = static_cast<std::uint32_t>((r >> 1) % 6) * (extended ? 0x1234567U : 0x123U);
    const auto dlc = static_cast<std::uint8_t>((r >> 8) % 16);
    const bool remote = (r >> 12) % 8 == 0;
    if ((r >> 16) % 4 != 0) {  // else the bytes of the frame before
      for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(rng());
    }
    const std::size_t n = std::min<std::size_t>(dlc, 8);
    const can::Frame f = remote ? can::Frame::make_remote(id, std::min<std::uint8_t>(dlc, 8), extended)
                                : can::Frame::make_data_dlc(id, dlc, std::span<const std::uint8_t>(bytes.data(), n), extended);
    const int bits = can::frame_bits_exact(f);
    ASSERT_EQ(bits, reference_bits(f)) << "frame " << i;
    per_id[{id, extended}] += static_cast<std::uint64_t>(bits);
    bus += static_cast<std::uint64_t>(bits);
    const auto key = std::make_tuple(id, extended, static_cast<int>(f.dlc), remote);
    headers.insert(key);
    const auto [it, fresh] = first_length.emplace(key, bits);
    if (!fresh && it->second != bits) ++repeated_header_new_length;
    engine.add(at_end(f, (i + 1) * kMs));
  }
  const Metrics m = engine.finish();
  EXPECT_EQ(m.bus.bits_exact, bus);
  ASSERT_EQ(m.ids.size(), per_id.size());
  for (const IdMetrics& id : m.ids) EXPECT_EQ(id.bits_exact, (per_id[{id.id, id.extended}])) << id.id;
  // Enough headers, and enough frames of a known header with another length, to mean something.
  EXPECT_GT(headers.size(), 150U);
  EXPECT_GT(repeated_header_new_length, 5'000U);
}

TEST(Metrics, RejectsBadConfiguration) {
  MetricsConfig bad;
  bad.bitrate_bps = 0;
  EXPECT_THROW(MetricsEngine{bad}, std::invalid_argument);
  MetricsConfig window;
  window.windows_ns = {5'000'000'000};
  EXPECT_THROW(MetricsEngine{window}, std::invalid_argument);
}

// CAN FD frames take their data phase at the data bitrate. Lengths from the hand-worked
// examples of docs/can-core.md: base 0x040 BRS [5A] = 32 nominal + 40 data bits; base
// 0x0A5 [E0] without BRS = 71 nominal bits. 500 kbit/s nominal (2 us), 2 Mbit/s data (0.5 us):
//   0x040: 32 x 2000 + 40 x 500 = 84,000 ns; 0x0A5: 71 x 2000 = 142,000 ns.
// Frames end at 1, 2 and 3 ms (0x040, 0x0A5, 0x040). First SOF = 1 ms - (84,000 - 3 x 2000)
// = 922,000 ns; last end of intermission 3,006,000 ns; duration 2,084,000 ns.
// Exact load = (2 x 84,000 + 142,000) / 2,084,000.
TEST(Metrics, CanFdFramesAtTheDataBitrate) {
  const can::Frame a = can::Frame::make_fd(0x040, std::vector<std::uint8_t>{0x5A}, false, true);
  const can::Frame b = can::Frame::make_fd(0x0A5, std::vector<std::uint8_t>{0xE0});
  const auto run = [&](std::int64_t data_bitrate) {
    MetricsConfig config;
    config.bitrate_bps = 500'000;
    config.data_bitrate_bps = data_bitrate;
    MetricsEngine engine(config);
    engine.add(at_end(a, 1 * kMs));
    engine.add(at_end(b, 2 * kMs));
    engine.add(at_end(a, 3 * kMs));
    return engine.finish();
  };
  const Metrics m = run(2'000'000);
  EXPECT_EQ(m.bus.frames, 3U);
  EXPECT_EQ(m.bus.fd_frames, 3U);
  EXPECT_EQ(m.bus.brs_frames, 2U);
  EXPECT_EQ(m.bus.bits_exact, 72U + 71U + 72U);
  EXPECT_EQ(m.bus.bits_nominal, 32U + 71U + 32U);
  EXPECT_EQ(m.bus.bits_data, 80U);
  EXPECT_EQ(m.bus.bits_nominal + m.bus.bits_data, m.bus.bits_exact);
  EXPECT_EQ(m.bus.data_bitrate_bps, 2'000'000);
  EXPECT_EQ(m.bus.start_ns, 922'000);
  EXPECT_EQ(m.bus.end_ns, 3'006'000);
  EXPECT_NEAR(m.bus.load_mean_exact, (2.0 * 84'000 + 142'000) / 2'084'000, 1e-12);
  const IdMetrics* fa = m.find(0x040);
  const IdMetrics* fb = m.find(0x0A5);
  ASSERT_TRUE(fa && fb);
  EXPECT_TRUE(fa->fd);
  EXPECT_TRUE(fa->brs);
  EXPECT_TRUE(fb->fd);
  EXPECT_FALSE(fb->brs);
  EXPECT_EQ(fa->bits_exact, 144U);
  // Without a data bitrate the data phase runs at 500 kbit/s: 72 bits = 144,000 ns, and
  // the load is that of the bit count.
  const Metrics same = run(0);
  EXPECT_EQ(same.bus.data_bitrate_bps, 500'000);
  EXPECT_EQ(same.bus.start_ns, 1 * kMs - (72 - 3) * 2000);
  EXPECT_NEAR(same.bus.load_mean_exact, 215.0 * 2000 / static_cast<double>(same.bus.duration_ns), 1e-12);
  EXPECT_GT(same.bus.load_mean_exact, m.bus.load_mean_exact);
  // A classical frame is no FD frame.
  MetricsEngine classical;
  classical.add(at_end(data_frame(0x100, {1}), 1 * kMs));
  const Metrics c = classical.finish();
  EXPECT_EQ(c.bus.fd_frames, 0U);
  EXPECT_EQ(c.bus.bits_data, 0U);
  EXPECT_EQ(c.bus.bits_nominal, c.bus.bits_exact);
  EXPECT_FALSE(c.find(0x100)->fd);
}

}  // namespace
}  // namespace hil::analyzer
