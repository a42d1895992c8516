// Virtual bus: arbitration order and exact times in hand-built scenarios at 125 kbit/s
// (1 bit = 8000 ns). Frame lengths (SOF..intermission) used below, each = stuffed bits
// SOF..CRC + 13 (CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 intermission):
//   0x100 data DLC 0:   34 unstuffed bits SOF..CRC (1+11+1+1+1+4+15) + 4 stuff = 38 -> 51
//   0x200 data DLC 0:   34 + 4 stuff = 38 -> 51
//   0x100 remote DLC 0: 34 + 2 stuff = 36 -> 49
//   0x7FF data DLC 0:   34 + 3 stuff = 37 -> 50
//   0x04000000 extended (base 0x100) data DLC 0: 54 + 6 stuff = 60 -> 73
// (stuff counts from can::encode_frame, cross-checked with an independent bit-level
// encoder in Python while writing these tests; the tests assert them too.)
#include "bench/bus/virtual_bus.hpp"
#include "bus_rig.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <climits>
#include <optional>
#include <random>
#include <vector>

#include "can/bitstuff.hpp"
#include "can/frame_length.hpp"

namespace hil::bench {
namespace {

constexpr TimeNs kBit = 8000;

can::Frame data(std::uint32_t id, std::vector<std::uint8_t> bytes = {}, bool ext = false) {
  return can::Frame::make_data(id, bytes, ext);
}

// The rig of these tests: its generator seeded with 12345.
struct Bench : testing::BusRig {
  explicit Bench(int nodes) : BusRig(nodes, 12345) {}
};

TEST(Bus, FrameLengthsUsedInTheseTests) {
  EXPECT_EQ(can::frame_bits_exact(data(0x100)), 51);
  EXPECT_EQ(can::frame_bits_exact(data(0x200)), 51);
  EXPECT_EQ(can::frame_bits_exact(can::Frame::make_remote(0x100)), 49);
  EXPECT_EQ(can::frame_bits_exact(data(0x7FF)), 50);
  EXPECT_EQ(can::frame_bits_exact(data(0x100 << 18, {}, true)), 73);
}

TEST(Bus, BitTimeFollowsTheBitrate) {
  Scheduler s;
  std::mt19937_64 rng{1};
  EXPECT_EQ(VirtualBus(s, rng).bit_ns(), 8000);
  EXPECT_EQ(VirtualBus(s, rng, BusConfig{500000}).bit_ns(), 2000);
  EXPECT_THROW(VirtualBus(s, rng, BusConfig{0}), std::invalid_argument);
}

TEST(Bus, LowestIdentifierWinsThenDataBeforeRemoteThenStandardBeforeExtended) {
  Bench b(5);
  // All queued at t = 0, in an order unrelated to priority.
  ASSERT_TRUE(b.bus.controller(0).submit(0, data(0x200)));
  ASSERT_TRUE(b.bus.controller(1).submit(0, data(0x100 << 18, {}, true)));  // base ID 0x100, extended
  ASSERT_TRUE(b.bus.controller(2).submit(0, can::Frame::make_remote(0x100)));
  ASSERT_TRUE(b.bus.controller(3).submit(0, data(0x100)));
  ASSERT_TRUE(b.bus.controller(4).submit(0, data(0x7FF)));
  b.sched.run_until(1'000'000'000);
  const auto f = b.rec.frames();
  ASSERT_EQ(f.size(), 5U);
  // Order: 0x100 data (RTR dominant) < 0x100 remote (RTR recessive, IDE dominant)
  //        < 0x100 extended (SRR recessive, IDE recessive) < 0x200 < 0x7FF.
  EXPECT_EQ(f[0].node, 3);
  EXPECT_EQ(f[1].node, 2);
  EXPECT_EQ(f[2].node, 1);
  EXPECT_EQ(f[3].node, 0);
  EXPECT_EQ(f[4].node, 4);
  // Back to back: each SOF is the previous SOF + its length; EOF = SOF + (length-3) bits.
  // SOF 0; 0x100 data 51 bits -> EOF 48*8000 = 384000
  EXPECT_EQ(f[0].sof_ns, 0);
  EXPECT_EQ(f[0].eof_ns, 384000);
  // SOF 51*8000 = 408000; remote 49 bits -> EOF 408000 + 46*8000 = 776000
  EXPECT_EQ(f[1].sof_ns, 408000);
  EXPECT_EQ(f[1].eof_ns, 776000);
  // SOF 408000 + 49*8000 = 800000; extended 73 bits -> EOF 800000 + 70*8000 = 1360000
  EXPECT_EQ(f[2].sof_ns, 800000);
  EXPECT_EQ(f[2].eof_ns, 1360000);
  // SOF 800000 + 73*8000 = 1384000; 0x200 51 bits -> EOF 1384000 + 384000 = 1768000
  EXPECT_EQ(f[3].sof_ns, 1384000);
  EXPECT_EQ(f[3].eof_ns, 1768000);
  // SOF 1384000 + 408000 = 1792000; 0x7FF 50 bits -> EOF 1792000 + 47*8000 = 2168000
  EXPECT_EQ(f[4].sof_ns, 1792000);
  EXPECT_EQ(f[4].eof_ns, 2168000);
  // Rounds lost: each frame lost one round to every frame ahead of it.
  EXPECT_EQ(f[0].lost, 0);
  EXPECT_EQ(f[1].lost, 1);
  EXPECT_EQ(f[2].lost, 2);
  EXPECT_EQ(f[3].lost, 3);
  EXPECT_EQ(f[4].lost, 4);
  for (const auto& fr : f) EXPECT_EQ(fr.queued_ns, 0);
}

TEST(Bus, ReceiversGetTheFrameAtEndOfFrameAndTheSenderIsConfirmed) {
  Bench b(3);
  std::vector<std::pair<int, TimeNs>> rx;
  std::vector<TxResult> tx;
  for (int i = 0; i < 3; ++i) {
    b.bus.controller(i).on_rx([&rx, i](const RxMessage& m) { rx.emplace_back(i, m.eof_ns); });
  }
  b.bus.controller(0).on_tx([&](const TxResult& r) { tx.push_back(r); });
  b.sched.schedule_at(10000, [&] { b.bus.controller(0).submit(1, data(0x123, {0x11, 0x22})); });
  b.sched.run_until(1'000'000'000);
  // 0x123 with 2 bytes: 34 + 16 = 50 unstuffed + 2 stuff = 52 -> 65 bits;
  // SOF at the request (bus idle) 10000, EOF 10000 + 62*8000 = 506000.
  ASSERT_EQ(can::frame_bits_exact(data(0x123, {0x11, 0x22})), 65);
  ASSERT_EQ(rx.size(), 2U);  // nodes 1 and 2, not the sender
  EXPECT_EQ(rx[0], (std::pair<int, TimeNs>{1, 506000}));
  EXPECT_EQ(rx[1], (std::pair<int, TimeNs>{2, 506000}));
  ASSERT_EQ(tx.size(), 1U);
  EXPECT_EQ(tx[0].buffer, 1);
  EXPECT_EQ(tx[0].outcome, TxOutcome::sent);
  EXPECT_EQ(tx[0].time_ns, 506000);
  EXPECT_EQ(b.bus.controller(0).interrupt_flags() & kIntTx1, kIntTx1);
}

TEST(Bus, ARequestAfterStartOfFrameWaitsForTheNextIdle) {
  Bench b(2);
  b.bus.controller(0).submit(0, data(0x200));
  // 0x100 requested 1 bit after the SOF of 0x200: it cannot join; SOF at 51*8000.
  b.sched.schedule_at(8000, [&] { b.bus.controller(1).submit(0, data(0x100)); });
  b.sched.run_until(1'000'000'000);
  const auto f = b.rec.frames();
  ASSERT_EQ(f.size(), 2U);
  EXPECT_EQ(f[0].frame.id, 0x200U);
  EXPECT_EQ(f[1].frame.id, 0x100U);
  EXPECT_EQ(f[1].sof_ns, 408000);
  EXPECT_EQ(f[1].lost, 0);  // it never met 0x200 in an arbitration
  EXPECT_EQ(f[1].arbitration_latency_ns(), 400000);
}

TEST(Bus, ARequestDuringIntermissionJoinsTheNextArbitration) {
  Bench b(3);
  b.bus.controller(0).submit(0, data(0x200));
  b.bus.controller(1).submit(0, data(0x300));
  // During the first frame's intermission (EOF 384000 .. idle 408000) node 2 asks for 0x100.
  b.sched.schedule_at(400000, [&] { b.bus.controller(2).submit(0, data(0x100)); });
  b.sched.run_until(1'000'000'000);
  const auto f = b.rec.frames();
  ASSERT_EQ(f.size(), 3U);
  EXPECT_EQ(f[1].frame.id, 0x100U);
  EXPECT_EQ(f[1].sof_ns, 408000);
  EXPECT_EQ(f[2].frame.id, 0x300U);
  EXPECT_EQ(f[2].lost, 2);
}

// Arbitration against a plain reference scan. Random seeded requests (identifiers from a
// small range, so equal fields on different nodes occur; standard, extended and remote;
// random TXP), aborts, one-shot mode switched on and off, on 12 controllers at 1 Mbit/s.
// The reference keeps every request's life (queued, ended by its TX callback) and, for
// each frame at its end, looks at every buffer of every node as it was at the frame's
// SOF: each node offers its request of highest TXP, then highest buffer; the lowest
// arbitration field wins, then the lowest index. Each other offer lost a round, and a
// one-shot node's loser fails at that frame's end. Checked: the winner and its buffer,
// its lost rounds, every one-shot failure, and at random moments tx_pending() and
// lost_rounds() of every buffer.
struct RefRequest {
  int node = 0;
  int buffer = 0;
  int txp = 0;
  std::uint64_t key = 0;
  TimeNs queued_ns = 0;
  TimeNs ended_ns = INT64_MAX;
  TxOutcome outcome = TxOutcome::sent;
  int lost = 0;
};

struct ReferenceScan : BusTraceSink {
  static constexpr int kNodes = 12;
  VirtualBus* bus = nullptr;
  std::vector<RefRequest> requests;
  std::array<std::array<int, kTxBufferCount>, kNodes> current{};  // request of each buffer, -1 none
  std::array<bool, kNodes> one_shot{};
  std::int64_t rounds = 0;
  std::int64_t one_shot_failures = 0;
  std::int64_t checked_failures = 0;

  ReferenceScan() {
    for (auto& n : current) n.fill(-1);
  }
  bool pending(int node, int buffer) const {
    const int r = current[static_cast<std::size_t>(node)][static_cast<std::size_t>(buffer)];
    return r >= 0 && requests[static_cast<std::size_t>(r)].ended_ns == INT64_MAX;
  }
  // The node's offer at `t`: pending then, highest TXP, then highest buffer.
  int offer_at(int node, TimeNs t) const {
    int best = -1;
    for (std::size_t i = 0; i < requests.size(); ++i) {
      const RefRequest& r = requests[i];
      if (r.node != node || r.queued_ns > t || r.ended_ns <= t) continue;
      if (best < 0 || r.txp > requests[static_cast<std::size_t>(best)].txp ||
          (r.txp == requests[static_cast<std::size_t>(best)].txp &&
           r.buffer > requests[static_cast<std::size_t>(best)].buffer)) {
        best = static_cast<int>(i);
      }
    }
    return best;
  }
  void on_event(const can::BenchEvent& e) override {
    const auto* f = std::get_if<can::BenchFrameEvent>(&e);
    ASSERT_EQ(std::get_if<can::BenchErrorEvent>(&e), nullptr) << "no errors in this test";
    if (f == nullptr) return;
    ++rounds;
    std::array<int, kNodes> offers{};
    int winner = -1;
    for (int n = 0; n < kNodes; ++n) {
      offers[static_cast<std::size_t>(n)] = offer_at(n, f->sof_ns);
      const int o = offers[static_cast<std::size_t>(n)];
      if (o >= 0 && (winner < 0 || requests[static_cast<std::size_t>(o)].key <
                                       requests[static_cast<std::size_t>(winner)].key)) {
        winner = o;
      }
    }
    ASSERT_GE(winner, 0) << "a frame with nothing pending at its SOF " << f->sof_ns;
    const RefRequest& w = requests[static_cast<std::size_t>(winner)];
    ASSERT_EQ(f->node, w.node) << "SOF " << f->sof_ns;
    ASSERT_EQ(f->buffer, w.buffer) << "SOF " << f->sof_ns;
    EXPECT_EQ(f->queued_ns, w.queued_ns);
    EXPECT_EQ(f->lost, w.lost) << "SOF " << f->sof_ns << " node " << w.node;
    for (int n = 0; n < kNodes; ++n) {
      const int o = offers[static_cast<std::size_t>(n)];
      if (o < 0 || o == winner) continue;
      RefRequest& r = requests[static_cast<std::size_t>(o)];
      // Gone while this frame was on the wire (aborted): that round is not its.
      if (r.ended_ns < f->eof_ns) continue;
      const bool failed_now = r.outcome == TxOutcome::one_shot_failed && r.ended_ns == f->eof_ns;
      if (r.ended_ns != INT64_MAX && !failed_now) continue;
      ++r.lost;
      if (one_shot[static_cast<std::size_t>(n)]) {
        EXPECT_TRUE(failed_now) << "one-shot loser of node " << n << " at " << f->eof_ns;
        ++checked_failures;
      } else {
        EXPECT_EQ(r.ended_ns, INT64_MAX) << "node " << n << " at " << f->eof_ns;
      }
    }
  }
};

TEST(BusArbitration, WinnerAndLostRoundsMatchAPlainScanOnRandomQueuesAndAborts) {
  constexpr int kNodes = ReferenceScan::kNodes;
  for (const std::uint64_t seed : {1U, 2U, 3U, 4U}) {
    testing::BusRig rig(kNodes, seed, BusConfig{1000000});
    ReferenceScan ref;
    ref.bus = &rig.bus;
    rig.bus.add_sink(&ref);
    std::mt19937_64 ops(seed * 7919U);  // the test's own draws, apart from the bus's
    for (int n = 0; n < kNodes; ++n) {
      rig.node(n).on_tx([&ref, n](const TxResult& r) {
        const int i = ref.current[static_cast<std::size_t>(n)][static_cast<std::size_t>(r.buffer)];
        ASSERT_GE(i, 0);
        RefRequest& q = ref.requests[static_cast<std::size_t>(i)];
        ASSERT_EQ(q.ended_ns, INT64_MAX);
        q.ended_ns = r.time_ns;
        q.outcome = r.outcome;
        if (r.outcome == TxOutcome::one_shot_failed) ++ref.one_shot_failures;
      });
      if (n % 4 == 3) {
        rig.node(n).set_one_shot(true);
        ref.one_shot[static_cast<std::size_t>(n)] = true;
      }
    }
    TimeNs t = 0;
    for (int step = 0; step < 6000; ++step) {
      t += static_cast<TimeNs>(ops() % 40000) + 1;  // 1 ns .. 40 us apart
      const int node = static_cast<int>(ops() % kNodes);
      const int buffer = static_cast<int>(ops() % kTxBufferCount);
      const unsigned what = static_cast<unsigned>(ops() % 16);
      const std::uint32_t id = 0x120 + static_cast<std::uint32_t>(ops() % 24);
      const int txp = static_cast<int>(ops() % 4);
      const unsigned form = static_cast<unsigned>(ops() % 5);
      rig.sched.schedule_at(t, [&rig, &ref, node, buffer, what, id, txp, form] {
        Mcp2515& c = rig.node(node);
        for (int n = 0; n < kNodes; ++n) {
          for (int b = 0; b < kTxBufferCount; ++b) {
            ASSERT_EQ(rig.node(n).tx_pending(b), ref.pending(n, b)) << "node " << n << " buffer " << b;
            const int i = ref.current[static_cast<std::size_t>(n)][static_cast<std::size_t>(b)];
            if (ref.pending(n, b)) {
              EXPECT_EQ(rig.node(n).lost_rounds(b), ref.requests[static_cast<std::size_t>(i)].lost)
                  << "node " << n << " buffer " << b << " at " << rig.sched.now();
            }
          }
        }
        if (what < 10) {
          const std::uint8_t payload[2] = {static_cast<std::uint8_t>(node), static_cast<std::uint8_t>(buffer)};
          can::Frame f = form == 0   ? can::Frame::make_remote(id)
                         : form == 1 ? can::Frame::make_data(id << 18, payload, true)
                                     : can::Frame::make_data(id, payload);
          const bool free = !ref.pending(node, buffer);
          ASSERT_EQ(c.submit(buffer, f, txp), free);
          if (!free) return;
          RefRequest r;
          r.node = node;
          r.buffer = buffer;
          r.txp = txp;
          r.key = arbitration_key(f) << 8 | static_cast<std::uint64_t>(node);  // then the lower index
          r.queued_ns = rig.sched.now();
          ref.requests.push_back(r);
          ref.current[static_cast<std::size_t>(node)][static_cast<std::size_t>(buffer)] =
              static_cast<int>(ref.requests.size()) - 1;
        } else if (what < 15) {
          c.abort(buffer);  // on the wire it stays; the TX callback tells
        } else {
          const bool on = !ref.one_shot[static_cast<std::size_t>(node)];
          c.set_one_shot(on);
          ref.one_shot[static_cast<std::size_t>(node)] = on;
        }
      });
    }
    rig.sched.run_until(t + 1'000'000'000);
    for (int n = 0; n < kNodes; ++n) {
      for (int b = 0; b < kTxBufferCount; ++b) EXPECT_FALSE(ref.pending(n, b));
    }
    EXPECT_EQ(static_cast<std::uint64_t>(ref.rounds), rig.bus.stats().frames);
    EXPECT_GT(ref.rounds, 1500) << "seed " << seed;
    // Every one-shot failure was a loser the reference expected, and there were many.
    EXPECT_EQ(ref.one_shot_failures, ref.checked_failures) << "seed " << seed;
    EXPECT_GT(ref.checked_failures, 100) << "seed " << seed;
  }
}

// ---- arbitration against the wire's rule ----

// The arbitration field as the wire sends it, from the bit-by-bit encoder: SOF, identifier,
// SRR/RTR, IDE and, for an extended frame, the extension and RTR; stuff bits left out (up
// to the first bit where two frames differ their stuff bits are the same, so they decide
// nothing). `format_bits` false leaves out SRR/RTR and IDE, a reference that is wrong.
std::vector<std::uint8_t> wire_arbitration(const can::Frame& f, bool format_bits = true) {
  using can::FrameField;
  const can::EncodedFrame enc = can::encode_frame(f);
  std::vector<std::uint8_t> bits;
  for (int i = 0; i < enc.stuffed_size; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (enc.is_stuff_bit[k]) continue;
    const FrameField field = enc.fields[k];
    const bool format = field == FrameField::srr || field == FrameField::rtr || field == FrameField::ide;
    if (field == FrameField::sof || field == FrameField::identifier || field == FrameField::identifier_ext ||
        (format && format_bits)) {
      bits.push_back(enc.bits[k]);
    }
    if (field == FrameField::reserved || field == FrameField::dlc) break;
  }
  return bits;
}

// The plain rule: at the first bit where the offers differ a dominant (0) bit wins; equal
// fields would collide on the wire, and the model lets the lower index win. Returns the
// position in `offers` of the winner.
std::size_t plain_winner(const std::vector<std::pair<int, can::Frame>>& offers, bool format_bits) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < offers.size(); ++i) {
    const auto a = wire_arbitration(offers[i].second, format_bits);
    const auto b = wire_arbitration(offers[best].second, format_bits);
    const bool lower = std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end());
    const bool equal = a == b;
    if (lower || (equal && offers[i].first < offers[best].first)) best = i;
  }
  return best;
}

// Rounds of random offers made at one instant on an idle bus of 24 controllers, 1 to 20 at
// a time (so the contender tree works from its list of few offers and from its inner
// entries): base identifiers from a few values that differ in their last bits only, the
// same base as standard or extended frame, data or remote, and equal fields on two nodes.
// Every frame the bus sends must be the plain rule's winner among the offers still
// pending, and each must have lost one round to each frame ahead of it. Returns the number
// of frames where the bus and the rule (with or without the format bits) disagreed.
struct WireRounds {
  int frames = 0;
  int disagreements = 0;
};
WireRounds compare_with_the_wire(bool format_bits) {
  constexpr int kNodes = 24;
  WireRounds out;
  testing::BusRig rig(kNodes, 77, BusConfig{500000});
  std::mt19937_64 ops(4242);  // the test's own draws, apart from the bus's
  TimeNs t = 0;
  for (int round = 0; round < 400; ++round) {
    static constexpr int kCounts[] = {1, 2, 2, 3, 3, 4, 5, 6, 8, 12, 20};
    const int count = kCounts[ops() % std::size(kCounts)];
    std::vector<int> nodes(kNodes);
    for (int i = 0; i < kNodes; ++i) nodes[static_cast<std::size_t>(i)] = i;
    std::shuffle(nodes.begin(), nodes.end(), ops);
    std::vector<std::pair<int, can::Frame>> offers;
    for (int k = 0; k < count; ++k) {
      const std::uint32_t base = 0x3A0 + static_cast<std::uint32_t>(ops() % 4);  // a shared prefix
      const bool extended = ops() % 3 == 0;
      const bool remote = ops() % 4 == 0;
      const std::uint32_t id = extended ? (base << 18) | static_cast<std::uint32_t>(ops() % 3) : base;
      const std::uint8_t payload[1] = {static_cast<std::uint8_t>(ops())};
      const can::Frame f = remote ? can::Frame::make_remote(id, 1, extended) : can::Frame::make_data(id, payload, extended);
      offers.emplace_back(nodes[static_cast<std::size_t>(k)], f);
      if (k > 0 && ops() % 4 == 0) offers.back().second = offers[0].second;  // the same field twice
    }
    rig.rec.events.clear();
    rig.sched.schedule_at(t, [&rig, &offers] {
      for (const auto& [node, frame] : offers) EXPECT_TRUE(rig.node(node).submit(0, frame));
    });
    t += 5'000'000;  // far more than 20 frames at 500 kbit/s
    rig.sched.run_until(t);
    const auto sent = rig.rec.frames();
    EXPECT_EQ(sent.size(), offers.size()) << "round " << round;
    auto pending = offers;
    for (std::size_t i = 0; i < sent.size() && !pending.empty(); ++i) {
      const std::size_t w = plain_winner(pending, format_bits);
      ++out.frames;
      if (sent[i].node != pending[w].first || sent[i].frame.id != pending[w].second.id ||
          sent[i].frame.extended != pending[w].second.extended || sent[i].frame.kind != pending[w].second.kind) {
        ++out.disagreements;
      }
      EXPECT_EQ(sent[i].lost, static_cast<int>(i)) << "round " << round << ", frame " << i;
      pending.erase(std::find_if(pending.begin(), pending.end(),
                                 [&](const auto& o) { return o.first == sent[i].node; }));
    }
  }
  return out;
}

TEST(BusArbitration, EveryFrameSentIsTheWinnerOfTheWiresBitByBitRuleAmongFewAndManyOffers) {
  const WireRounds r = compare_with_the_wire(true);
  EXPECT_EQ(r.disagreements, 0);
  EXPECT_GT(r.frames, 1500);
}

TEST(BusArbitration, AWireRuleBlindToSrrRtrAndIdeDisagreesWithTheBus) {
  // The same rounds against a rule that compares identifiers only: standard against
  // extended and data against remote at equal bases are where it must go wrong.
  const WireRounds r = compare_with_the_wire(false);
  EXPECT_GT(r.disagreements, 50);
}

// ---- delivery ----

// The MCP2515's acceptance as the datasheet states it, from the RxConfig alone: RXB0's
// filters RXF0-1 under RXM0 first, then RXB1's RXF2-5 under RXM1; a filter applies to
// the frame format its EXIDE names. Returns (rx buffer, FILHIT) or nullopt.
std::optional<std::pair<int, int>> plain_acceptance(const RxConfig& rx, const can::Frame& f) {
  const std::uint32_t id = f.extended ? f.id : f.id << 18;
  for (int b = 0; b < kRxBufferCount; ++b) {
    if (rx.accept_all[static_cast<std::size_t>(b)]) return std::pair{b, -1};
    const std::uint32_t mask = f.extended ? rx.masks[static_cast<std::size_t>(b)]
                                          : rx.masks[static_cast<std::size_t>(b)] & 0x1FFC0000U;
    for (int k = b == 0 ? 0 : 2; k < (b == 0 ? 2 : kRxFilterCount); ++k) {
      const RxFilter& flt = rx.filters[static_cast<std::size_t>(k)];
      if (flt.extended == f.extended && ((id ^ flt.id) & mask) == 0) return std::pair{b, k};
    }
  }
  return std::nullopt;
}

RxConfig random_rx(std::mt19937_64& rng) {
  RxConfig rx;
  for (int b = 0; b < kRxBufferCount; ++b) {
    rx.accept_all[static_cast<std::size_t>(b)] = rng() % 4 == 0;
    static constexpr std::uint32_t kMasks[] = {0x7FF, 0x7F0, 0x7FC, 0x700, 0x000};
    rx.masks[static_cast<std::size_t>(b)] = rng() % 6 == 0 ? static_cast<std::uint32_t>(rng()) & 0x1FFFFFFFU
                                                            : std_mask(kMasks[rng() % 5]);
  }
  for (auto& flt : rx.filters) {
    flt = rng() % 5 == 0 ? ext_filter(static_cast<std::uint32_t>(rng()) & 0x1FFFFFFFU)
                         : std_filter(0x100 + static_cast<std::uint32_t>(rng() % 16));
  }
  return rx;
}

struct Delivery {
  int node;
  int rx_buffer;
  int filter_hit;
  bool operator==(const Delivery&) const = default;
};

TEST(BusDelivery, AFrameReachesExactlyTheControllersWhoseFiltersMatchInIndexOrder) {
  constexpr int kNodes = 9;
  Bench b(kNodes);
  std::mt19937_64 rng(20261215);
  std::vector<RxConfig> config(kNodes);
  std::vector<Delivery> got;
  for (int i = 0; i < kNodes; ++i) {
    b.bus.controller(i).on_rx([&got, i](const RxMessage& m) { got.push_back({i, m.rx_buffer, m.filter_hit}); });
    config[static_cast<std::size_t>(i)] = random_rx(rng);
    b.bus.controller(i).configure_rx(config[static_cast<std::size_t>(i)]);
  }
  std::vector<bool> connected(kNodes, true);
  int delivered = 0;
  int refused = 0;
  for (int step = 0; step < 4000; ++step) {
    // Filters change between frames, and a node leaves the bus or comes back now and then.
    if (rng() % 8 == 0) {
      const int n = static_cast<int>(rng() % kNodes);
      config[static_cast<std::size_t>(n)] = random_rx(rng);
      b.bus.controller(n).configure_rx(config[static_cast<std::size_t>(n)]);
    }
    if (rng() % 40 == 0) {
      const int n = 1 + static_cast<int>(rng() % (kNodes - 1));  // node 0 stays to send
      connected[static_cast<std::size_t>(n)] = !connected[static_cast<std::size_t>(n)];
      if (connected[static_cast<std::size_t>(n)]) b.bus.reconnect(n); else b.bus.disconnect(n);
    }
    int sender = static_cast<int>(rng() % kNodes);
    if (!connected[static_cast<std::size_t>(sender)]) sender = 0;
    const bool ext = rng() % 6 == 0;
    const std::uint32_t id = ext ? static_cast<std::uint32_t>(rng()) & can::kMaxExtendedId
                                 : rng() % 8 == 0 ? static_cast<std::uint32_t>(rng() % 0x800)
                                                  : 0x100 + static_cast<std::uint32_t>(rng() % 16);
    const can::Frame f = rng() % 5 == 0 ? can::Frame::make_remote(id, 2, ext) : data(id, {0x5A, 0x0F}, ext);
    std::vector<Delivery> want;
    for (int n = 0; n < kNodes; ++n) {
      if (n == sender || !connected[static_cast<std::size_t>(n)]) continue;
      if (const auto a = plain_acceptance(config[static_cast<std::size_t>(n)], f)) want.push_back({n, a->first, a->second});
    }
    got.clear();
    ASSERT_TRUE(b.bus.controller(sender).submit(0, f));
    b.sched.run_until(b.sched.now() + 2'000'000);
    ASSERT_FALSE(b.bus.controller(sender).tx_pending(0)) << "step " << step;
    ASSERT_EQ(got, want) << "step " << step << " id 0x" << std::hex << id << (ext ? " extended" : "");
    delivered += static_cast<int>(want.size());
    refused += kNodes - 1 - static_cast<int>(want.size());
  }
  // Both sides were exercised: frames taken and frames refused by filters.
  EXPECT_GT(delivered, 4000);
  EXPECT_GT(refused, 4000);
}

TEST(BusDelivery, ReconfiguredFiltersTakeEffectAtTheNextFrame) {
  Bench b(2);
  std::vector<std::uint32_t> got;
  b.bus.controller(1).on_rx([&got](const RxMessage& m) { got.push_back(m.frame.id); });
  RxConfig rx;
  rx.accept_all = {false, false};
  rx.masks = {std_mask(0x7FF), std_mask(0x7FF)};
  for (auto& flt : rx.filters) flt = std_filter(0x100);
  b.bus.controller(1).configure_rx(rx);
  auto send = [&](std::uint32_t id) {
    ASSERT_TRUE(b.bus.controller(0).submit(0, data(id)));
    b.sched.run_until(b.sched.now() + 2'000'000);
  };
  send(0x100);
  send(0x200);
  EXPECT_EQ(got, (std::vector<std::uint32_t>{0x100}));
  // Now 0x200 only: 0x100, taken a frame ago, must not come through a list kept from then.
  for (auto& flt : rx.filters) flt = std_filter(0x200);
  b.bus.controller(1).configure_rx(rx);
  got.clear();
  send(0x100);
  send(0x200);
  EXPECT_EQ(got, (std::vector<std::uint32_t>{0x200}));
}

}  // namespace
}  // namespace hil::bench
