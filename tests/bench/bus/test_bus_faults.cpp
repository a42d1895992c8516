// Fault injection on the virtual bus, determinism of the trace, clock drift, and the
// measured response times of a periodic message set against the revised response-time
// analysis (Davis, Burns, Bril, Lukkien 2007; src/analyzer/rta.hpp).
// 125 kbit/s: 1 bit = 8000 ns.
#include "bench/bus/trace_writer.hpp"
#include "bench/bus/virtual_bus.hpp"
#include "bus_rig.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "analyzer/rta.hpp"
#include "can/bench_trace.hpp"

namespace hil::bench {
namespace {

constexpr TimeNs kBit = 8000;
constexpr TimeNs kMs = 1'000'000;

can::Frame data(std::uint32_t id, std::vector<std::uint8_t> bytes = {}) {
  return can::Frame::make_data(id, bytes);
}

using testing::BusRig;

// Three frames queued at 0: 0x100 (51 bits), 0x200 (51 bits, 38 stuffed bits SOF..CRC),
// 0x300. The rule corrupts transmission #1 (0-based), 0x200 at SOF 51 bits, with a CRC
// error: receivers do not acknowledge, the transmitter's ACK error flag runs 40..45 bits
// into the frame, the receivers' CRC flags 41..46, delimiter to 55: the error ends at
// 51 + 55 = 106 bits. 0x200 wins again at 109 bits (EOF 109 + 48 = 157), 0x300 at 160.
TEST(BusFaults, CorruptFrameKWithACrcError) {
  BusRig rig(3);
  FaultRule rule;
  rule.kind = ErrorKind::crc;
  rule.frame_index = 1;
  rig.bus.add_fault(rule);
  rig.node(0).submit(0, data(0x100));
  rig.node(1).submit(0, data(0x200));
  rig.node(2).submit(0, data(0x300));
  rig.sched.run_until(1'000'000'000);
  const auto errors = rig.rec.all<can::BenchErrorEvent>();
  ASSERT_EQ(errors.size(), 1U);
  EXPECT_EQ(errors[0].node, 1);
  EXPECT_EQ(errors[0].kind, "crc");
  EXPECT_EQ(errors[0].sof_ns, 51 * kBit);
  EXPECT_EQ(errors[0].flag_ns, (51 + 40) * kBit);
  EXPECT_EQ(errors[0].end_ns, 106 * kBit);
  // The transmitter's interface reports an ACK error in the ACK slot.
  const auto info = can::ErrorInfo::from_frame(errors[0].error_frame);
  EXPECT_NE(info.error_class & CAN_ERR_ACK, 0U);
  EXPECT_EQ(info.protocol_location, CAN_ERR_PROT_LOC_ACK);
  const auto frames = rig.rec.all<can::BenchFrameEvent>();
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(frames[1].frame.id, 0x200U);
  EXPECT_EQ(frames[1].sof_ns, 109 * kBit);
  EXPECT_EQ(frames[1].eof_ns, 157 * kBit);
  EXPECT_EQ(frames[1].errors, 1);
  EXPECT_EQ(frames[1].lost, 1);  // lost to 0x100 at SOF 0
  EXPECT_EQ(frames[2].sof_ns, 160 * kBit);
  // Receivers: REC +1 for the CRC error, -1 for each later frame they received.
  EXPECT_EQ(rig.node(0).error_status().rec, 0);
  EXPECT_EQ(rig.node(0).error_status().tec, 0);
  EXPECT_EQ(rig.node(1).error_status().tec, 7);  // +8, then -1 on success
}

TEST(BusFaults, BabblingNodeStarvesTheBusUntilStopped) {
  BusRig rig(3);
  rig.bus.set_babbling(2, data(0x000, {0xFF}));
  rig.sched.schedule_at(kMs, [&] { rig.node(0).submit(0, data(0x100)); });
  rig.sched.schedule_at(20 * kMs, [&] { rig.bus.stop_babbling(2); });
  rig.sched.run_until(30 * kMs);
  // A 1-byte frame is at most 55 + 10 = 65 bits = 520 us: from 1 ms to 20 ms at least
  // 19 ms / 520 us > 36 babbled frames while 0x100 waits.
  const auto frames = rig.rec.all<can::BenchFrameEvent>();
  ASSERT_GT(frames.size(), 36U);
  std::size_t i = 0;
  while (i < frames.size() && frames[i].frame.id == 0) ++i;
  ASSERT_LT(i, frames.size());
  // Every babbled frame back to back, then 0x100 only after the babbling stopped.
  for (std::size_t k = 1; k < i; ++k) {
    EXPECT_EQ(frames[k].sof_ns, frames[k - 1].sof_ns + frames[k - 1].bits * kBit);
  }
  EXPECT_EQ(frames[i].frame.id, 0x100U);
  EXPECT_GE(frames[i].sof_ns, 20 * kMs);
  EXPECT_GT(frames[i].lost, 36);
  EXPECT_EQ(i + 1, frames.size());
}

TEST(BusFaults, SilentNodeStillAcknowledges) {
  BusRig rig(2);
  int callbacks = 0;
  rig.node(1).on_rx([&](const RxMessage&) { ++callbacks; });
  rig.bus.set_silent(1, true);
  EXPECT_FALSE(rig.node(1).submit(0, data(0x200)));
  rig.node(0).submit(0, data(0x100));
  rig.sched.run_until(kMs);
  EXPECT_EQ(rig.bus.stats().frames, 1U);
  EXPECT_EQ(rig.bus.stats().errors, 0U);  // acknowledged by the silent node's controller
  EXPECT_EQ(callbacks, 0);
  EXPECT_EQ(rig.node(1).rx_pending(), 1);
}

TEST(BusFaults, ProbabilityRuleUsesTheRunsGenerator) {
  auto run = [](std::uint64_t seed) {
    BusRig rig(2, seed);
    auto& bus = rig.bus;
    FaultRule rule;
    rule.kind = ErrorKind::stuff;
    rule.id = 0x123;
    rule.probability = 0.25;
    bus.add_fault(rule);
    int sent = 0;
    auto& c = bus.controller(0);
    c.on_tx([&](const TxResult& r) {
      if (++sent < 1000) c.submit(0, r.frame);
    });
    c.submit(0, data(0x123, {1, 2, 3}));
    rig.sched.run_until(10'000 * kMs);
    return std::pair<std::uint64_t, std::uint64_t>(bus.stats().frames, bus.stats().errors);
  };
  const auto a = run(42);
  const auto b = run(42);
  const auto c = run(43);
  EXPECT_EQ(a.first, 1000U);
  EXPECT_EQ(a, b);
  // Each attempt fails with p = 0.25: errors / attempts near 0.25 (1000 frames; the
  // binomial standard deviation of the fraction is below 0.015).
  const double frac = static_cast<double>(a.second) / static_cast<double>(a.first + a.second);
  EXPECT_GT(frac, 0.20);
  EXPECT_LT(frac, 0.30);
  EXPECT_NE(a.second, c.second);
}

TEST(BusFaults, ClockDriftScalesLocalDurations) {
  BusRig rig(1);
  auto& c = rig.node(0);
  EXPECT_EQ(c.local_to_bus_ns(1'000'000'000), 1'000'000'000);
  rig.bus.set_clock_drift_ppm(0, 100.0);
  // Fast by 100 ppm: 1 s of its clock is 1e9 / (1 + 1e-4) = 999 900 009.999 ns.
  EXPECT_EQ(c.local_to_bus_ns(1'000'000'000), 999'900'010);
  rig.bus.set_clock_drift_ppm(0, -50.0);
  // Slow by 50 ppm: 10 ms / (1 - 5e-5) = 10 000 500.025 ns.
  EXPECT_EQ(c.local_to_bus_ns(10 * kMs), 10'000'500);
}

// A periodic message set on four nodes, two messages per node in their own buffers with
// TXP following the identifiers (so the chip never inverts priorities), 8 data bytes each.
struct PeriodicSet {
  struct Msg {
    std::uint32_t id;
    int node;
    int buffer;
    TimeNs period_ns;
    TimeNs offset_ns;
  };
  std::vector<Msg> msgs;
};

PeriodicSet make_set(std::mt19937_64& rng, bool synchronous) {
  const TimeNs periods[8] = {5 * kMs, 5 * kMs, 10 * kMs, 10 * kMs, 20 * kMs, 20 * kMs, 50 * kMs, 100 * kMs};
  PeriodicSet set;
  for (int i = 0; i < 8; ++i) {
    const TimeNs offset = synchronous ? 0 : std::uniform_int_distribution<TimeNs>(0, periods[i] - 1)(rng);
    set.msgs.push_back({static_cast<std::uint32_t>(0x100 + i), i % 4, i / 4, periods[i], offset});
  }
  return set;
}

// Runs the set for `duration`; returns the worst measured response time (queued -> EOF)
// per identifier and writes the bench trace to `trace` if given.
std::map<std::uint32_t, TimeNs> run_set(const PeriodicSet& set, std::mt19937_64& rng,
                                        TimeNs duration, std::ostream* trace,
                                        double fault_p = 0.0, int* misses = nullptr) {
  BusRig rig(4, rng);
  if (trace) rig.with_trace();
  auto& bus = rig.bus;
  auto& sched = rig.sched;
  if (fault_p > 0) {
    FaultRule rule;
    rule.kind = ErrorKind::bit;
    rule.probability = fault_p;
    bus.add_fault(rule);
  }
  int missed = 0;
  std::vector<std::shared_ptr<std::function<void(std::uint8_t)>>> tasks;  // alive for the run
  for (const auto& m : set.msgs) {
    auto task = std::make_shared<std::function<void(std::uint8_t)>>();
    *task = [&bus, &sched, &missed, m, weak = std::weak_ptr(task)](std::uint8_t counter) {
      auto& c = bus.controller(m.node);
      const std::uint8_t payload[8] = {counter, 0x55, 0xAA, 0, 0xFF, 0x0F, 0xF0, counter};
      // TXP: the lower identifier of the node's two gets the higher priority.
      if (!c.submit(m.buffer, can::Frame::make_data(m.id, payload), 3 - m.buffer)) ++missed;
      sched.schedule_after(c.local_to_bus_ns(m.period_ns), [weak, counter] {
        if (auto t = weak.lock()) (*t)(static_cast<std::uint8_t>(counter + 1));
      });
    };
    sched.schedule_at(m.offset_ns, [task] { (*task)(0); });
    tasks.push_back(task);
  }
  sched.run_until(duration);
  if (trace) *trace << rig.trace.str();
  if (misses) *misses = missed;
  std::map<std::uint32_t, TimeNs> worst;
  for (const auto& f : rig.rec.all<can::BenchFrameEvent>()) {
    worst[f.frame.id] = std::max(worst[f.frame.id], f.response_time_ns());
  }
  return worst;
}

TEST(BusRta, MeasuredWorstCaseResponseTimesStayWithinTheRevisedAnalysis) {
  std::mt19937_64 rng(2007);
  std::vector<analyzer::RtaMessage> rta_set;
  const PeriodicSet sync = make_set(rng, true);
  for (const auto& m : sync.msgs) {
    analyzer::RtaMessage r;
    r.id = m.id;
    r.data_bytes = 8;
    r.period_ns = static_cast<double>(m.period_ns);
    rta_set.push_back(r);
  }
  const analyzer::RtaReport report = analyzer::analyse(rta_set);
  ASSERT_TRUE(report.schedulable);
  // U = 1.08 ms x (2/5 + 2/10 + 2/20 + 1/50 + 1/100) = 0.79: a heavily loaded bus.
  EXPECT_NEAR(report.utilisation, 0.7884, 1e-3);
  // The synchronous release (the critical instant) and ten sets of random offsets.
  for (int run = 0; run < 11; ++run) {
    const PeriodicSet set = run == 0 ? sync : make_set(rng, false);
    int misses = -1;
    const auto worst = run_set(set, rng, 2'000 * kMs, nullptr, 0.0, &misses);
    EXPECT_EQ(misses, 0);
    ASSERT_EQ(worst.size(), 8U);
    for (const auto& [id, measured] : worst) {
      const analyzer::RtaResult* r = report.find(id);
      ASSERT_NE(r, nullptr);
      ASSERT_TRUE(r->response_ns.has_value());
      EXPECT_LE(measured, *r->response_ns) << "id 0x" << std::hex << id << " run " << run;
    }
    if (run == 0) {
      // At the critical instant the lowest-priority message waits for all seven others:
      // at least 7 frames of >= 112 bits (8 bytes, 1 stuff bit at the least) plus its own.
      EXPECT_GE(worst.at(0x107), 8 * 112 * kBit);
    }
  }
}

TEST(BusDeterminism, SameSeedGivesAByteIdenticalTrace) {
  auto trace_of = [](std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    const PeriodicSet set = make_set(rng, false);
    std::ostringstream out;
    run_set(set, rng, 500 * kMs, &out, 0.02);
    return out.str();
  };
  const std::string a = trace_of(11);
  const std::string b = trace_of(11);
  const std::string c = trace_of(12);
  EXPECT_GT(a.size(), 10'000U);
  EXPECT_NE(a.find("\nerror "), std::string::npos);  // the faults did fire
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // And the trace reads back, event for event.
  std::istringstream in(a);
  can::BenchTraceReader reader(in, "determinism");
  std::size_t events = 0;
  while (reader.next()) ++events;
  EXPECT_EQ(reader.bit_ns(), 8000);
  EXPECT_EQ(events + 1, static_cast<std::size_t>(std::count(a.begin(), a.end(), '\n')));
}

TEST(BusTrace, CandumpLogOfFramesAndErrorFrames) {
  BusRig rig(2);
  std::ostringstream log;
  CandumpTraceSink sink(log);
  rig.bus.add_sink(&sink);
  FaultRule rule;
  rule.kind = ErrorKind::bit;
  rule.max_hits = 1;
  rig.bus.add_fault(rule);
  rig.node(0).submit(0, data(0x100));
  rig.sched.run_until(kMs);
  // Bit error at IDE: the error ends at 35 bits = 280 us; the retransmission at SOF 38
  // bits ends its EOF at 38 + 48 = 86 bits = 688 us. Error frame: class PROT|BUSERROR|CNT
  // = 0x288 with CAN_ERR_FLAG; bytes: 00 00 (BIT0 0x08 | TX 0x80 = 0x88) (IDE = 0x05) 00 00 (TEC 08)
  // (REC 00).
  EXPECT_EQ(log.str(),
            "(0000000000.000280) can0 20000288#0000880500000800\n"
            "(0000000000.000688) can0 100#\n");
}

}  // namespace
}  // namespace hil::bench
