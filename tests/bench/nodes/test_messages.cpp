#include "bench/nodes/messages.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <random>
#include <span>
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

// Message TWICE (301, 3 bytes): X in byte 0, B in byte 1, and a second X in byte 2. The
// DBC reader refuses a name twice in a message, so the third signal is renamed by hand.
can::Database signal_named_twice() {
  can::Database db = can::parse_dbc(R"(BU_: A
BO_ 301 TWICE: 3 A
 SG_ X : 0|8@1+ (1,0) [0|0] "" A
 SG_ B : 8|8@1+ (1,0) [0|0] "" A
 SG_ Y : 16|8@1+ (1,0) [0|0] "" A
)", "twice.dbc");
  db.messages[0].signals[2].name = "X";
  return db;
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

TEST(CatalogueFrames, SignalsReadInAnyOrderHaveTheValuesOfTheWholeMessage) {
  // Every message of the catalogue, random payloads, its signals read in the message's
  // order, backwards, shuffled and repeated: each the value can::decode_message gives.
  const Catalogue& c = agv();
  std::mt19937_64 rng(19);
  Decoded d;
  for (const can::Message& m : c.db().messages) {
    for (int round = 0; round < 20; ++round) {
      std::array<std::uint8_t, 8> payload{};
      for (auto& byte : payload) byte = static_cast<std::uint8_t>(rng());
      ASSERT_TRUE(c.decode(can::Frame::make_data(m.id, std::span(payload.data(), m.dlc), m.extended), d)) << m.name;
      const std::vector<can::DecodedSignal> all = d.signals();
      std::vector<std::size_t> order(all.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
      if (round % 3 == 1) std::reverse(order.begin(), order.end());
      if (round % 3 == 2) std::shuffle(order.begin(), order.end(), rng);
      for (int pass = 0; pass < 2; ++pass) {
        for (const std::size_t i : order) {
          EXPECT_EQ(d.get(all[i].signal->name), all[i].value.physical) << m.name << "." << all[i].signal->name;
        }
      }
    }
  }
}

TEST(CatalogueFrames, ASignalNamedTwiceInAHandBuiltDatabaseReadsAsItsFirst) {
  // The DBC reader refuses a name twice in a message; a Database built by hand may hold
  // one. get() then reads the first, whatever was read before it.
  const Catalogue c(signal_named_twice());
  Decoded d;
  ASSERT_TRUE(c.decode(can::Frame::make_data(301, std::array<std::uint8_t, 3>{11, 22, 33}), d));
  EXPECT_EQ(d.get("B"), 22.0);
  EXPECT_EQ(d.get("X"), 11.0);
  EXPECT_EQ(d.get("X"), 11.0);
}

TEST(CatalogueFrames, AResolvedSignalReadsAsItsNameOverRandomPayloadsOfEveryMessage) {
  // The nodes resolve the signals they read once (Catalogue::resolve) and read frames
  // through them: for every signal of every message, the value get(name) gives.
  const Catalogue& c = agv();
  std::mt19937_64 rng(23);
  Decoded d;
  std::size_t reads = 0;
  for (const can::Message& m : c.db().messages) {
    for (const can::Signal& s : m.signals) {
      const can::Signal* r = c.resolve(m, s.name);
      ASSERT_EQ(r, &s) << m.name << "." << s.name;
    }
    EXPECT_EQ(c.resolve(m, "NoSuchSignal"), nullptr);
    for (int round = 0; round < 20; ++round) {
      std::array<std::uint8_t, 8> payload{};
      for (auto& byte : payload) byte = static_cast<std::uint8_t>(rng());
      ASSERT_TRUE(c.decode(can::Frame::make_data(m.id, std::span(payload.data(), m.dlc), m.extended), d)) << m.name;
      for (const can::Signal& s : m.signals) {
        // A multiplexed signal outside the group the frame selects is refused both ways.
        auto read = [&](auto&& how) -> std::optional<double> {
          try {
            return how();
          } catch (const std::out_of_range&) {
            return std::nullopt;
          }
        };
        const std::optional<double> by_name = read([&] { return d.get(std::string_view(s.name)); });
        EXPECT_EQ(read([&] { return d.get(s); }), by_name) << m.name << "." << s.name;
        EXPECT_EQ(read([&] { return d.get(&s, "NoSuchSignal"); }), by_name) << m.name << "." << s.name;
        reads += by_name ? 1 : 0;
      }
      // Null: read by the name given, which throws for a name the message lacks.
      EXPECT_THROW((void)d.get(nullptr, "NoSuchSignal"), std::out_of_range);
    }
  }
  EXPECT_GT(reads, 1000U);
}

TEST(CatalogueFrames, AResolvedMultiplexedSignalOutsideTheSelectedGroupIsRefusedAsByName) {
  const Catalogue c(can::parse_dbc(R"(BU_: A
BO_ 300 MUX: 8 A
 SG_ Sel M : 0|2@1+ (1,0) [0|0] "" A
 SG_ X m0 : 8|16@1- (0.01,0) [0|0] "m" A
 SG_ Y m1 : 8|16@1- (0.01,0) [0|0] "m" A
)", "mux.dbc"));
  const can::Message& m = c.message("MUX");
  const can::Signal* x = c.resolve(m, "X");
  const can::Signal* y = c.resolve(m, "Y");
  ASSERT_NE(x, nullptr);
  ASSERT_NE(y, nullptr);
  Decoded d;
  ASSERT_TRUE(c.decode(c.encode("MUX", {{"Sel", 1}, {"Y", -1.0}}), d));
  EXPECT_DOUBLE_EQ(d.get(*y), -1.0);
  EXPECT_THROW((void)d.get(*x), std::out_of_range);
  ASSERT_TRUE(c.decode(c.encode("MUX", {{"Sel", 0}, {"X", 2.5}}), d));
  EXPECT_DOUBLE_EQ(d.get(*x), 2.5);
  EXPECT_THROW((void)d.get(*y), std::out_of_range);
}

TEST(CatalogueFrames, ASignalNamedTwiceInAHandBuiltDatabaseIsNotResolvedAndReadsByName) {
  // Resolving the first of two signals of one name would be right here, but a message
  // without unique names is read by name, as it always was.
  const Catalogue c(signal_named_twice());
  const can::Message& m = c.message("TWICE");
  EXPECT_EQ(c.resolve(m, "X"), nullptr);
  EXPECT_EQ(c.resolve(m, "B"), nullptr);
  Decoded d;
  ASSERT_TRUE(c.decode(can::Frame::make_data(301, std::array<std::uint8_t, 3>{11, 22, 33}), d));
  EXPECT_EQ(d.get(c.resolve(m, "X"), "X"), 11.0);
  EXPECT_EQ(d.get(c.resolve(m, "B"), "B"), 22.0);
}

}  // namespace
