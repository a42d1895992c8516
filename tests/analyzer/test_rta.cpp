// Tests of the revised CAN response-time analysis (src/analyzer/rta.cpp).
// Every expected value is derived by hand in the comments, step by step of the iterations.

#include "analyzer/rta.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "analyzer/catalogue.hpp"
#include "can/dbc.hpp"

namespace hil::analyzer {
namespace {

constexpr TimeNs kUs = 1'000;
constexpr TimeNs kMs = 1'000'000;

RtaMessage message(std::uint32_t id, int bytes, TimeNs period, TimeNs jitter = 0,
                   std::optional<TimeNs> deadline = std::nullopt) {
  RtaMessage m;
  m.id = id;
  m.data_bytes = bytes;
  m.period_ns = static_cast<double>(period);
  m.jitter_ns = static_cast<double>(jitter);
  m.deadline_ns = deadline;
  return m;
}

// The worked example with which Davis, Burns, Bril and Lukkien (2007, "Controller Area
// Network (CAN) schedulability analysis: Refuted, revisited and revised", Real-Time
// Systems 35, section 3) refute the original analysis: three messages A > B > C, each with
// a transmission time of 1 ms, T_A = 2.5 ms, T_B = T_C = 3.5 ms, D_B = D_C = 3.25 ms.
// The original analysis found R_C = 3 ms (schedulable); the second instance of C in the
// busy period actually responds in 3.5 ms and misses its deadline.
// 8 data bytes are 135 worst-case bits; at 135 kbit/s that is exactly 1 ms
// (tau_bit = 1e9 / 135000 = 7407.4 ns, rounded to 7407 ns).
TEST(Rta, DavisEtAl2007RefutationExample) {
  const std::vector<RtaMessage> set = {
      message(1, 8, 2'500 * kUs, 0, 2'500 * kUs),  // A
      message(2, 8, 3'500 * kUs, 0, 3'250 * kUs),  // B
      message(3, 8, 3'500 * kUs, 0, 3'250 * kUs),  // C
  };
  RtaOptions options;
  options.bitrate_bps = 135'000;
  const RtaReport report = analyse(set, options);
  ASSERT_EQ(report.results.size(), 3U);
  EXPECT_EQ(report.bit_time_ns, 7'407);
  for (const RtaResult& r : report.results) EXPECT_EQ(r.transmission_ns, 1 * kMs);
  // U = 1/2.5 + 1/3.5 + 1/3.5 = 0.4 + 0.5714... = 0.97142857
  EXPECT_NEAR(report.utilisation, 0.4 + 2.0 / 3.5, 1e-12);

  // A: B_A = 1 ms. Busy period t = 1 + ceil(t/2.5)*1: 1 -> 2 -> 2, Q = ceil(2/2.5) = 1.
  // w(0) = B = 1 ms (no higher priority), R = 0 + 1 + 1 = 2 ms <= 2.5 ms.
  const RtaResult& a = report.results[0];
  EXPECT_EQ(a.blocking_ns, 1 * kMs);
  EXPECT_EQ(a.busy_period_ns, 2 * kMs);
  EXPECT_EQ(a.instances, 1);
  EXPECT_EQ(a.response_ns, 2 * kMs);
  EXPECT_TRUE(a.schedulable);

  // B: B_B = 1 ms. Busy t = 1 + ceil(t/2.5) + ceil(t/3.5): 1 -> 3 -> 4 -> 5 -> 5, Q = 2.
  // q=0: w = 1 + ceil((w+tau)/2.5): 1 -> 2 -> 2, R(0) = 2 + 1 = 3 ms.
  // q=1: w = 2 + ceil((w+tau)/2.5): 2 -> 3 -> 4 -> 4, R(1) = 4 - 3.5 + 1 = 1.5 ms.
  // R_B = 3 ms <= 3.25 ms.
  const RtaResult& b = report.results[1];
  EXPECT_EQ(b.busy_period_ns, 5 * kMs);
  EXPECT_EQ(b.instances, 2);
  EXPECT_EQ(b.response_ns, 3 * kMs);
  EXPECT_EQ(b.worst_instance, 0);
  EXPECT_TRUE(b.schedulable);

  // C: lowest priority, B_C = 0. Busy t = ceil(t/2.5) + 2 ceil(t/3.5):
  // 1 -> 3 -> 4 -> 6 -> 7 -> 7, Q = ceil(7/3.5) = 2.
  // q=0: w = ceil((w+tau)/2.5) + ceil((w+tau)/3.5): 0 -> 2 -> 2, R(0) = 2 + 1 = 3 ms
  //      (the original analysis stops here).
  // q=1: w = 1 + ceil((w+tau)/2.5) + ceil((w+tau)/3.5): 1 -> 3 -> 4 -> 5 -> 6 -> 6,
  //      R(1) = 6 - 3.5 + 1 = 3.5 ms > D_C = 3.25 ms: unschedulable.
  const RtaResult& c = report.results[2];
  EXPECT_EQ(c.blocking_ns, 0);
  EXPECT_EQ(c.busy_period_ns, 7 * kMs);
  EXPECT_EQ(c.instances, 2);
  EXPECT_EQ(c.response_ns, 3'500 * kUs);
  EXPECT_EQ(c.worst_instance, 1);
  EXPECT_FALSE(c.schedulable);
  EXPECT_FALSE(report.schedulable);
}

// A small set at 125 kbit/s (tau_bit = 8 us), mixed lengths and one jittered message:
//   0x100: 8 bytes, 55+80 = 135 bits = 1080 us, T = 5 ms
//   0x200: 2 bytes, 55+20 =  75 bits =  600 us, T = 10 ms, J = 1 ms
//   0x300: 4 bytes, 55+40 =  95 bits =  760 us, T = 20 ms, listed first on purpose
TEST(Rta, HandComputedThreeMessages) {
  const std::vector<RtaMessage> set = {
      message(0x300, 4, 20 * kMs),
      message(0x100, 8, 5 * kMs),
      message(0x200, 2, 10 * kMs, 1 * kMs),
  };
  const RtaReport report = analyse(set);
  ASSERT_EQ(report.results.size(), 3U);
  EXPECT_EQ(report.bit_time_ns, 8'000);
  // U = 1080/5000 + 600/10000 + 760/20000 = 0.216 + 0.06 + 0.038 = 0.314
  EXPECT_NEAR(report.utilisation, 0.314, 1e-12);
  EXPECT_TRUE(report.schedulable);

  // 0x100: B = max(600, 760) = 760 us. Busy: 1080 -> 760 + 1080 = 1840 -> 1840, Q = 1.
  // w(0) = 760, R = 760 + 1080 = 1840 us.
  const RtaResult& r1 = report.results[0];
  EXPECT_EQ(r1.message.id, 0x100U);
  EXPECT_EQ(r1.transmission_ns, 1'080 * kUs);
  EXPECT_EQ(r1.blocking_ns, 760 * kUs);
  EXPECT_EQ(r1.busy_period_ns, 1'840 * kUs);
  EXPECT_EQ(r1.response_ns, 1'840 * kUs);

  // 0x200: B = 760. Busy: 600 -> 760 + ceil(600/5000)*1080 + ceil(1600/10000)*600 = 2440
  // -> 2440, Q = ceil((2440 + 1000)/10000) = 1.
  // w: 760 -> 760 + ceil(768/5000)*1080 = 1840 -> 760 + ceil(1848/5000)*1080 = 1840.
  // R = J + w + C = 1000 + 1840 + 600 = 3440 us.
  const RtaResult& r2 = report.results[1];
  EXPECT_EQ(r2.message.id, 0x200U);
  EXPECT_EQ(r2.blocking_ns, 760 * kUs);
  EXPECT_EQ(r2.busy_period_ns, 2'440 * kUs);
  EXPECT_EQ(r2.instances, 1);
  EXPECT_EQ(r2.response_ns, 3'440 * kUs);
  EXPECT_EQ(r2.deadline_ns, 10 * kMs);

  // 0x300: B = 0. Busy: 760 -> 1080 + ceil(1760/10000)*600 + 760 = 2440 -> 2440, Q = 1.
  // w: 0 -> ceil(8/5000)*1080 + ceil(1008/10000)*600 = 1680 -> 1680 (ceil(1688/5000) = 1,
  // ceil(2688/10000) = 1). R = 1680 + 760 = 2440 us.
  const RtaResult& r3 = report.results[2];
  EXPECT_EQ(r3.message.id, 0x300U);
  EXPECT_EQ(r3.blocking_ns, 0);
  EXPECT_EQ(r3.busy_period_ns, 2'440 * kUs);
  EXPECT_EQ(r3.response_ns, 2'440 * kUs);
  EXPECT_TRUE(r3.schedulable);
  EXPECT_EQ(report.find(0x200)->response_ns, 3'440 * kUs);
  EXPECT_EQ(report.find(0x201), nullptr);
}

// The tau_bit term: a higher-priority message queued exactly when w ends still wins.
// 0x10: 0 bytes, 55 bits = 440 us, T = 1000 us; 0x20: 0 bytes, 440 us, T = 10 ms.
// 0x20: B = 0, busy: 440 -> ceil(440/1000)*440 + 440 = 880 -> 880, Q = 1.
// w: 0 -> ceil((0+8)/1000)*440 = 440 -> ceil(448/1000)*440 = 440. R = 440 + 440 = 880 us.
// With T = 448 us for 0x10, U = 440/448 + 440/10000 = 1.026 > 1: the busy period of 0x20
// does not converge, while 0x10 alone (U = 0.982) still does.
TEST(Rta, BitTimeTermAndOverload) {
  const RtaReport ok = analyse({message(0x10, 0, 1'000 * kUs), message(0x20, 0, 10 * kMs)});
  EXPECT_EQ(ok.results[1].response_ns, 880 * kUs);

  const RtaReport overload = analyse({message(0x10, 0, 448 * kUs), message(0x20, 0, 10 * kMs)});
  EXPECT_GT(overload.utilisation, 1.0);
  EXPECT_TRUE(overload.results[0].converged);  // 0x10 alone: U = 0.982 < 1
  EXPECT_FALSE(overload.results[1].converged);
  EXPECT_FALSE(overload.results[1].response_ns.has_value());
  EXPECT_FALSE(overload.results[1].schedulable);
  EXPECT_FALSE(overload.schedulable);
}

// Arbitration order: base identifier first; with equal base, standard wins over extended.
TEST(Rta, PriorityOrderFollowsArbitration) {
  EXPECT_TRUE(higher_priority(0x100, false, 0x101, false));
  EXPECT_FALSE(higher_priority(0x101, false, 0x100, false));
  const std::uint32_t ext_same_base = (0x100U << 18) | 0x5U;
  EXPECT_TRUE(higher_priority(0x100, false, ext_same_base, true));
  EXPECT_FALSE(higher_priority(ext_same_base, true, 0x100, false));
  EXPECT_TRUE(higher_priority(ext_same_base, true, 0x101, false));  // base 0x100 < 0x101
  EXPECT_TRUE(higher_priority(0x0FF << 18, true, 0x100, false));

  // Extended frames: 80 + 10 n bits; 8 bytes = 160 bits = 1280 us at 125 kbit/s.
  RtaMessage ext = message(ext_same_base, 8, 10 * kMs);
  ext.extended = true;
  EXPECT_EQ(worst_case_transmission_ns(ext, 125'000), 1'280 * kUs);
  const RtaReport report = analyse({ext, message(0x100, 8, 10 * kMs)});
  EXPECT_EQ(report.results[0].message.id, 0x100U);
  EXPECT_EQ(report.results[0].blocking_ns, 1'280 * kUs);
}

TEST(Rta, RejectsBadMessageSets) {
  EXPECT_THROW(analyse({message(0x1, 8, 0)}), std::invalid_argument);
  EXPECT_THROW(analyse({message(0x1, 9, kMs)}), std::invalid_argument);
  EXPECT_THROW(analyse({message(0x800, 8, kMs)}), std::invalid_argument);
  EXPECT_THROW(analyse({message(0x1, 8, kMs, -1)}), std::invalid_argument);
  EXPECT_THROW(analyse({message(0x1, 8, kMs), message(0x1, 2, kMs)}), std::invalid_argument);
  RtaOptions zero;
  zero.bitrate_bps = 0;
  EXPECT_THROW(analyse({message(0x1, 8, kMs)}, zero), std::invalid_argument);
}


// ---- real numbers, rounded to the safe side ----

// At 83,333 bit/s an 8-byte frame (135 bits) lasts 135e9 / 83333 = 1,620,006.48 ns; the
// analysis rounds it up to 1,620,006,481 ps, reported as 1,620,007 ns (the old integer-ns
// analysis cut it down to 1,620,006 ns). Two such frames: R(0x1) = B + C =
// 3,240,012,962 ps -> 3,240,013 ns, never below the exact 3,240,012.96 ns.
TEST(Rta, TimesThatEnterABoundAreRoundedUp) {
  RtaMessage a = message(0x1, 8, 100 * kMs), b = message(0x2, 8, 100 * kMs);
  EXPECT_EQ(worst_case_transmission_ns(a, 83'333), 1'620'007);
  RtaOptions o;
  o.bitrate_bps = 83'333;
  const RtaReport r = analyse({a, b}, o);
  const double exact_c = 135e9 / 83'333.0;
  EXPECT_EQ(r.results[0].transmission_ns, 1'620'007);
  EXPECT_EQ(r.results[0].response_ns, 3'240'013);
  EXPECT_GE(static_cast<double>(*r.results[0].response_ns), 2 * exact_c);
  EXPECT_GE(static_cast<double>(*r.results[1].response_ns), exact_c);
}

// GenMsgCycleTime FLOAT: 2.5 is 2.5 ms (cantools reads 2.5), 2.9 is 2.9 ms, 10.99 is
// 10.99 ms, 0.5 ms is a period like any other (the old reader made them 2, 2, 10 and
// rejected 0.5 with "needs a positive period").
TEST(Rta, CycleTimesAreRealNumbers) {
  const can::Database db = can::parse_dbc(R"(VERSION ""
BU_: A
BO_ 1 M1: 8 A
BO_ 2 M2: 8 A
BO_ 3 M3: 8 A
BO_ 4 M4: 1 A
BA_DEF_ BO_ "GenMsgCycleTime" FLOAT 0 65535;
BA_DEF_DEF_ "GenMsgCycleTime" 0;
BA_ "GenMsgCycleTime" BO_ 1 2.5;
BA_ "GenMsgCycleTime" BO_ 2 2.9;
BA_ "GenMsgCycleTime" BO_ 3 10.99;
BA_ "GenMsgCycleTime" BO_ 4 0.5;
)");
  const Catalogue c = make_catalogue(db);
  ASSERT_EQ(c.rta_messages.size(), 4U);
  EXPECT_DOUBLE_EQ(c.rta_messages[0].period_ns, 2.5e6);
  EXPECT_DOUBLE_EQ(c.rta_messages[1].period_ns, 2.9e6);
  EXPECT_DOUBLE_EQ(c.rta_messages[2].period_ns, 10.99e6);
  EXPECT_DOUBLE_EQ(c.rta_messages[3].period_ns, 0.5e6);
  EXPECT_EQ(c.info.at(1).cycle_ns, 2'500'000);
  // 0x4 alone at 500 kbit/s: 65 bits = 130 us <= 0.5 ms: schedulable.
  RtaOptions fast;
  fast.bitrate_bps = 500'000;
  const RtaReport alone = analyse({c.rta_messages[3]}, fast);
  EXPECT_EQ(alone.results[0].deadline_ns, 500'000);
  EXPECT_EQ(alone.results[0].response_ns, 130'000);
  EXPECT_TRUE(alone.schedulable);
  // M1 at 2.5 ms against M2: at 135 kbit/s C = 1 ms; with the period cut to 2 ms the
  // second instance of M1 would show up in M2's window at 2 ms, with 2.5 ms it does not.
  RtaOptions o;
  o.bitrate_bps = 135'000;
  const RtaReport r = analyse({c.rta_messages[0], c.rta_messages[2]}, o);
  EXPECT_EQ(r.results[0].deadline_ns, 2'500'000);
  EXPECT_EQ(r.results[1].deadline_ns, 10'990'000);
}

// ---- every frame that can be on the bus ----

// MAP_POSE (0x300) of agv.dbc is periodic, but the 8-byte event frames 0x310, 0x311 and
// 0x7F0 have lower priority: B = 1080 us (it was 0 when event messages were left out).
TEST(Rta, BlockingCoversEventFrames) {
  const can::Database db = can::load_dbc(std::string(AGV_FIXTURES_DIR) + "/agv.dbc");
  const Catalogue c = make_catalogue(db);
  const RtaReport r = analyse(c.rta_messages);
  const RtaResult* pose = r.find(0x300);
  ASSERT_NE(pose, nullptr);
  EXPECT_EQ(pose->blocking_ns, 1'080 * kUs);
  // The event messages take part with their GenMsgMinInterval.
  const RtaResult* estop = r.find(0x010);
  ASSERT_NE(estop, nullptr);
  EXPECT_EQ(estop->message.arrival, Arrival::sporadic);
  EXPECT_DOUBLE_EQ(estop->message.period_ns, 25e6);
  ASSERT_TRUE(estop->response_ns);
  EXPECT_EQ(*estop->response_ns, 2'160 * kUs);  // B + C
  // TASK (0x020) is interfered with by ESTOP: B + C_estop + C = 3240 us.
  EXPECT_EQ(r.find(0x020)->response_ns, 3'240 * kUs);
  EXPECT_TRUE(r.schedulable);
}

// An event message without a minimum inter-arrival time: it blocks (0x20 gets B = 1080),
// it and whatever it interferes with have no bound; with one it interferes by its rate.
//   {0x10 sporadic >= 5 ms, 0x20 every 10 ms}, 8 bytes: 0x20 (lowest, B = 0): busy 1080 ->
//   2160 -> 2160; w: 0 -> ceil(8/5000) 1080 = 1080; R = 1080 + 1080 = 2160 us.
TEST(Rta, EventMessagesInterfereOrAreUnbounded) {
  RtaMessage event = message(0x30, 8, 0);
  event.arrival = Arrival::unbounded;
  const RtaReport below = analyse({message(0x20, 8, 10 * kMs), event});
  EXPECT_EQ(below.find(0x20)->blocking_ns, 1'080 * kUs);
  EXPECT_EQ(below.find(0x20)->response_ns, 2'160 * kUs);
  EXPECT_FALSE(below.find(0x30)->response_ns);
  EXPECT_NE(below.find(0x30)->unbounded_reason.find("no minimum inter-arrival time"), std::string::npos);
  EXPECT_FALSE(below.schedulable);

  event.id = 0x10;
  const RtaReport above = analyse({event, message(0x20, 8, 10 * kMs)});
  EXPECT_FALSE(above.find(0x20)->response_ns);
  EXPECT_FALSE(above.find(0x20)->schedulable);
  EXPECT_NE(above.find(0x20)->unbounded_reason.find("interference from 0x010"), std::string::npos);

  event.arrival = Arrival::sporadic;
  event.period_ns = 5e6;
  const RtaReport sporadic = analyse({event, message(0x20, 8, 10 * kMs)});
  EXPECT_EQ(sporadic.find(0x20)->response_ns, 2'160 * kUs);
  EXPECT_TRUE(sporadic.schedulable);
}

// The DBC's GenMsgMinInterval / GenMsgDelayTime, or the requirements' min_interval_ms.
TEST(Rta, MinimumIntervalsFromTheDbcOrOverrides) {
  const can::Database db = can::parse_dbc(R"(VERSION ""
BU_: A
BO_ 1 E1: 8 A
BO_ 2 E2: 8 A
BO_ 3 E3: 8 A
BA_DEF_ BO_ "GenMsgMinInterval" FLOAT 0 65535;
BA_DEF_ BO_ "GenMsgDelayTime" INT 0 65535;
BA_DEF_DEF_ "GenMsgMinInterval" 0;
BA_DEF_DEF_ "GenMsgDelayTime" 0;
BA_ "GenMsgMinInterval" BO_ 1 7.5;
BA_ "GenMsgDelayTime" BO_ 2 20;
)");
  RtaOverrides o;
  Catalogue c = make_catalogue(db, o);
  EXPECT_EQ(c.rta_messages[0].arrival, Arrival::sporadic);
  EXPECT_DOUBLE_EQ(c.rta_messages[0].period_ns, 7.5e6);
  EXPECT_EQ(c.rta_messages[1].arrival, Arrival::sporadic);
  EXPECT_DOUBLE_EQ(c.rta_messages[1].period_ns, 20e6);
  EXPECT_EQ(c.rta_messages[2].arrival, Arrival::unbounded);
  o.min_interval_ns[3] = 40e6;
  c = make_catalogue(db, o);
  EXPECT_EQ(c.rta_messages[2].arrival, Arrival::sporadic);
  EXPECT_DOUBLE_EQ(c.rta_messages[2].period_ns, 40e6);
}

// Frames only the trace shows join the set: 0x005 (8 bytes seen) has no interval, so 0x020
// loses its bound; 0x700 only blocks.
TEST(Rta, TraceOnlyFramesTakePart) {
  MetricsEngine engine;
  const auto add = [&](std::uint32_t id, int bytes, TimeNs end) {
    Record r;
    r.frame.frame = can::Frame::make_data(id, std::vector<std::uint8_t>(static_cast<std::size_t>(bytes), 0x55));
    r.frame.time_ns = end;
    engine.add(r);
  };
  add(0x700, 8, 1 * kMs);
  add(0x020, 8, 3 * kMs);
  add(0x005, 2, 5 * kMs);
  add(0x005, 8, 7 * kMs);
  const Metrics m = engine.finish();
  Catalogue c;
  c.rta_messages.push_back(message(0x020, 8, 10 * kMs));
  c.info[0x020] = MessageInfo{"M20", "A", 10 * kMs};
  EXPECT_EQ(add_trace_frames(c, m), 2U);
  const RtaReport r = analyse(c.rta_messages);
  ASSERT_NE(r.find(0x005), nullptr);
  EXPECT_EQ(r.find(0x005)->message.data_bytes, 8);
  EXPECT_TRUE(r.find(0x005)->message.from_trace);
  EXPECT_FALSE(r.find(0x020)->response_ns);
  EXPECT_EQ(r.find(0x020)->blocking_ns, 1'080 * kUs);  // 0x700

  Catalogue with;
  with.rta_messages.push_back(message(0x020, 8, 10 * kMs));
  with.info[0x020] = MessageInfo{"M20", "A", 10 * kMs};
  RtaOverrides o;
  o.min_interval_ns[0x005] = 20e6;
  add_trace_frames(with, m, o);
  const RtaReport bounded = analyse(with.rta_messages);
  // 0x020: B = 1080 (0x700), w = 1080 -> 1080 + 1080 = 2160, R = 3240 us.
  EXPECT_EQ(bounded.find(0x020)->response_ns, 3'240 * kUs);
}

// ---- the error term (Tindell and Burns) ----

// One message 0x100, 8 bytes, 10 ms; one error (burst 1), 31 bits: each error costs
// 31 x 8 + 1080 = 1328 us. w = E(w + C) = 1328, R = 1328 + 1080 = 2408 us.
// Two messages 0x100, 0x200 and one error every 5 ms: for 0x200 (B = 0), w: 0 ->
// 1080 + E(1080) = 1080 + 1328 = 2408 -> 1080 + E(3488) = 2408 (ceil(3488/5000) = 1);
// R = 2408 + 1080 = 3488 us. Without errors it is 2160 us.
TEST(Rta, ErrorTermOfTindellAndBurns) {
  RtaOptions burst;
  burst.errors.burst = 1;
  const RtaReport one = analyse({message(0x100, 8, 10 * kMs)}, burst);
  EXPECT_EQ(one.results[0].response_ns, 2'408 * kUs);
  EXPECT_EQ(one.results[0].error_ns, 1'328 * kUs);
  EXPECT_EQ(analyse({message(0x100, 8, 10 * kMs)}).results[0].response_ns, 1'080 * kUs);

  RtaOptions sporadic;
  sporadic.errors.interval_ns = 5e6;
  const std::vector<RtaMessage> two = {message(0x100, 8, 10 * kMs), message(0x200, 8, 10 * kMs)};
  const RtaReport r = analyse(two, sporadic);
  EXPECT_EQ(r.find(0x200)->response_ns, 3'488 * kUs);
  EXPECT_EQ(r.find(0x200)->busy_period_ns, 3'488 * kUs);
  EXPECT_EQ(analyse(two).find(0x200)->response_ns, 2'160 * kUs);
  // One error every 2 ms: w: 0 -> 2408 -> 3736 -> 5064 -> 6392 -> 6392 (ceil(7472/2000)
  // = 4 errors); R = 7472 us.
  sporadic.errors.interval_ns = 2e6;
  EXPECT_EQ(analyse(two, sporadic).find(0x200)->response_ns, 7'472 * kUs);
  // An error rate the bus cannot absorb: no bound.
  sporadic.errors.interval_ns = 1e6;
  EXPECT_FALSE(analyse(two, sporadic).find(0x200)->response_ns);
}

// ---- transmit paths ----

TEST(Rta, TransmitPathsThatOfferTheBestMessage) {
  TransmitPath careful;  // priority queue, abort, TXP by identifier
  EXPECT_TRUE(careful.offers_highest(7));
  TransmitPath buffer_order{"N1", 3, QueuePolicy::buffer_order, false, false};
  EXPECT_FALSE(buffer_order.offers_highest(7));
  EXPECT_FALSE(buffer_order.offers_highest(3));  // TXP not by identifier
  TransmitPath fifo{"N1", 3, QueuePolicy::fifo, false, true};
  EXPECT_FALSE(fifo.offers_highest(4));
  EXPECT_TRUE(fifo.offers_highest(3));  // a buffer per message, TXP by identifier
  TransmitPath no_abort{"N1", 3, QueuePolicy::priority, false, true};
  EXPECT_FALSE(no_abort.offers_highest(4));
}

// Node A sends 0x10 and 0x30 through one TX buffer without abort (buffer order); node B
// sends 0x20. All 8 bytes (1080 us), 10 ms. 0x10 is analysed at the level of 0x30 (its
// node's lowest), 0x20 and 0x30 interfering: B = 0, w: 0 -> 2 x 1080 = 2160,
// R = 3240 us. With a careful driver (Davis et al. 2007) R = B + C = 2160 us.
TEST(Rta, WorkConservingBoundForNodesThatInvertPriorities) {
  RtaMessage a1 = message(0x10, 8, 10 * kMs), b = message(0x20, 8, 10 * kMs), a2 = message(0x30, 8, 10 * kMs);
  a1.sender = a2.sender = "A";
  b.sender = "B";
  RtaOptions o;
  o.transmit.push_back({"A", 1, QueuePolicy::buffer_order, false, true});
  const RtaReport r = analyse({a1, b, a2}, o);
  const RtaResult* x = r.find(0x10);
  EXPECT_EQ(x->method, "work-conserving");
  EXPECT_EQ(x->level_id, 0x30U);
  EXPECT_EQ(x->blocking_ns, 0);
  EXPECT_EQ(x->response_ns, 3'240 * kUs);
  EXPECT_EQ(r.find(0x20)->method, "davis2007");
  EXPECT_EQ(r.find(0x20)->response_ns, 3'240 * kUs);
  EXPECT_EQ(r.find(0x30)->response_ns, 3'240 * kUs);

  const RtaReport ideal = analyse({a1, b, a2});
  EXPECT_EQ(ideal.find(0x10)->method, "davis2007");
  EXPECT_EQ(ideal.find(0x10)->response_ns, 2'160 * kUs);
  o.transmit[0] = {"A", 1, QueuePolicy::priority, true, true};
  EXPECT_EQ(analyse({a1, b, a2}, o).find(0x10)->response_ns, 2'160 * kUs);
}

// The iteration starts are shortcuts only: a set analysed whole equals each level
// analysed alone (the old, from-scratch computation).
TEST(Rta, ShortcutsChangeNoResult) {
  std::vector<RtaMessage> set;
  const TimeNs periods[] = {3 * kMs, 5 * kMs, 7 * kMs, 11 * kMs, 13 * kMs, 17 * kMs, 19 * kMs, 23 * kMs};
  for (std::uint32_t i = 0; i < 8; ++i) set.push_back(message(0x100 + i, static_cast<int>(1 + i % 8), periods[i], (i % 3) * 100 * kUs));
  const RtaReport all = analyse(set);
  for (std::size_t k = 0; k < set.size(); ++k) {
    std::vector<RtaMessage> prefix(set.begin(), set.begin() + static_cast<std::ptrdiff_t>(k) + 1);
    // The lower-priority messages only block: the longest of them, as one message.
    if (k + 1 < set.size()) {
      RtaMessage blocker = set.back();
      blocker.id = 0x7FF;
      blocker.data_bytes = 0;
      for (std::size_t j = k + 1; j < set.size(); ++j) blocker.data_bytes = std::max(blocker.data_bytes, set[j].data_bytes);
      prefix.push_back(blocker);
    }
    const RtaReport alone = analyse(prefix);
    EXPECT_EQ(all.results[k].response_ns, alone.results[k].response_ns) << k;
    EXPECT_EQ(all.results[k].busy_period_ns, alone.results[k].busy_period_ns) << k;
  }
}

// ---- CAN FD frames (issue: the RTA with FD frame times) ----

// A base CAN FD frame of 64 bytes, worst case (the kernel's can/length.h, can/fd_length.hpp),
// derived field by field: SOF..data unstuffed L = 22 + 8 x 64 = 534 bits, worst-case
// stuffed L + (L - 1) / 4 = 534 + 133 = 667; the CRC field (ISO: 4 stuff count bits,
// CRC-21, 7 fixed stuff bits) 32; CRC delimiter, ACK, ACK delimiter, 7 EOF, 3 intermission
// 13: 712 bits. With BRS the nominal phase is SOF..BRS, 17 bits stuffed to 17 + 16 / 4 =
// 21, plus the 13 tail bits: 34; the data phase the other 678.
//   500 kbit/s, 2 Mbit/s: 34 x 2000 ns + 678 x 500 ns = 68,000 + 339,000 = 407,000 ns
//   500 kbit/s, 4 Mbit/s: 68,000 + 678 x 250 ns = 237,500 ns
//   without BRS: 712 x 2000 ns = 1,424,000 ns (the data bitrate does not apply)
// A classical 8-byte frame at 500 kbit/s: 135 x 2000 ns = 270,000 ns.
TEST(Rta, CanFdFrameTimesPerPhase) {
  RtaMessage fd = message(0x100, 64, 10 * kMs);
  fd.fd = true;
  fd.brs = true;
  EXPECT_EQ(worst_case_transmission_ns(fd, 500'000, 2'000'000), 407'000);
  EXPECT_EQ(worst_case_transmission_ns(fd, 500'000, 4'000'000), 237'500);
  EXPECT_EQ(worst_case_transmission_ns(fd, 500'000), 1'424'000);  // no data bitrate: the bitrate
  RtaMessage plain = fd;
  plain.brs = false;
  EXPECT_EQ(worst_case_transmission_ns(plain, 500'000, 2'000'000), 1'424'000);
  // 12 bytes, CRC-17: L = 22 + 96 = 118, stuffed 118 + 29 = 147, CRC field 4 + 17 + 6 = 27,
  // tail 13: 187 bits; nominal 34, data 153: 68,000 + 153 x 500 = 144,500 ns.
  RtaMessage twelve = fd;
  twelve.data_bytes = 12;
  EXPECT_EQ(worst_case_transmission_ns(twelve, 500'000, 2'000'000), 144'500);
}

// FAST (0x100, FD 64 bytes with BRS, every 10 ms) above SLOW (0x200, classical 8 bytes,
// every 100 ms), at 500 kbit/s:
//   R_FAST = B + C_FAST = C_SLOW + C_FAST = 270,000 + 407,000 = 677,000 ns (2 Mbit/s data);
//   R_SLOW = w + C_SLOW with w = ceil((w + tau) / 10 ms) C_FAST = 407,000: 677,000 ns.
// At a 4 Mbit/s data phase C_FAST = 237,500: both 507,500 ns. Treated as classical frames
// (the 64 bytes cut to 8, as before), the analysis would have been on the unsafe side.
TEST(Rta, CanFdMessagesTakePartWithTheirFrameTimes) {
  RtaMessage fast = message(0x100, 64, 10 * kMs), slow = message(0x200, 8, 100 * kMs);
  fast.fd = true;
  fast.brs = true;
  RtaOptions o;
  o.bitrate_bps = 500'000;
  o.data_bitrate_bps = 2'000'000;
  RtaReport r = analyse({fast, slow}, o);
  ASSERT_TRUE(r.find(0x100)->response_ns && r.find(0x200)->response_ns);
  EXPECT_EQ(r.find(0x100)->transmission_ns, 407'000);
  EXPECT_EQ(r.find(0x100)->blocking_ns, 270'000);
  EXPECT_EQ(*r.find(0x100)->response_ns, 677'000);
  EXPECT_EQ(*r.find(0x200)->response_ns, 677'000);
  o.data_bitrate_bps = 4'000'000;
  r = analyse({fast, slow}, o);
  EXPECT_EQ(*r.find(0x100)->response_ns, 507'500);
  EXPECT_EQ(*r.find(0x200)->response_ns, 507'500);
  // One error (E = 31 bits + the longest frame that can be hit, at the nominal bitrate):
  // for FAST its own FD frame, R = 270,000 + (62,000 + 237,500) + 237,500 = 807,000 ns;
  // for SLOW the longer of the two, its own classical frame: R = 237,500 + (62,000 +
  // 270,000) + 270,000 = 839,500 ns.
  o.errors.burst = 1;
  r = analyse({fast, slow}, o);
  EXPECT_EQ(*r.find(0x100)->response_ns, 807'000);
  EXPECT_EQ(*r.find(0x200)->response_ns, 839'500);
}

TEST(Rta, CanFdMessageSetsAreChecked) {
  RtaMessage bad = message(0x100, 9, 10 * kMs);
  bad.fd = true;
  EXPECT_THROW(analyse({bad}), std::invalid_argument);  // 9 is no FD length
  RtaMessage big = message(0x100, 64, 10 * kMs);
  EXPECT_THROW(analyse({big}), std::invalid_argument);  // 64 bytes, classical
  RtaMessage brs = message(0x100, 8, 10 * kMs);
  brs.brs = true;
  EXPECT_THROW(analyse({brs}), std::invalid_argument);  // BRS without FD
  RtaMessage exact = message(0x100, 8, 10 * kMs);
  exact.fd = true;
  exact.frame_bits = 120;
  EXPECT_THROW(analyse({exact}), std::invalid_argument);
  RtaOptions o;
  o.data_bitrate_bps = -1;
  EXPECT_THROW(analyse({message(0x100, 8, 10 * kMs)}, o), std::invalid_argument);
}

// A DBC's FD messages enter the analysis with their length and BRS (they were left out).
TEST(Rta, DbcCanFdMessagesAreAnalysed) {
  const can::Database db = can::parse_dbc(
      "VERSION \"\"\nBU_: A B\n"
      "BO_ 256 FAST: 64 A\n SG_ X : 0|8@1+ (1,0) [0|255] \"\" B\n"
      "BO_ 257 NOBRS: 12 A\n SG_ Y : 0|8@1+ (1,0) [0|255] \"\" B\n"
      "BO_ 512 SLOW: 8 B\n SG_ Z : 0|8@1+ (1,0) [0|255] \"\" A\n"
      "BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"r\",\"J1939PG\",\"r\",\"r\",\"r\",\"r\",\"r\",\"r\",\"r\",\"r\",\"r\",\"r\",\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n"
      "BA_DEF_ BO_ \"CANFD_BRS\" ENUM \"0\",\"1\";\n"
      "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 10000;\n"
      "BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";\nBA_DEF_DEF_ \"CANFD_BRS\" \"1\";\nBA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
      "BA_ \"VFrameFormat\" BO_ 256 14;\nBA_ \"VFrameFormat\" BO_ 257 14;\nBA_ \"CANFD_BRS\" BO_ 257 0;\n"
      "BA_ \"GenMsgCycleTime\" BO_ 256 10;\nBA_ \"GenMsgCycleTime\" BO_ 257 10;\nBA_ \"GenMsgCycleTime\" BO_ 512 100;\n",
      "fd.dbc");
  const Catalogue cat = make_catalogue(db);
  ASSERT_EQ(cat.rta_messages.size(), 3U);
  EXPECT_TRUE(cat.rta_messages[0].fd);
  EXPECT_TRUE(cat.rta_messages[0].brs);
  EXPECT_EQ(cat.rta_messages[0].data_bytes, 64);
  EXPECT_TRUE(cat.rta_messages[1].fd);
  EXPECT_FALSE(cat.rta_messages[1].brs);
  EXPECT_FALSE(cat.rta_messages[2].fd);
  RtaOptions o;
  o.bitrate_bps = 500'000;
  o.data_bitrate_bps = 2'000'000;
  const RtaReport r = analyse(cat.rta_messages, o);
  EXPECT_EQ(r.find(0x100)->transmission_ns, 407'000);
  // NOBRS, 12 bytes without BRS: 187 x 2000 = 374,000 ns.
  EXPECT_EQ(r.find(0x101)->transmission_ns, 374'000);
}

}  // namespace
}  // namespace hil::analyzer
