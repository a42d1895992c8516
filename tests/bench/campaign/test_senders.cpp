#include "bench/campaign/senders.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>

#include "can/dbc.hpp"

// Whose frame it is, when several real nodes share one SocketCAN interface: the
// catalogue's senders, IssuingNode where several may send, and the ambiguity refused when
// the campaign is read.

namespace hil::bench {
namespace {

const Catalogue& agv() {
  static const Catalogue c(default_dbc_path());
  return c;
}

can::Frame frame(std::uint32_t id, std::array<std::uint8_t, 8> data = {}) { return can::Frame::make_data(id, data); }

TEST(RealSenders, EachFrameIsItsSendersByTheCatalogue) {
  const RealSenders s(agv(), {3, 2});
  EXPECT_TRUE(s.ambiguities().empty());
  EXPECT_EQ(s.nodes(), (std::vector<int>{2, 3}));
  EXPECT_EQ(s.sender(frame(0x062)), 2);  // WHEEL2_STATUS: BO_ ... WHEEL2
  EXPECT_EQ(s.sender(frame(0x063)), 3);  // WHEEL3_STATUS
  EXPECT_EQ(s.sender(frame(0x102)), 2);  // HEARTBEAT_N2
  EXPECT_EQ(s.sender(frame(0x103)), 3);
  // Another node's message, an identifier the catalogue lacks: no real node's.
  EXPECT_EQ(s.sender(frame(0x061)), 0);  // WHEEL1_STATUS
  EXPECT_EQ(s.sender(frame(0x080)), 0);  // IMU_MOTION
  EXPECT_EQ(s.sender(frame(0x3AB)), 0);
  EXPECT_EQ(s.sender(can::Frame::make_data(0x062, std::array<std::uint8_t, 8>{}, true)), 0);  // extended 0x062
}

TEST(RealSenders, AMessageEveryNodeMaySendIsToldByItsIssuingNode) {
  const RealSenders s(agv(), {2, 3});
  // TASK (0x020): IssuingNode in bits 4..7; BO_TX_BU_ names every node.
  EXPECT_EQ(s.sender(frame(0x020, {0x21})), 2);
  EXPECT_EQ(s.sender(frame(0x020, {0x31})), 3);
  EXPECT_EQ(s.sender(frame(0x020, {0x11})), 0);  // node 1's: emulated, not here
  EXPECT_EQ(s.sender(frame(0x020, {0xF1})), 0);  // the bench's number
  // WHEEL_MODE_CMD (0x200): IssuingNode in byte 1.
  EXPECT_EQ(s.sender(frame(0x200, {0, 3})), 3);
  can::Frame remote = can::Frame::make_remote(0x020, 8);
  EXPECT_EQ(s.sender(remote), 0);
}

constexpr const char* kSharedStatus = R"(VERSION ""
BU_: WHEEL1 WHEEL2 WHEEL3 WHEEL4 IMU LASER RFWIRE ULTRASONIC
BO_ 98 WHEEL_STATUS: 8 WHEEL2
 SG_ Rate : 0|16@1+ (1,0) [0|65535] "" WHEEL1
BO_ 32 TASK: 8 WHEEL1
 SG_ IssuingNode : 4|4@1+ (1,0) [0|15] "" WHEEL1
BO_ 64 DEBUG: 8 IMU
 SG_ Code : 0|8@1+ (1,0) [0|255] "" WHEEL1
BO_TX_BU_ 98 : WHEEL2,WHEEL3;
BO_TX_BU_ 32 : WHEEL1,WHEEL2,WHEEL3;
)";

TEST(RealSenders, AMessageTwoRealNodesMaySendWithoutIssuingNodeIsAnAmbiguity) {
  const Catalogue cat(can::parse_dbc(kSharedStatus, "shared.dbc"));
  const RealSenders both(cat, {2, 3});
  ASSERT_EQ(both.ambiguities().size(), 1U);
  EXPECT_EQ(both.ambiguities()[0],
            "0x062 WHEEL_STATUS may be sent by nodes 2 and 3 and carries no IssuingNode signal to tell which");
  EXPECT_EQ(both.sender(frame(0x062)), 0);       // never guessed
  EXPECT_EQ(both.sender(frame(0x020, {0x30})), 3);  // TASK is told apart
  // With only one of them real, the same catalogue is unambiguous.
  const RealSenders one(cat, {2, 5});
  EXPECT_TRUE(one.ambiguities().empty());
  EXPECT_EQ(one.sender(frame(0x062)), 2);
  EXPECT_EQ(one.sender(frame(0x040)), 5);  // DEBUG: BO_ ... IMU
}

constexpr const char* kTwoOnCan1 =
    "campaign: two\n"
    "scenarios:\n"
    "  - name: a\n"
    "    world: {width_m: 10, length_m: 6}\n"
    "    start: {x_m: 1, y_m: 1}\n"
    "    mission: [{go_to: [3, 1]}]\n"
    "    nodes:\n"
    "      external:\n"
    "        2: socketcan:can1\n"
    "        3: {socketcan: can1, io: socketcan:vcan0}\n"
    "        5: socketcan:can2\n";

TEST(CheckRealNodes, TwoWheelNodesOnOneInterfacePassWithTheAgvCatalogue) {
  const Campaign c = parse_campaign(kTwoOnCan1, "two.yaml");
  EXPECT_EQ(real_nodes_on(c.scenarios[0], "can1"), (std::vector<int>{2, 3}));
  EXPECT_EQ(real_nodes_on(c.scenarios[0], "can2"), (std::vector<int>{5}));
  EXPECT_TRUE(check_real_nodes(c, agv()).empty());
}

TEST(CheckRealNodes, AnAmbiguousMessageFailsAtTheSecondNodesEntry) {
  const Campaign c = parse_campaign(kTwoOnCan1, "two.yaml");
  const Catalogue cat(can::parse_dbc(kSharedStatus, "shared.dbc"));
  const std::vector<std::string> errors = check_real_nodes(c, cat);
  ASSERT_EQ(errors.size(), 1U);
  EXPECT_EQ(errors[0],
            "two.yaml:10:12: error: scenarios[a].nodes.external.3: nodes 2 and 3 are real nodes on can1: 0x062 "
            "WHEEL_STATUS may be sent by nodes 2 and 3 and carries no IssuingNode signal to tell which");
}

}  // namespace
}  // namespace hil::bench
