// Error confinement on the virtual bus, with exact times at 125 kbit/s (1 bit = 8000 ns).
//
// Frame used: 0x100, DLC 0. Its stuffed bits SOF..CRC (index: value):
//   0 SOF 0 | 1-11 ID 0 0 1 0 0 0 0 0 [stuff 9: 1] 0 0 0 | 13 RTR 0 | 14 IDE 0 [stuff 15: 1]
//   16 r0 0 | 17-20 DLC 0 0 0 0 [stuff 21: 1] | CRC ...   38 bits in all, 51 with the tail.
// A bit error injected at the default bit (first bit after arbitration = IDE, index 14):
//   active transmitter: it sends 0, sees 1 at bit 14, active error flag bits 15..20.
//     Receivers see 1 at 14 then six 0s (15..20): stuff error at 20, their flags 21..26.
//     Last dominant bit 26, delimiter 27..34: the error ends at bit 35; intermission
//     35..37; next SOF at bit 38. TEC +8; receivers REC +1 (the bit after their flag, 27,
//     is recessive).
//   passive transmitter: its flag 15.. is recessive. Receivers see 1s at 14..19: stuff
//     error at 19, flags 20..25 (dominant), so the passive flag sees dominant (TEC +8,
//     not the ACK exception) and ends with 6 equal bits at 25. Delimiter 26..33: error ends
//     at bit 34; intermission to 37; suspend transmission 8 bits: next SOF at bit 45.
#include "bench/bus/virtual_bus.hpp"
#include "bus_rig.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "can/frame_length.hpp"

