#include "bench/nodes/messages.hpp"

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "can/dbc.hpp"

#include <gtest/gtest.h>

namespace {

using namespace hil::bench;
namespace can = hil::can;

const Catalogue& agv() {
  static const Catalogue c(AGV_FIXTURES_DIR "/agv.dbc");
  return c;
}

TEST(CatalogueNames, NodeNumbersFollowTheOrderOfBU) {
  // agv.dbc: BU_: WHEEL1 WHEEL2 WHEEL3 WHEEL4 IMU LASER RFWIRE ULTRASONIC BENCH
  const auto& nodes = agv().db().nodes;
  ASSERT_GE(nodes.size(), static_cast<std::size_t>(kNodeCount));
  for (int n = 1; n <= kNodeCount; ++n) {
    EXPECT_EQ(agv().node_number(nodes[static_cast<std::size_t>(n - 1)].name), n);
  }
  EXPECT_EQ(agv().node_number("IMU"), 5);
  EXPECT_EQ(agv().node_number("ULTRASONIC"), 8);
}

TEST(CatalogueNames, NodesBeyondTheEighthAndUnknownNamesHaveNoNumber) {
  EXPECT_EQ(agv().node_number("BENCH"), 0);  // ninth in BU_
  EXPECT_EQ(agv().node_number("WHEEL9"), 0);
  EXPECT_EQ(agv().node_number(""), 0);
}

TEST(CatalogueNames, TaskNamesComeFromTheValueTable) {
  using namespace agv_names;
  EXPECT_EQ(agv().value_name(kTask, kTaskSignal, 0), "Idle");
  EXPECT_EQ(agv().value_name(kTask, kTaskSignal, 4), "HomeToCharger");
  EXPECT_EQ(agv().value_name(kTask, kTaskSignal, 9), "WaitForRecovery");
  EXPECT_EQ(agv().value_name(kTask, kTaskSignal, 10), "?");  // not in VAL_
  EXPECT_EQ(agv().value_name(kTask, "TaskSequence", 1), "?");  // no value table
  EXPECT_EQ(agv().value_of(kTask, kTaskSignal, kHomeToCharger), 4);
  EXPECT_THROW(agv().value_of(kTask, kTaskSignal, "Fly"), std::out_of_range);
}

TEST(CatalogueNames, TheWatchedMessagesAreInTheCatalogue) {
  using namespace agv_names;
  for (int w = 1; w <= 4; ++w) EXPECT_NO_THROW(agv().message(wheel_command(w))) << w;
  for (int n = 1; n <= kNodeCount; ++n) EXPECT_NO_THROW(agv().message(heartbeat(n))) << n;
  EXPECT_NE(agv().message(kImuMotion).find_signal(kSlipDetected), nullptr);
  EXPECT_NE(agv().message(kTask).find_signal(kIssuingNode), nullptr);
  EXPECT_THROW(agv().message(wheel_command(5)), std::out_of_range);
}

TEST(CatalogueFrames, ASignalIsDecodedWhenAskedForAsTheWholeMessageDecodesIt) {
  const Catalogue& c = agv();
  const can::Frame f = c.encode("IMU_MOTION", {{"AccelX", -0.25}, {"YawRate", 0.5}, {"SlipDetected", 1}});
  Decoded d;
  ASSERT_TRUE(c.decode(f, d));
  ASSERT_EQ(d.message, &c.message("IMU_MOTION"));
  const std::vector<can::DecodedSignal> all = d.signals();
  ASSERT_EQ(all.size(), d.message->signals.size());
  for (const auto& s : all) EXPECT_EQ(d.get(s.signal->name), s.value.physical) << s.signal->name;
  EXPECT_TRUE(d.flag("SlipDetected"));
  EXPECT_THROW((void)d.get("TargetSpeed"), std::out_of_range);  // not a signal of IMU_MOTION
  // An identifier the catalogue does not know: no message, and every signal unknown.
  EXPECT_FALSE(c.decode(can::Frame::make_data(0x7FF, std::array<std::uint8_t, 8>{}), d));
  EXPECT_EQ(d.message, nullptr);
  EXPECT_THROW((void)d.get("AccelX"), std::out_of_range);
}

TEST(CatalogueFrames, APayloadShorterThanTheMessageIsRefusedWhenRead) {
  const Catalogue& c = agv();
  const can::Message& m = c.message("IMU_MOTION");
  Decoded d;
  EXPECT_THROW((void)c.decode(can::Frame::make_data(m.id, std::array<std::uint8_t, 2>{}), d), std::invalid_argument);
  EXPECT_NO_THROW((void)c.decode(can::Frame::make_data(m.id, std::array<std::uint8_t, 8>{}), d));
}

TEST(CatalogueFrames, AMultiplexedSignalIsThereOnlyInTheGroupTheFrameSelects) {
  const Catalogue c(can::parse_dbc(R"(BU_: A
BO_ 300 MUX: 8 A
 SG_ Sel M : 0|2@1+ (1,0) [0|0] "" A
 SG_ X m0 : 8|16@1- (0.01,0) [0|0] "m" A
 SG_ Y m1 : 8|16@1- (0.01,0) [0|0] "m" A
)", "mux.dbc"));
  Decoded d;
  ASSERT_TRUE(c.decode(c.encode("MUX", {{"Sel", 1}, {"Y", -1.0}}), d));
  EXPECT_DOUBLE_EQ(d.get("Y"), -1.0);
  EXPECT_THROW((void)d.get("X"), std::out_of_range);
  ASSERT_TRUE(c.decode(c.encode("MUX", {{"Sel", 0}, {"X", 2.5}}), d));
  EXPECT_DOUBLE_EQ(d.get("X"), 2.5);
  EXPECT_THROW((void)d.get("Y"), std::out_of_range);
  EXPECT_EQ(d.signals().size(), 2U);
}

TEST(CatalogueFrames, ACachedEncoderFollowsTheMessageAndSignalsOfEachCall) {
  const Catalogue& c = agv();
  EncoderCache cache;
  // The same call site with another message or other signals gets that frame, not the
  // first call's layout.
  for (int round = 0; round < 2; ++round) {
    for (int w = 1; w <= 4; ++w) {
      const std::string name = agv_names::wheel_command(w);
      EXPECT_EQ(c.encode(cache, name, {{"TargetSpeed", 1.5 * w}, {"Enable", 1}}),
                c.encode(name, {{"TargetSpeed", 1.5 * w}, {"Enable", 1}}));
      EXPECT_EQ(c.encode(cache, name, {{"Enable", 1}, {"AccelLimit", 7.0}}),
                c.encode(name, {{"Enable", 1}, {"AccelLimit", 7.0}}));
    }
  }
  // Out of range: clamped to the signal's range, as the uncached encode does.
  EXPECT_EQ(c.encode(cache, "WHEEL1_CMD", {{"TargetSpeed", 1e6}}), c.encode("WHEEL1_CMD", {{"TargetSpeed", 30.0}}));
  EXPECT_THROW((void)c.encode(cache, "WHEEL1_CMD", {{"Nope", 1}}), can::EncodeError);
  EXPECT_THROW((void)c.encode(cache, "NO_SUCH_MESSAGE", {{"Enable", 1}}), std::out_of_range);
}

}  // namespace
