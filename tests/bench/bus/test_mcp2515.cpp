// MCP2515 model: which TX buffer the chip offers, priority inversion, abort, one-shot,
// acceptance filters, rollover and RX overflow. 125 kbit/s: 1 bit = 8000 ns.
// Frame lengths (SOF..intermission, DLC 0, stuff bits by an independent bit-level encoder
// and asserted below): 0x050 50 bits, 0x300 51, 0x301 50, 0x302 50, 0x100 51, 0x101 49,
// 0x102 51.
#include "bench/bus/virtual_bus.hpp"
#include "bus_rig.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "can/frame_length.hpp"

namespace hil::bench {
namespace {

constexpr TimeNs kBit = 8000;

can::Frame data(std::uint32_t id, std::vector<std::uint8_t> bytes = {}) {
  return can::Frame::make_data(id, bytes);
}

using testing::Recorder;

struct Bench {
  Scheduler sched;
  std::mt19937_64 rng{99};
  VirtualBus bus{sched, rng};
  Recorder rec;
  explicit Bench(int nodes, ControllerConfig config = {}) {
    for (int i = 0; i < nodes; ++i) bus.add_controller(config);
    bus.add_sink(&rec);
  }
  std::vector<std::uint32_t> ids() const {
    std::vector<std::uint32_t> out;
    for (const auto& f : rec.all<can::BenchFrameEvent>()) out.push_back(f.frame.id);
    return out;
  }
};

TEST(Mcp2515, LengthsUsedHere) {
  EXPECT_EQ(can::frame_bits_exact(data(0x050)), 50);
  EXPECT_EQ(can::frame_bits_exact(data(0x300)), 51);
  EXPECT_EQ(can::frame_bits_exact(data(0x301)), 50);
  EXPECT_EQ(can::frame_bits_exact(data(0x302)), 50);
  EXPECT_EQ(can::frame_bits_exact(data(0x100)), 51);
  EXPECT_EQ(can::frame_bits_exact(data(0x101)), 49);
  EXPECT_EQ(can::frame_bits_exact(data(0x102)), 51);
}

TEST(Mcp2515, OffersHighestTxpThenHighestBufferNumberNotLowestId) {
  Bench b(2);
  auto& c = b.bus.controller(0);
  // All loaded at t = 0. TXP: TXB0 = 1, TXB1 = 0, TXB2 = 1. Highest TXP is 1 in TXB0 and
  // TXB2; the higher buffer number, TXB2 (0x302), goes first, then TXB0 (0x050), then
  // TXB1 (0x301) - although 0x050 has the lowest identifier.
  ASSERT_TRUE(c.submit(0, data(0x050), 1));
  ASSERT_TRUE(c.submit(1, data(0x301), 0));
  ASSERT_TRUE(c.submit(2, data(0x302), 1));
  EXPECT_FALSE(c.submit(1, data(0x123)));  // TXB1 still pending
  EXPECT_EQ(c.submit_any(data(0x123)), -1);
  b.sched.run_until(1'000'000'000);
  EXPECT_EQ(b.ids(), (std::vector<std::uint32_t>{0x302, 0x050, 0x301}));
  const auto f = b.rec.all<can::BenchFrameEvent>();
  // SOFs back to back: 0, 50 bits (0x302), 50 + 50 = 100 bits (0x050).
  EXPECT_EQ(f[0].sof_ns, 0);
  EXPECT_EQ(f[1].sof_ns, 50 * kBit);
  EXPECT_EQ(f[2].sof_ns, 100 * kBit);
  // The chip offered one buffer at a time, alone on the bus: nothing lost arbitration.
  for (const auto& fr : f) EXPECT_EQ(fr.lost, 0);
}

// Node 0 has three low-priority frames (0x300-0x302) in its three buffers and a fourth,
// urgent one (0x050) waiting in firmware for a free buffer. Node 1 keeps a stream of
// medium-priority frames (0x100-0x102) in its buffers, refilled on every confirmation,
// for 20 frames. Node 0's buffered frames lose to every 0x10x frame, so 0x050 cannot
// even enter the controller until node 1 stops: priority inversion. Its response time
// (queued at 0) spans node 1's 20 frames, then 0x302, while its RTA bound would be a
// single blocking frame plus its own transmission.
TEST(Mcp2515, PriorityInversionWhenMessagesOutnumberBuffers) {
  Bench b(3);
  auto& a = b.bus.controller(0);
  auto& m = b.bus.controller(1);
  ASSERT_TRUE(a.submit(0, data(0x300)));
  ASSERT_TRUE(a.submit(1, data(0x301)));
  ASSERT_TRUE(a.submit(2, data(0x302)));
  bool urgent_loaded = false;
  TimeNs urgent_queued = -1;
  a.on_tx([&](const TxResult& r) {
    if (!urgent_loaded) {
      urgent_loaded = a.submit(r.buffer, data(0x050));
      urgent_queued = r.time_ns;
    }
  });
  int sent = 0;
  const std::uint32_t stream[3] = {0x100, 0x101, 0x102};
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(m.submit(i, data(stream[i])));
  m.on_tx([&](const TxResult& r) {
    if (++sent + 2 < 20) m.submit(r.buffer, r.frame);
  });
  b.sched.run_until(1'000'000'000);
  const auto ids = b.ids();
  ASSERT_EQ(ids.size(), 24U);
  for (int i = 0; i < 20; ++i) EXPECT_LT(ids[i], 0x200U) << i;
  // Then node 0: TXB2 (0x302, equal TXP, highest number) first, which frees TXB2 for
  // 0x050; 0x050 (now in TXB2, the highest number) beats TXB1's 0x301 and TXB0's 0x300.
  EXPECT_EQ(ids[20], 0x302U);
  EXPECT_EQ(ids[21], 0x050U);
  EXPECT_EQ(ids[22], 0x301U);
  EXPECT_EQ(ids[23], 0x300U);
  const auto f = b.rec.all<can::BenchFrameEvent>();
  // 0x302's lost rounds: one per frame of node 1 (20).
  EXPECT_EQ(f[20].lost, 20);
  EXPECT_EQ(f[21].queued_ns, urgent_queued);
  EXPECT_EQ(f[21].queued_ns, f[20].eof_ns);
  // 0x050 would have waited at most one frame had it had a buffer at t = 0; it waited
  // for all 20 frames of node 1 and 0x302.
  EXPECT_GT(f[21].eof_ns, 20 * 49 * kBit);
}

TEST(Mcp2515, AbortBeforeStartOfFrameButNotOnTheWire) {
  Bench b(2);
  auto& c = b.bus.controller(0);
  std::vector<TxResult> results;
  c.on_tx([&](const TxResult& r) { results.push_back(r); });
  ASSERT_TRUE(c.submit(0, data(0x100)));
  ASSERT_TRUE(c.submit(1, data(0x200)));
  // At 1 bit: the chip offered TXB1 (equal TXP, higher number) at SOF 0, so it is on the
  // wire and completes; TXB0 is aborted (ABTF) before it starts.
  b.sched.schedule_at(kBit, [&] { c.abort_all(); });
  b.sched.run_until(1'000'000'000);
  ASSERT_EQ(results.size(), 2U);
  EXPECT_EQ(results[0].buffer, 0);
  EXPECT_EQ(results[0].outcome, TxOutcome::aborted);
  EXPECT_EQ(results[0].time_ns, kBit);
  EXPECT_EQ(results[1].buffer, 1);
  EXPECT_EQ(results[1].outcome, TxOutcome::sent);
  EXPECT_EQ(b.ids(), (std::vector<std::uint32_t>{0x200}));
  EXPECT_EQ(b.rec.all<can::BenchDropEvent>().size(), 1U);
}

TEST(Mcp2515, OneShotGivesUpAfterLostArbitrationOrError) {
  Bench b(3);
  auto& hi = b.bus.controller(0);
  auto& lo = b.bus.controller(1);
  lo.set_one_shot(true);
  std::vector<TxResult> results;
  lo.on_tx([&](const TxResult& r) { results.push_back(r); });
  ASSERT_TRUE(hi.submit(0, data(0x100)));
  ASSERT_TRUE(lo.submit(0, data(0x200)));
  b.sched.run_until(1'000'000'000);
  ASSERT_EQ(results.size(), 1U);
  EXPECT_EQ(results[0].outcome, TxOutcome::one_shot_failed);
  // It lost at SOF 0; the loss is reported at the end of the winner's frame, 48 bits.
  EXPECT_EQ(results[0].time_ns, 48 * kBit);
  EXPECT_EQ(b.ids(), (std::vector<std::uint32_t>{0x100}));

  // An error ends a one-shot request too, with no retransmission.
  FaultRule rule;
  rule.kind = ErrorKind::form;
  rule.node = 1;
  b.bus.add_fault(rule);
  results.clear();
  ASSERT_TRUE(lo.submit(1, data(0x200)));
  b.sched.run_until(2'000'000'000);
  ASSERT_EQ(results.size(), 1U);
  EXPECT_EQ(results[0].outcome, TxOutcome::one_shot_failed);
  EXPECT_EQ(lo.error_status().tec, 8);
  EXPECT_EQ(b.bus.stats().errors, 1U);
}

TEST(Mcp2515, MasksAndFiltersChooseTheBuffer) {
  Bench b(2);
  auto& rx = b.bus.controller(1);
  RxConfig cfg;
  cfg.accept_all = {false, false};
  cfg.rollover = false;
  cfg.masks = {std_mask(0x7FF), std_mask(0x7F0)};  // RXB0 exact, RXB1 ignores 4 low bits
  cfg.filters[0] = std_filter(0x123);
  cfg.filters[1] = std_filter(0x124);
  cfg.filters[2] = std_filter(0x200);  // 0x200..0x20F
  cfg.filters[3] = std_filter(0x200);
  cfg.filters[4] = std_filter(0x200);
  cfg.filters[5] = ext_filter(0x1234567);
  rx.configure_rx(cfg);
  std::vector<RxMessage> got;
  rx.on_rx([&](const RxMessage& m) { got.push_back(m); });
  auto& tx = b.bus.controller(0);
  for (std::uint32_t id : {0x124U, 0x125U, 0x20AU, 0x300U}) {
    tx.submit(0, data(id));
    b.sched.run_until(b.sched.now() + 10'000'000);
  }
  tx.submit(0, can::Frame::make_data(0x1234567, {}, true));
  b.sched.run_until(b.sched.now() + 10'000'000);
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(got[0].frame.id, 0x124U);
  EXPECT_EQ(got[0].rx_buffer, 0);
  EXPECT_EQ(got[0].filter_hit, 1);
  EXPECT_EQ(got[1].frame.id, 0x20AU);
  EXPECT_EQ(got[1].rx_buffer, 1);
  EXPECT_EQ(got[1].filter_hit, 2);
  EXPECT_EQ(got[2].frame.id, 0x1234567U);
  EXPECT_EQ(got[2].filter_hit, 5);
}

// Node 0 sends three frames back to back: 0x100 (EOF 48 bits), 0x101 (SOF 51, EOF
// 51 + 46 = 97 bits), 0x102 (SOF 51 + 49 = 100, EOF 148 bits). Node 1 polls: it reads
// once, at 130 bits, with a host read latency of 40 bits (the SPI transfer).
//   With rollover: 0x100 -> RXB0, 0x101 -> RXB1 (rolled over), 0x102 at 148 bits: the
//   read of RXB0 (the older) started at 130 and completes at 170 > 148: both full:
//   lost, RX1OVR.
//   Without rollover: 0x101 finds RXB0 full: lost (RX0OVR); 0x102 too.
TEST(Mcp2515, RolloverAndOverflowWithHostReadLatency) {
  for (bool rollover : {true, false}) {
    ControllerConfig cfg;
    cfg.host_read_latency_ns = 40 * kBit;
    Bench b(2, cfg);
    auto& rx = b.bus.controller(1);
    RxConfig rc;
    rc.rollover = rollover;
    rx.configure_rx(rc);
    auto& tx = b.bus.controller(0);
    // TXP decides the order: 0x100 first (TXP 3), then 0x101 (2), then 0x102 (1).
    tx.submit(0, data(0x100), 3);
    tx.submit(1, data(0x101), 2);
    tx.submit(2, data(0x102), 1);
    std::optional<RxMessage> first;
    b.sched.schedule_at(130 * kBit, [&] { first = rx.read(); });
    b.sched.run_until(1'000'000'000);
    ASSERT_TRUE(first.has_value());
    EXPECT_EQ(first->frame.id, 0x100U);
    EXPECT_EQ(first->eof_ns, 48 * kBit);
    const auto over = b.rec.all<can::BenchOverflowEvent>();
    const ErrorStatus st = rx.error_status();
    if (rollover) {
      ASSERT_EQ(over.size(), 1U);
      EXPECT_EQ(over[0].frame.id, 0x102U);
      EXPECT_EQ(over[0].time_ns, 148 * kBit);
      EXPECT_EQ(st.eflg & kEflgRx1ovr, kEflgRx1ovr);
      const auto second = rx.read();
      ASSERT_TRUE(second.has_value());
      EXPECT_EQ(second->frame.id, 0x101U);
      EXPECT_EQ(second->rx_buffer, 1);
    } else {
      ASSERT_EQ(over.size(), 2U);
      EXPECT_EQ(over[0].frame.id, 0x101U);
      EXPECT_EQ(st.eflg & kEflgRx0ovr, kEflgRx0ovr);
      EXPECT_FALSE(rx.read().has_value());
    }
    EXPECT_EQ(rx.interrupt_flags() & kIntErr, kIntErr);
    rx.clear_interrupt_flags(kIntErr);
    EXPECT_EQ(rx.error_status().eflg & (kEflgRx0ovr | kEflgRx1ovr), 0);
  }
}

// The same three frames with an interrupt service routine that reads each frame
// 40 bits after its end of frame: RXB0 is busy 48..88 bits, so 0x101 (EOF 97) finds it
// free again: no rollover, no loss. With 60 bits: RXB0 busy until 108, 0x101 rolls over
// into RXB1 (busy until 157), 0x102 at 148 finds RXB0 free (108): nothing lost either.
TEST(Mcp2515, InterruptServiceRoutineReadsAfterTheLatency) {
  for (TimeNs latency_bits : {40, 60}) {
    ControllerConfig cfg;
    cfg.host_read_latency_ns = latency_bits * kBit;
    Bench b(2, cfg);
    auto& rx = b.bus.controller(1);
    std::vector<std::pair<TimeNs, int>> got;  // read time, buffer
    rx.on_rx([&](const RxMessage& m) { got.emplace_back(b.sched.now(), m.rx_buffer); });
    auto& tx = b.bus.controller(0);
    tx.submit(0, data(0x100), 3);
    tx.submit(1, data(0x101), 2);
    tx.submit(2, data(0x102), 1);
    b.sched.run_until(1'000'000'000);
    ASSERT_EQ(got.size(), 3U);
    EXPECT_EQ(got[0], (std::pair<TimeNs, int>{(48 + latency_bits) * kBit, 0}));
    EXPECT_EQ(got[1], (std::pair<TimeNs, int>{(97 + latency_bits) * kBit, latency_bits == 40 ? 0 : 1}));
    EXPECT_EQ(got[2], (std::pair<TimeNs, int>{(148 + latency_bits) * kBit, 0}));
    EXPECT_EQ(rx.rx_overflows(), 0U);
  }
}

// The ISR is handed a frame at its end only while it has no read latency and no interrupt
// callback beside it, whichever order they are set in; otherwise the read comes
// `latency` later, after the interrupt. 0x100 ends at 48 bits, 0x101 at 97, 0x102 at 148.
TEST(Mcp2515, TheIsrIsCalledAtOnceOnlyWithNoLatencyAndNoInterruptCallback) {
  Bench b(2);
  auto& rx = b.bus.controller(1);
  std::vector<TimeNs> read_at;
  std::vector<TimeNs> irq_at;
  rx.on_rx([&](const RxMessage&) { read_at.push_back(b.sched.now()); });
  auto& tx = b.bus.controller(0);
  tx.on_tx([&](const TxResult& done) {
    if (done.frame.id == 0x100) rx.set_host_read_latency_ns(10 * kBit);  // set after on_rx
    if (done.frame.id == 0x101) {
      rx.set_host_read_latency_ns(0);
      rx.on_rx_interrupt([&] { irq_at.push_back(b.sched.now()); });
    }
  });
  tx.submit(0, data(0x100), 3);
  tx.submit(1, data(0x101), 2);
  tx.submit(2, data(0x102), 1);
  b.sched.run_until(1'000'000'000);
  // Receivers get a frame before its sender's confirmation, so each setting above takes
  // effect from the next frame on.
  EXPECT_EQ(read_at, (std::vector<TimeNs>{48 * kBit, (97 + 10) * kBit, 148 * kBit}));
  EXPECT_EQ(irq_at, (std::vector<TimeNs>{148 * kBit}));
  EXPECT_EQ(rx.rx_pending(), 0);
  EXPECT_EQ(rx.interrupt_flags() & (kIntRx0 | kIntRx1), 0);
}

TEST(Mcp2515, ErrorFlagRegister) {
  Bench b(3);
  FaultRule rule;
  rule.kind = ErrorKind::bit;
  rule.node = 0;
  rule.max_hits = 12;  // TEC 96: warning, not passive
  b.bus.add_fault(rule);
  b.bus.controller(0).submit(0, data(0x100));
  b.sched.run_until(1'000'000'000);
  // 12 errors (+96), then the frame succeeds (-1): TEC 95, below the warning limit again.
  const ErrorStatus s = b.bus.controller(0).error_status();
  EXPECT_EQ(s.tec, 95);
  EXPECT_EQ(s.state, can::ControllerState::error_active);
  EXPECT_EQ(s.eflg, 0);
  const auto states = b.rec.all<can::BenchStateEvent>();
  ASSERT_EQ(states.size(), 2U);
  EXPECT_EQ(states[0].to, can::ControllerState::error_warning);
  EXPECT_EQ(states[1].to, can::ControllerState::error_active);
  EXPECT_EQ(states[1].error_frame.data[1], CAN_ERR_CRTL_ACTIVE);
}

TEST(Mcp2515, TheReportedResultStaysIntactWhileItsCallbackReloadsTheBuffer) {
  // on_tx reads the record the controller keeps for the request; frames loaded into the
  // same buffer from inside the callback, and a report nested in it (an abort), must
  // neither change what the callback is reading nor what the next report says.
  Bench b(2);
  auto& c = b.bus.controller(0);
  ASSERT_TRUE(c.submit(0, data(0x123, {1, 2, 3})));
  std::vector<TxResult> seen;  // copies, in the order the callbacks ran
  std::vector<std::uint32_t> seen_after;  // r.frame.id read again at the callback's end
  bool first = true;
  c.on_tx([&](const TxResult& r) {
    seen.push_back(r);
    if (first) {
      first = false;
      ASSERT_TRUE(c.submit(0, data(0x200, {9})));
      c.abort(0);  // a nested report: 0x200 aborted
      ASSERT_TRUE(c.submit(0, data(0x201, {8, 7})));
    }
    seen_after.push_back(r.frame.id);
  });
  b.sched.run_until(1'000'000'000);
  ASSERT_EQ(seen.size(), 3U);
  EXPECT_EQ(seen[0].frame.id, 0x123U);
  EXPECT_EQ(seen[0].outcome, TxOutcome::sent);
  EXPECT_EQ(seen[1].frame.id, 0x200U);
  EXPECT_EQ(seen[1].outcome, TxOutcome::aborted);
  EXPECT_EQ(seen[2].frame.id, 0x201U);
  EXPECT_EQ(seen[2].outcome, TxOutcome::sent);
  EXPECT_EQ(seen[2].frame.payload().size(), 2U);
  // The first callback still read its own frame after loading two others.
  EXPECT_EQ(seen_after, (std::vector<std::uint32_t>{0x200U, 0x123U, 0x201U}));
  EXPECT_EQ(seen[0].buffer, 0);
  EXPECT_EQ(seen[0].time_ns, seen[0].queued_ns + (can::frame_bits_exact(data(0x123, {1, 2, 3})) - 3) * kBit);
}

}  // namespace
}  // namespace hil::bench