namespace hil::bench {
namespace {

constexpr TimeNs kBit = 8000;

using testing::BusRig;

TEST(ErrorModel, BitErrorPlanMatchesTheHandDerivation) {
  const auto enc = can::encode_frame(can::Frame::make_data(0x100, {}));
  ASSERT_EQ(enc.stuffed_size, 38);
  ASSERT_EQ(enc.fields[14], can::FrameField::ide);
  ASSERT_TRUE(enc.is_stuff_bit[9] && enc.is_stuff_bit[15] && enc.is_stuff_bit[21]);
  const ErrorPlan a = plan_error(ErrorKind::bit, -1, enc, false, true, true);
  EXPECT_EQ(a.bit, 14);
  EXPECT_EQ(a.tx_detect_bit, 14);
  EXPECT_EQ(a.rx_detect_bit, 20);
  EXPECT_EQ(a.flag_bit, 15);
  EXPECT_EQ(a.end_bits, 35);
  EXPECT_EQ(error_signal_bits(a), 20);  // flag 6 + superposition 6 + delimiter 8
  EXPECT_EQ(a.tec_delta, 8);
  EXPECT_EQ(a.rec_delta, 1);
  const ErrorPlan p = plan_error(ErrorKind::bit, -1, enc, true, true, true);
  EXPECT_EQ(p.rx_detect_bit, 19);
  EXPECT_EQ(p.end_bits, 34);
  EXPECT_EQ(p.tec_delta, 8);
  EXPECT_EQ(p.rec_delta, 1);
}

TEST(ErrorModel, AckErrorsAndThePassiveException) {
  const auto enc = can::encode_frame(can::Frame::make_data(0x100, {}));
  // Alone on the wire, active: ACK slot 39 recessive, flag 40..45, delimiter 46..53: 54.
  const ErrorPlan alone = plan_error(ErrorKind::ack, -1, enc, false, false, false);
  EXPECT_EQ(alone.tx_detect_bit, 39);
  EXPECT_EQ(alone.end_bits, 54);
  EXPECT_EQ(alone.tec_delta, 8);
  // Alone and passive: a passive flag that sees no dominant bit: TEC unchanged (ISO
  // 11898-1 exception); the passive flag 40..45 and delimiter: also 54.
  const ErrorPlan passive = plan_error(ErrorKind::ack, -1, enc, true, false, false);
  EXPECT_EQ(passive.end_bits, 54);
  EXPECT_EQ(passive.tec_delta, 0);
  // With receivers, active: they see the flag in the ACK delimiter (form error, 40) and
  // flag 41..46: one bit of superposition; end 47 + 8 = 55. REC +1.
  const ErrorPlan seen = plan_error(ErrorKind::ack, -1, enc, false, true, true);
  EXPECT_EQ(seen.rx_detect_bit, 40);
  EXPECT_EQ(seen.end_bits, 55);
  EXPECT_EQ(seen.rec_delta, 1);
  // Stuff error at receivers at bit 16 (r0): flags 17..22; the transmitter sends 0 at
  // 17..20 and the recessive stuff bit at 21, sees it dominant: bit error at 21, flag
  // 22..27; delimiter 28..35: end 36. Receivers see dominant at 23 after their flag: REC
  // +1 +8.
  const ErrorPlan stuff = plan_error(ErrorKind::stuff, 16, enc, false, true, true);
  EXPECT_EQ(stuff.tx_detect_bit, 21);
  EXPECT_EQ(stuff.end_bits, 36);
  EXPECT_EQ(stuff.tec_delta, 8);
  EXPECT_EQ(stuff.rec_delta, 9);
  // CRC error: receivers do not acknowledge: ACK error at the transmitter (39), flag
  // 40..45; receivers' CRC flags after the ACK delimiter, 41..46; end 55.
  const ErrorPlan crc = plan_error(ErrorKind::crc, -1, enc, false, true, true);
  EXPECT_EQ(crc.tx_sees, ErrorKind::ack);
  EXPECT_EQ(crc.end_bits, 55);
  EXPECT_EQ(crc.tec_delta, 8);
  EXPECT_EQ(crc.rec_delta, 1);
}

// Node 0 sends 0x100 while a rule destroys its first 32 attempts with bit errors.
//   Attempts 1..16 (active): SOF_k = (k-1)*38 bits, error ends E_k = SOF_k + 35.
//     E_12 = 11*38 + 35 = 453 bits = 3 624 000 ns: TEC 96, error-warning.
//     E_16 = 15*38 + 35 = 605 bits = 4 840 000 ns: TEC 128, error-passive.
//   Attempts 17..32 (passive): SOF_17 = 605 + 3 + 8 = 616; SOF_k = 616 + (k-17)*45;
//     E_k = SOF_k + 34. E_32 = 616 + 675 + 34 = 1325 bits = 10 600 000 ns: TEC 256, bus-off.
//   Recovery: the recessive run starts at the error delimiter, 1325 - 8 = 1317 bits; the
//     bus stays idle; 128 x 11 = 1408 bits later, at 2725 bits = 21 800 000 ns, the node is
//     error-active with TEC = REC = 0 and sends its frame at once: EOF 2725 + 48 = 2773 bits
//     = 22 184 000 ns.
TEST(BusErrors, WarningPassiveBusOffAndRecoveryAtExactTimes) {
  BusRig rig(2, 7);
  rig.with_trace();
  FaultRule rule;
  rule.kind = ErrorKind::bit;
  rule.node = 0;
  rule.max_hits = 32;
  rig.bus.add_fault(rule);
  std::vector<ErrorStatus> changes;
  rig.node(0).on_state_change([&](const ErrorStatus& s) { changes.push_back(s); });
  ASSERT_TRUE(rig.node(0).submit(0, can::Frame::make_data(0x100, {})));
  rig.sched.run_until(100'000'000);

  const auto states = rig.rec.all<can::BenchStateEvent>();
  ASSERT_EQ(states.size(), 4U);
  EXPECT_EQ(states[0].to, can::ControllerState::error_warning);
  EXPECT_EQ(states[0].time_ns, 453 * kBit);
  EXPECT_EQ(states[0].tec, 96);
  EXPECT_EQ(states[1].to, can::ControllerState::error_passive);
  EXPECT_EQ(states[1].time_ns, 605 * kBit);
  EXPECT_EQ(states[1].tec, 128);
  EXPECT_EQ(states[2].to, can::ControllerState::bus_off);
  EXPECT_EQ(states[2].time_ns, 1325 * kBit);
  EXPECT_EQ(states[2].tec, 256);
  EXPECT_EQ(states[3].from, can::ControllerState::bus_off);
  EXPECT_EQ(states[3].to, can::ControllerState::error_active);
  EXPECT_EQ(states[3].time_ns, 2725 * kBit);
  EXPECT_EQ(states[3].tec, 0);
  // SocketCAN error frames for the state changes.
  EXPECT_EQ(states[0].error_frame.id, static_cast<std::uint32_t>(CAN_ERR_CRTL | CAN_ERR_CNT));
  EXPECT_EQ(states[0].error_frame.data[1], CAN_ERR_CRTL_TX_WARNING);
  EXPECT_EQ(states[1].error_frame.data[1], CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_EQ(states[2].error_frame.id, static_cast<std::uint32_t>(CAN_ERR_BUSOFF | CAN_ERR_CNT));
  EXPECT_EQ(states[3].error_frame.id, static_cast<std::uint32_t>(CAN_ERR_RESTARTED | CAN_ERR_CNT));
  EXPECT_EQ(changes.size(), 4U);

  const auto errors = rig.rec.all<can::BenchErrorEvent>();
  ASSERT_EQ(errors.size(), 32U);
  EXPECT_EQ(errors[0].sof_ns, 0);
  EXPECT_EQ(errors[0].flag_ns, 15 * kBit);
  EXPECT_EQ(errors[0].end_ns, 35 * kBit);
  EXPECT_EQ(errors[0].field, can::FrameField::ide);
  EXPECT_EQ(errors[0].tec, 8);
  // SocketCAN: protocol error, bit 0 (could not send a dominant bit) at IDE, on TX.
  const auto info = can::ErrorInfo::from_frame(errors[0].error_frame);
  EXPECT_EQ(info.error_class, static_cast<std::uint32_t>(CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT));
  EXPECT_EQ(info.protocol_type, CAN_ERR_PROT_BIT0 | CAN_ERR_PROT_TX);
  EXPECT_EQ(info.protocol_location, CAN_ERR_PROT_LOC_IDE);
  EXPECT_EQ(info.tx_error_count, 8);
  EXPECT_EQ(errors[16].sof_ns, 616 * kBit);
  EXPECT_EQ(errors[17].sof_ns, (616 + 45) * kBit);

  const auto frames = rig.rec.all<can::BenchFrameEvent>();
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].sof_ns, 2725 * kBit);
  EXPECT_EQ(frames[0].eof_ns, 2773 * kBit);
  EXPECT_EQ(frames[0].errors, 32);
  EXPECT_EQ(frames[0].response_time_ns(), 2773 * kBit);
  // The receiver counted one error per attempt and one success: 32 - 1.
  EXPECT_EQ(rig.node(1).error_status().rec, 31);
  EXPECT_EQ(rig.node(0).error_status().tec, 0);
}

// A node alone on its wire (disconnected) sending 0x100: every attempt is an ACK error.
// (Nodes 1 and 2 stay on the bus, so node 1's frame is acknowledged by node 2.)
//   Active: ACK error ends at 54 bits (see AckErrorsAndThePassiveException), next SOF at 57.
//   16 attempts: TEC 128 at E_16 = 15*57 + 54 = 909 bits: error-passive.
//   Then TEC stays 128: passive ACK errors without dominant bits do not count.
TEST(BusErrors, DisconnectedNodeStopsAtErrorPassive) {
  BusRig rig(3, 7);
  rig.bus.disconnect(0);
  ASSERT_TRUE(rig.node(0).submit(0, can::Frame::make_data(0x100, {})));
  ASSERT_TRUE(rig.node(1).submit(0, can::Frame::make_data(0x200, {})));
  rig.sched.run_until(50'000'000);
  const auto states = rig.rec.all<can::BenchStateEvent>();
  ASSERT_EQ(states.size(), 2U);
  EXPECT_EQ(states[1].to, can::ControllerState::error_passive);
  EXPECT_EQ(states[1].time_ns, 909 * kBit);
  EXPECT_EQ(rig.node(0).error_status().tec, 128);
  EXPECT_EQ(rig.node(0).error_status().state, can::ControllerState::error_passive);
  // Node 1 sent its frame at t = 0 on the bus, unseen by node 0.
  const auto frames = rig.rec.all<can::BenchFrameEvent>();
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].node, 1);
  EXPECT_EQ(frames[0].sof_ns, 0);
  EXPECT_EQ(rig.node(0).frames_received(), 0U);
  for (const auto& e : rig.rec.all<can::BenchErrorEvent>()) EXPECT_EQ(e.segment, 1);
  // Reconnected, it is heard again and its frame goes through.
  rig.bus.reconnect(0);
  rig.sched.run_until(60'000'000);
  ASSERT_EQ(rig.rec.all<can::BenchFrameEvent>().size(), 2U);
  EXPECT_EQ(rig.rec.all<can::BenchFrameEvent>()[1].node, 0);
}

}  // namespace
}  // namespace hil::bench

