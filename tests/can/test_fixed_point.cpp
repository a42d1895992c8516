#include "can/fixed_point.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

namespace hil::can {
namespace {

constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();  // 9223372036854775807

TEST(ScanDecimal, CountsDigitsAndStopsAtTheFirstOther) {
  const DecimalDigits d = scan_decimal("1436509052.249713) can0");
  EXPECT_EQ(d.whole, 1436509052U);
  EXPECT_EQ(d.whole_digits, 10U);
  EXPECT_TRUE(d.point);
  EXPECT_EQ(d.fraction, 249713U);
  EXPECT_EQ(d.fraction_digits, 6U);
  EXPECT_EQ(d.fraction_begin(), 11U);
  EXPECT_EQ(d.length, 17U);
  EXPECT_FALSE(d.whole_overflow);

  const DecimalDigits whole = scan_decimal("12-05");
  EXPECT_EQ(whole.whole, 12U);
  EXPECT_FALSE(whole.point);
  EXPECT_EQ(whole.length, 2U);

  const DecimalDigits none = scan_decimal(".5");
  EXPECT_EQ(none.whole_digits, 0U);
  EXPECT_TRUE(none.point);
  EXPECT_EQ(none.fraction, 5U);
  EXPECT_EQ(none.length, 2U);

  const DecimalDigits empty_fraction = scan_decimal("7.)");
  EXPECT_TRUE(empty_fraction.point);
  EXPECT_EQ(empty_fraction.fraction_digits, 0U);
  EXPECT_EQ(empty_fraction.length, 2U);
}

TEST(ScanDecimal, MoreThan19WholeDigitsOverflowAndAreStillCounted) {
  const DecimalDigits d = scan_decimal("12345678901234567890.5");
  EXPECT_TRUE(d.whole_overflow);
  EXPECT_EQ(d.whole_digits, 20U);
  EXPECT_EQ(d.fraction_digits, 1U);
  EXPECT_EQ(d.length, 22U);
  std::int64_t v = 42;
  EXPECT_FALSE(fixed_point_value(d, 0, v));
  EXPECT_EQ(v, 42);
  EXPECT_FALSE(scan_decimal("9999999999999999999").whole_overflow);  // 19 digits fit in uint64
}

TEST(FixedPointValue, ScalesTheFraction) {
  std::int64_t v = 0;
  ASSERT_TRUE(fixed_point_value(scan_decimal("12.5"), 9, v));
  EXPECT_EQ(v, 12'500'000'000);
  ASSERT_TRUE(fixed_point_value(scan_decimal("1436509052.249713"), 9, v));
  EXPECT_EQ(v, 1'436'509'052'249'713'000);
  ASSERT_TRUE(fixed_point_value(scan_decimal("1234.000567"), 6, v));
  EXPECT_EQ(v, 1'234'000'567);
  ASSERT_TRUE(fixed_point_value(scan_decimal("7"), 6, v));
  EXPECT_EQ(v, 7'000'000);
  ASSERT_TRUE(fixed_point_value(scan_decimal("0.000000001"), 9, v));
  EXPECT_EQ(v, 1);
}

TEST(FixedPointValue, AcceptsExactlyWhatInt64Holds) {
  std::int64_t v = 0;
  ASSERT_TRUE(fixed_point_value(scan_decimal("9223372036.854775807"), 9, v));
  EXPECT_EQ(v, kMax);
  ASSERT_TRUE(fixed_point_value(scan_decimal("9223372036854.775807"), 6, v));
  EXPECT_EQ(v, kMax);
  ASSERT_TRUE(fixed_point_value(scan_decimal("9223372036854775807"), 0, v));
  EXPECT_EQ(v, kMax);
  v = 42;
  EXPECT_FALSE(fixed_point_value(scan_decimal("9223372036.854775808"), 9, v));
  EXPECT_FALSE(fixed_point_value(scan_decimal("9223372037.0"), 9, v));
  EXPECT_FALSE(fixed_point_value(scan_decimal("9223372036854.775808"), 6, v));
  EXPECT_FALSE(fixed_point_value(scan_decimal("9223372036854775808"), 0, v));
  EXPECT_FALSE(fixed_point_value(scan_decimal("18446744073709551615"), 0, v));  // uint64 max, 20 digits
  EXPECT_FALSE(fixed_point_value(9'999'999'999'999'999'999ULL, 0, 0, 0, v));     // above int64, 19 digits
  EXPECT_EQ(v, 42);  // unchanged by every refusal
}

TEST(FixedPointValue, RefusesMoreDecimalsThanTheScaleOrAFractionBeyondItsDigits) {
  std::int64_t v = 42;
  EXPECT_FALSE(fixed_point_value(scan_decimal("1.1234567"), 6, v));
  EXPECT_FALSE(fixed_point_value(scan_decimal("1.1234567890"), 9, v));
  EXPECT_FALSE(fixed_point_value(1, 10, 1, 9, v));  // 10 is no 1-digit fraction
  EXPECT_FALSE(fixed_point_value(1, 0, 0, 19, v));  // 10^19 is beyond int64
  EXPECT_EQ(v, 42);
}

TEST(FixedPointValue, IsAConstantExpression) {
  constexpr auto value = [] {
    std::int64_t v = 0;
    return fixed_point_value(scan_decimal("2.25"), 2, v) ? v : -1;
  }();
  static_assert(value == 225);
  EXPECT_EQ(value, 225);
}

}  // namespace
}  // namespace hil::can
