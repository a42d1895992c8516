#pragma once
// A fixed-size log-linear histogram of non-negative durations in ns, for percentiles over
// millions of samples without storing them: values below 64 ns are exact, larger ones fall
// into 64 sub-buckets per power of two (relative bucket width 1/64, so a percentile is
// within 1.6 % of the true sample). Minimum, maximum, count and sum are exact. Buckets are
// stored per power of two, allocated when first used (512 bytes each): a histogram costs
// what its samples' range needs, about 1 KB empty, so one per identifier stays small.
// Written by hand: no Debian package offers an HDR-style histogram for C++.

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <limits>
#include <vector>

namespace hil::analyzer {

/// Exact wide sums (sums of durations, of squared periods): GCC's and Clang's 128-bit integer.
__extension__ typedef __int128 Int128;
__extension__ typedef unsigned __int128 UInt128;

class DurationHistogram {
 public:
  static constexpr int kSubBits = 6;
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kMaxExponent = 46;  // 2^46 ns = 19.5 h; larger values saturate
  static constexpr int kBuckets = (kMaxExponent - kSubBits + 2) * kSub;

  /// Inline: three or more samples per frame go through it.
  void add(std::int64_t value_ns) {
    if (value_ns < 0) value_ns = 0;
    const int b = bucket_of(value_ns);
    auto& chunk = chunks_[static_cast<std::size_t>(b / kSub)];
    if (chunk.empty()) [[unlikely]] chunk.assign(kSub, 0);
    ++chunk[static_cast<std::size_t>(b % kSub)];
    min_ = std::min(min_, value_ns);
    max_ = std::max(max_, value_ns);
    ++count_;
    sum_ += value_ns;
  }
  /// Adds every sample of `other` (bucket by bucket; min, max, count and sum exact).
  void merge(const DurationHistogram& other);

  std::uint64_t count() const { return count_; }
  std::int64_t min() const { return count_ ? min_ : 0; }
  std::int64_t max() const { return count_ ? max_ : 0; }
  double mean() const { return count_ ? static_cast<double>(sum_) / static_cast<double>(count_) : 0.0; }
  /// The p-quantile (0 <= p <= 1) by the nearest-rank rule, as the midpoint of its bucket
  /// clamped to [min, max]; 0 when empty.
  std::int64_t quantile(double p) const;

  static int bucket_of(std::int64_t value_ns) {
    if (value_ns < kSub) return value_ns < 0 ? 0 : static_cast<int>(value_ns);
    const auto v = static_cast<std::uint64_t>(value_ns);
    const int exponent = 63 - std::countl_zero(v);  // >= kSubBits
    if (exponent > kMaxExponent) return kBuckets - 1;
    const int mantissa = static_cast<int>((v >> (exponent - kSubBits)) & (kSub - 1));
    return (exponent - kSubBits + 1) * kSub + mantissa;
  }
  static std::int64_t bucket_low(int bucket);
  static std::int64_t bucket_high(int bucket);  // exclusive

  /// Samples in one bucket.
  std::uint64_t bucket(int b) const {
    const auto& chunk = chunks_[static_cast<std::size_t>(b / kSub)];
    return chunk.empty() ? 0 : chunk[static_cast<std::size_t>(b % kSub)];
  }

 private:
  static constexpr int kChunks = kBuckets / kSub;
  // The figures every add() updates first, in one cache line.
  std::uint64_t count_ = 0;
  Int128 sum_ = 0;  // exact: histograms merged in any order give the same mean
  // Of the samples so far; the identities of min and max while there is none.
  std::int64_t min_ = std::numeric_limits<std::int64_t>::max();
  std::int64_t max_ = std::numeric_limits<std::int64_t>::min();
  std::array<std::vector<std::uint64_t>, kChunks> chunks_{};
};

/// Samples regrouped into equal bins from the smallest to the largest (each fine bucket
/// counted at its low edge, clamped to [min, max]): what a report draws as a histogram.
struct LinearBins {
  std::int64_t low_ns = 0, width_ns = 0;  // bin i covers [low + i width, low + (i + 1) width)
  std::vector<std::uint64_t> counts;
};
/// `bins` bins (at least 1) of `h`; empty when `h` is.
LinearBins linear_bins(const DurationHistogram& h, int bins);

}  // namespace hil::analyzer
