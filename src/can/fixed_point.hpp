#pragma once
// Fixed-point decimals of trace files, read without floating point: candump's
// "1436509052.249713" seconds, candump -ta/-td screen times, TRC offsets in ms
// ("1234.567") and TRC start times in days ("46006.1234567890"). One scanner for the
// digits and one guard for what fits in int64, so that every reader accepts exactly the
// times int64 nanoseconds hold. Written here because no Debian library parses decimal
// fixed point into integers (std::from_chars has no scale).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>

namespace hil::can {

/// Digits, optionally '.' and more digits, as scan_decimal() found them.
struct DecimalDigits {
  std::uint64_t whole = 0;          // value of the digits before the point
  std::uint64_t fraction = 0;       // value of the digits after it (the first 19 of them)
  std::size_t whole_digits = 0;     // how many; more than 19 sets whole_overflow
  std::size_t fraction_digits = 0;  // how many, all of them
  bool whole_overflow = false;      // `whole` holds no such value (over 19 digits)
  bool point = false;               // a '.' followed the whole digits
  std::size_t length = 0;           // characters taken: whole digits, '.', fraction digits
  std::size_t fraction_begin() const { return whole_digits + 1; }
};

inline constexpr std::size_t kMaxExactDigits = 19;  // every 19-digit number fits in uint64

/// Reads ASCII digits, then '.' and digits if a '.' follows, from the start of `s`;
/// stops at the first other character (length tells where). Never fails: callers judge
/// the counts with their own messages.
constexpr DecimalDigits scan_decimal(std::string_view s) {
  DecimalDigits d;
  std::size_t i = 0;
  for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i) {
    if (i < kMaxExactDigits) d.whole = d.whole * 10 + static_cast<std::uint64_t>(s[i] - '0');
  }
  d.whole_digits = i;
  d.whole_overflow = i > kMaxExactDigits;
  if (i < s.size() && s[i] == '.') {
    d.point = true;
    const std::size_t begin = ++i;
    for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i) {
      if (i - begin < kMaxExactDigits) d.fraction = d.fraction * 10 + static_cast<std::uint64_t>(s[i] - '0');
    }
    d.fraction_digits = i - begin;
  }
  d.length = i;
  return d;
}

inline constexpr std::int64_t kPow10[19] = {1,
                                            10,
                                            100,
                                            1'000,
                                            10'000,
                                            100'000,
                                            1'000'000,
                                            10'000'000,
                                            100'000'000,
                                            1'000'000'000,
                                            10'000'000'000,
                                            100'000'000'000,
                                            1'000'000'000'000,
                                            10'000'000'000'000,
                                            100'000'000'000'000,
                                            1'000'000'000'000'000,
                                            10'000'000'000'000'000,
                                            100'000'000'000'000'000,
                                            1'000'000'000'000'000'000};

/// whole x 10^scale + fraction (of `fraction_digits` decimals) in units of 10^-scale, e.g.
/// seconds 12, fraction 5 of 1 digit, scale 9: 12'500'000'000 ns. False when the fraction
/// has more decimals than the scale, or the value is beyond int64; `out` is then unchanged.
constexpr bool fixed_point_value(std::uint64_t whole, std::uint64_t fraction, std::size_t fraction_digits,
                                 std::size_t scale, std::int64_t& out) {
  if (scale > 18 || fraction_digits > scale) return false;
  const std::int64_t unit = kPow10[scale];
  if (fraction >= static_cast<std::uint64_t>(kPow10[fraction_digits])) return false;
  if (whole > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) return false;
  const std::int64_t f = static_cast<std::int64_t>(fraction) * kPow10[scale - fraction_digits];
  std::int64_t w = 0;
  std::int64_t sum = 0;
  if (__builtin_mul_overflow(static_cast<std::int64_t>(whole), unit, &w) || __builtin_add_overflow(w, f, &sum)) {
    return false;
  }
  out = sum;
  return true;
}

/// The same for what scan_decimal() found (false also when it overflowed).
constexpr bool fixed_point_value(const DecimalDigits& d, std::size_t scale, std::int64_t& out) {
  return !d.whole_overflow && fixed_point_value(d.whole, d.fraction, d.fraction_digits, scale, out);
}

}  // namespace hil::can
