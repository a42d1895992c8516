// The log-linear duration histogram: exact below 64 ns, 1/64 relative buckets above.

#include "analyzer/histogram.hpp"

#include <limits>

#include <gtest/gtest.h>

namespace hil::analyzer {
namespace {

TEST(Histogram, BucketsAreContiguousAndBounded) {
  // Every bucket starts where the previous one ended, widths are at most 1/64 of the start.
  for (int b = 1; b < DurationHistogram::kBuckets; ++b) {
    ASSERT_EQ(DurationHistogram::bucket_low(b), DurationHistogram::bucket_high(b - 1)) << b;
    const auto low = DurationHistogram::bucket_low(b);
    const auto width = DurationHistogram::bucket_high(b) - low;
    if (low >= 64) {
      ASSERT_LE(width * 64, low) << b;
    }
  }
  // 1000 = 2^9 + 488: exponent 9, mantissa (1000 >> 3) & 63 = 125 & 63 = 61,
  // bucket (9 - 6 + 1) * 64 + 61 = 317, covering [512 + 61*8, +8) = [1000, 1008).
  EXPECT_EQ(DurationHistogram::bucket_of(1000), 317);
  EXPECT_EQ(DurationHistogram::bucket_low(317), 1000);
  EXPECT_EQ(DurationHistogram::bucket_high(317), 1008);
  EXPECT_EQ(DurationHistogram::bucket_of(63), 63);
  EXPECT_EQ(DurationHistogram::bucket_of(64), 64);
}

// The exponent-and-mantissa rule written out with branches, as the header states it.
int reference_bucket(std::int64_t v) {
  if (v < 64) return v < 0 ? 0 : static_cast<int>(v);
  int exponent = 63;
  while (!((static_cast<std::uint64_t>(v) >> exponent) & 1U)) --exponent;
  if (exponent > DurationHistogram::kMaxExponent) return DurationHistogram::kBuckets - 1;
  return (exponent - 5) * 64 + static_cast<int>((static_cast<std::uint64_t>(v) >> (exponent - 6)) & 63);
}

TEST(Histogram, BucketOfIsTheExponentAndMantissaRule) {
  // Every power of two and its neighbours, both edges of the saturation, and negatives.
  for (int e = 0; e < 63; ++e) {
    const std::int64_t p = std::int64_t{1} << e;
    for (std::int64_t v : {p - 1, p, p + 1, p + p / 2, p + (p - 1)}) {  // 2p - 1 without overflowing at 2^62
      ASSERT_EQ(DurationHistogram::bucket_of(v), reference_bucket(v)) << v;
    }
  }
  EXPECT_EQ(DurationHistogram::bucket_of(-5), 0);
  EXPECT_EQ(DurationHistogram::bucket_of(std::numeric_limits<std::int64_t>::max()), DurationHistogram::kBuckets - 1);
  EXPECT_EQ(DurationHistogram::bucket_of((std::int64_t{1} << 47) - 1), DurationHistogram::kBuckets - 1);
  EXPECT_EQ(DurationHistogram::bucket_of(std::int64_t{1} << 46), DurationHistogram::kBuckets - 64);
}

TEST(Histogram, QuantilesByNearestRank) {
  DurationHistogram h;
  // 1..100 ns, all exact buckets below 64, then 64..100 in buckets of width 1 too
  // (exponent 6: width 2^(6-6) = 1).
  for (int v = 1; v <= 100; ++v) h.add(v);
  EXPECT_EQ(h.count(), 100U);
  EXPECT_EQ(h.min(), 1);
  EXPECT_EQ(h.max(), 100);
  EXPECT_DOUBLE_EQ(h.mean(), 50.5);
  EXPECT_EQ(h.quantile(0.5), 50);   // rank ceil(50) = 50th sample
  EXPECT_EQ(h.quantile(0.99), 99);
  EXPECT_EQ(h.quantile(1.0), 100);
  EXPECT_EQ(h.quantile(0.0), 1);

  // Large values: 1 ms x 99 and one 5 ms outlier. p99 = the 99th sample = 1 ms within
  // 1/64; the maximum is exact.
  DurationHistogram g;
  for (int i = 0; i < 99; ++i) g.add(1'000'000);
  g.add(5'000'000);
  EXPECT_NEAR(static_cast<double>(g.quantile(0.99)), 1e6, 1e6 / 64);
  EXPECT_EQ(g.quantile(1.0), 5'000'000);
  EXPECT_EQ(g.max(), 5'000'000);
}

// Merging two histograms equals adding all samples to one.
TEST(Histogram, MergeEqualsAddingAll) {
  DurationHistogram a, b, all;
  for (int v = 0; v < 500; ++v) {
    a.add(v * 997);
    all.add(v * 997);
  }
  for (int v = 0; v < 300; ++v) {
    b.add(1'000'000 + v * 13);
    all.add(1'000'000 + v * 13);
  }
  a.merge(b);
  EXPECT_EQ(a.count(), 800U);
  EXPECT_EQ(a.min(), 0);
  EXPECT_EQ(a.max(), 1'000'000 + 299 * 13);
  for (int i = 0; i < DurationHistogram::kBuckets; ++i) EXPECT_EQ(a.bucket(i), all.bucket(i)) << "bucket " << i;
  EXPECT_DOUBLE_EQ(a.mean(), all.mean());
  EXPECT_EQ(a.quantile(0.9), all.quantile(0.9));
}

// add() notes a sample's bucket and counts it with the next ones: a copy, a merge and
// every reader see the samples not yet counted, for every count short of and past the 16
// noted at a time.
TEST(Histogram, SamplesNotYetCountedAreSeenByCopiesMergesAndReaders) {
  for (int n = 1; n <= 40; ++n) {
    DurationHistogram h;
    for (int i = 0; i < n; ++i) h.add(1'000 * (i % 7) + (std::int64_t{1} << (i % 20)));
    std::uint64_t expected[DurationHistogram::kBuckets] = {};
    for (int i = 0; i < n; ++i) ++expected[DurationHistogram::bucket_of(1'000 * (i % 7) + (std::int64_t{1} << (i % 20)))];
    const DurationHistogram copy = h;  // taken before any reader counted them
    DurationHistogram merged;
    merged.merge(h);
    std::uint64_t total = 0;
    for (int b = 0; b < DurationHistogram::kBuckets; ++b) {
      ASSERT_EQ(copy.bucket(b), expected[b]) << n << " samples, bucket " << b;
      ASSERT_EQ(merged.bucket(b), expected[b]) << n << " samples, bucket " << b;
      ASSERT_EQ(h.bucket(b), expected[b]) << n << " samples, bucket " << b;
      total += h.bucket(b);
    }
    EXPECT_EQ(total, static_cast<std::uint64_t>(n));
    EXPECT_EQ(copy.quantile(0.9), h.quantile(0.9));
    EXPECT_EQ(merged.quantile(0.5), h.quantile(0.5));
  }
}

// The reports' histograms: equal bins from the smallest to the largest sample, every
// sample in one of them.
TEST(LinearBins, EverySampleInOneOfEqualBinsFromMinToMax) {
  EXPECT_TRUE(linear_bins(DurationHistogram{}, 30).counts.empty());
  DurationHistogram h;
  for (int i = 0; i < 1000; ++i) h.add(10'000'000 + (i % 10) * 100'000);  // 10.0 .. 10.9 ms
  h.add(25'000'000);                                                       // one long period
  const LinearBins b = linear_bins(h, 30);
  ASSERT_EQ(b.counts.size(), 30U);
  EXPECT_EQ(b.low_ns, 10'000'000);
  EXPECT_GE(b.low_ns + 30 * b.width_ns, 25'000'000);
  std::uint64_t total = 0;
  for (const auto n : b.counts) total += n;
  EXPECT_EQ(total, 1001U);
  EXPECT_EQ(b.counts.back(), 1U);     // the long one alone in the last bin
  EXPECT_EQ(b.counts[0] + b.counts[1], 1000U);  // the rest within the first 1 ms (0.5 ms bins)
  const LinearBins one = linear_bins(h, 0);      // at least one bin
  ASSERT_EQ(one.counts.size(), 1U);
  EXPECT_EQ(one.counts[0], 1001U);
}

}  // namespace
}  // namespace hil::analyzer