namespace hil::bench {
namespace {

// Suspend transmission: node 0's 0x100 suffers 17 bit errors (times as in
// WarningPassiveBusOffAndRecoveryAtExactTimes): the 17th, passive, starts at 616 bits and
// ends at 650 (TEC 136). Node 0 may not start before 650 + 3 + 8 = 661 bits. Node 1 asks
// for 0x7FF (50 bits) at 650 bits; the bus is idle at 653 and node 1 starts there although
// its identifier is lower in priority: EOF 653 + 47 = 700. Node 0 follows at 703, EOF
// 703 + 48 = 751, without having lost an arbitration.
TEST(BusErrors, PassiveTransmitterSuspendsAndAnotherNodeGoesFirst) {
  BusRig rig(2, 7);
  FaultRule rule;
  rule.kind = ErrorKind::bit;
  rule.node = 0;
  rule.max_hits = 17;
  rig.bus.add_fault(rule);
  rig.node(0).submit(0, can::Frame::make_data(0x100, {}));
  rig.sched.schedule_at(650 * kBit, [&] { rig.node(1).submit(0, can::Frame::make_data(0x7FF, {})); });
  rig.sched.run_until(100'000'000);
  const auto errors = rig.rec.all<can::BenchErrorEvent>();
  ASSERT_EQ(errors.size(), 17U);
  EXPECT_EQ(errors[16].end_ns, 650 * kBit);
  EXPECT_EQ(errors[16].tec, 136);
  const auto frames = rig.rec.all<can::BenchFrameEvent>();
  ASSERT_EQ(frames.size(), 2U);
  EXPECT_EQ(frames[0].node, 1);
  EXPECT_EQ(frames[0].sof_ns, 653 * kBit);
  EXPECT_EQ(frames[0].eof_ns, 700 * kBit);
  EXPECT_EQ(frames[1].node, 0);
  EXPECT_EQ(frames[1].sof_ns, 703 * kBit);
  EXPECT_EQ(frames[1].eof_ns, 751 * kBit);
  EXPECT_EQ(frames[1].lost, 0);
  EXPECT_EQ(frames[1].errors, 17);
}

}  // namespace
}  // namespace hil::bench
