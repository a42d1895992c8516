#include "analyzer/buses.hpp"

#include <gtest/gtest.h>

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace hil::analyzer {
namespace {

Record data(TimeNs t, std::uint32_t id) {
  Record r;
  const std::uint8_t bytes[8] = {};
  r.frame.time_ns = t;
  r.frame.frame = can::Frame::make_data(id, bytes);
  return r;
}

TEST(Bitrates, OneForAllAndOnePerBus) {
  const BitrateOptions o = parse_bitrates({"can0=125000", "can1=500000", "250000"});
  EXPECT_EQ(o.for_bus("can0"), 125000);
  EXPECT_EQ(o.for_bus("can1"), 500000);
  EXPECT_EQ(o.for_bus("vcan7"), 250000);
  EXPECT_EQ(parse_bitrates({}).for_bus("can0"), 125000);
}

TEST(Bitrates, MalformedValuesAreRefusedByName) {
  EXPECT_THROW(parse_bitrates({"can0=fast"}), std::invalid_argument);
  EXPECT_THROW(parse_bitrates({"=500000"}), std::invalid_argument);
  EXPECT_THROW(parse_bitrates({"2000000"}), std::invalid_argument);
  try {
    parse_bitrates({"can1=12"});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("got 'can1=12'"), std::string::npos);
  }
}

TEST(Bitrates, DataBitratesOneForAllAndOnePerBus) {
  BitrateOptions o = parse_bitrates({"500000"});
  EXPECT_EQ(o.data_for_bus("can0"), 0);  // none given: the bus's bitrate
  parse_data_bitrates(o, {"can1=4000000", "2000000"});
  EXPECT_EQ(o.data_for_bus("can0"), 2'000'000);
  EXPECT_EQ(o.data_for_bus("can1"), 4'000'000);
  EXPECT_THROW(parse_data_bitrates(o, {"can1=30000000"}), std::invalid_argument);
  EXPECT_THROW(parse_data_bitrates(o, {"=2000000"}), std::invalid_argument);
  try {
    parse_data_bitrates(o, {"can2=fast"});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--data-bitrate expects"), std::string::npos) << e.what();
  }
}

// Two FD buses at one nominal and two data bitrates: each bus's FD frame takes its own
// data-phase time. A 64-byte base FD frame with BRS, zero bytes: its exact length is the
// same on both buses, its data bits at 2 and at 4 Mbit/s.
TEST(BusSet, EachBusHasItsOwnDataBitrate) {
  BitrateOptions rates = parse_bitrates({"500000"});
  parse_data_bitrates(rates, {"can0=2000000", "can1=4000000"});
  BusSet set(MetricsConfig{}, rates, {}, nullptr);
  const std::array<std::uint8_t, 64> zeros{};
  for (const TimeNs t : {TimeNs{1'000'000}, TimeNs{11'000'000}}) {
    for (const char* bus : {"can0", "can1"}) {
      Record r;
      r.frame.time_ns = t;
      r.frame.frame = can::Frame::make_fd(0x100, zeros, false, true);
      set.add(bus, r);
    }
  }
  EXPECT_EQ(set.data_bitrate("can0"), 2'000'000);
  EXPECT_EQ(set.data_bitrate("can1"), 4'000'000);
  const auto m = set.finish();
  ASSERT_EQ(m.size(), 2U);
  EXPECT_EQ(m[0].bus.data_bitrate_bps, 2'000'000);
  EXPECT_EQ(m[1].bus.data_bitrate_bps, 4'000'000);
  EXPECT_EQ(m[0].bus.bits_data, m[1].bus.bits_data);
  EXPECT_GT(m[0].bus.bits_data, 0U);
  // The same bits, twice the data bitrate: a lower load on can1.
  EXPECT_LT(m[1].bus.load_mean_exact, m[0].bus.load_mean_exact);
}

// The defect: frames of can0 and can10 were one bus (0x101 every 60 us, load above 100 %).
TEST(BusSet, EachInterfaceIsItsOwnBusAtItsOwnBitrate) {
  BusSet set(MetricsConfig{}, parse_bitrates({"can10=500000"}), {}, nullptr);
  for (int i = 0; i < 10; ++i) {
    set.add("can0", data(i * 10'000'000, 0x101));
    set.add("can10", data(i * 10'000'000 + 60'000, 0x101));
  }
  ASSERT_EQ(set.names(), (std::vector<std::string>{"can0", "can10"}));
  const auto m = set.finish();
  ASSERT_EQ(m.size(), 2U);
  EXPECT_EQ(m[0].bus.frames, 10U);
  EXPECT_EQ(m[1].bus.frames, 10U);
  EXPECT_EQ(m[0].bus.bitrate_bps, 125000);
  EXPECT_EQ(m[1].bus.bitrate_bps, 500000);
  ASSERT_EQ(m[0].ids.size(), 1U);
  EXPECT_EQ(m[0].ids[0].period_mean_ns, 10'000'000);
}

TEST(BusSet, OnlySelectedBusesAreAnalysed) {
  BusSet set(MetricsConfig{}, BitrateOptions{}, {"can1"}, nullptr);
  set.add("can0", data(0, 0x100));
  set.add("can1", data(1, 0x100));
  set.add("can0", data(2, 0x100));
  EXPECT_EQ(set.names(), (std::vector<std::string>{"can1"}));
  EXPECT_EQ(set.all_names(), (std::vector<std::string>{"can1", "can0"}));
  EXPECT_EQ(set.skipped_records(), 2U);
}

TEST(BusSet, RoutedRecordsGoWhereTheirNamesSendThem) {
  // Two sources numbering the same buses differently, one bus unselected: the routed
  // adds give the buses, frames, identifiers and skipped count of adds by name.
  const std::vector<std::string> names{"can0", "can1", "vcan2"};
  BusSet by_name(MetricsConfig{}, BitrateOptions{}, {"can1", "vcan2"}, nullptr);
  BusSet routed(MetricsConfig{}, BitrateOptions{}, {"can1", "vcan2"}, nullptr);
  for (int source = 0; source < 2; ++source) {
    BusSet::Route route;
    for (int i = 0; i < 300; ++i) {
      const std::size_t bus = static_cast<std::size_t>((i * 7 + source) % 3);
      const std::size_t number = source == 0 ? bus : 2 - bus;  // the second source counts backwards
      const Record r = data(source * 10'000'000'000LL + i * 1'000'000, 0x100 + static_cast<std::uint32_t>(bus) * 16 + i % 5);
      by_name.add(names[bus], r);
      routed.add(route, number, names[bus], r);
    }
  }
  EXPECT_EQ(routed.names(), by_name.names());
  EXPECT_EQ(routed.all_names(), by_name.all_names());
  EXPECT_EQ(routed.skipped_records(), by_name.skipped_records());
  EXPECT_EQ(routed.skipped_records(), 200U);
  const auto a = routed.finish();
  const auto b = by_name.finish();
  ASSERT_EQ(a.size(), 2U);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].bus.frames, b[k].bus.frames);
    EXPECT_EQ(a[k].bus.bits_exact, b[k].bus.bits_exact);
    ASSERT_EQ(a[k].ids.size(), b[k].ids.size());
    for (std::size_t j = 0; j < a[k].ids.size(); ++j) {
      EXPECT_EQ(a[k].ids[j].id, b[k].ids[j].id);
      EXPECT_EQ(a[k].ids[j].count, b[k].ids[j].count);
    }
  }
  EXPECT_EQ(a[0].bus.frames, 200U);
}

}  // namespace
}  // namespace hil::analyzer
