#pragma once
// A fixed-size log-linear histogram of non-negative durations in ns, for percentiles over
// millions of samples without storing them: values below 64 ns are exact, larger ones fall
// into 64 sub-buckets per power of two (relative bucket width 1/64, so a percentile is
// within 1.6 % of the true sample). Minimum, maximum, count and sum are exact.
// Storage is compact for the cache: the counts of the powers of two in use lie side by
// side in one array (512 bytes each, a power's block appended when its first sample
// comes), found through a byte per power of two. The object is 160 bytes (the figures
// every add() updates, the buckets of samples not yet counted, the byte index), so an
// add() touches those and, every 16 samples, the counts. A histogram costs what its
// samples' range needs: a periodic identifier's periods, which span one or two powers of
// two, take about 1 KB. The const readers count the samples add() noted but did not count
// yet, so a histogram is read by one thread at a time, as it is written.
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

  /// Inline: three or more samples per frame go through it. The sample's bucket is noted
  /// and counted with the next kPending - 1 ones (settle()): their counts, scattered over
  /// the blocks of a trace's spread of latencies, are then incremented in one loop whose
  /// cache misses overlap, instead of one miss per frame stalling the frame's other work.
  /// No allocation but the first sample of a power of two.
  [[gnu::always_inline]] void add(std::int64_t value_ns) {
    if (value_ns < 0) value_ns = 0;
    pending_[pending_n_++] = static_cast<std::uint16_t>(bucket_of(value_ns));
    if (pending_n_ == kPending) [[unlikely]] settle();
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

  /// Without a branch (latencies jump between 0 and kilo-ns from frame to frame): with
  /// e = max(exponent, 6), the bucket is (e - 6) x 64 + (v >> (e - 6)), which is v below
  /// 64 and (e - 5) x 64 + mantissa above; values beyond 2^47 saturate in the last bucket.
  static int bucket_of(std::int64_t value_ns) {
    const auto v = static_cast<std::uint64_t>(std::max<std::int64_t>(value_ns, 0));
    const int e = std::max(63 - std::countl_zero(v | 1), kSubBits);
    const int shift = e - kSubBits;
    const std::uint64_t b = static_cast<std::uint64_t>(shift) * kSub + (v >> shift);
    return static_cast<int>(std::min<std::uint64_t>(b, kBuckets - 1));
  }
  static std::int64_t bucket_low(int bucket);
  static std::int64_t bucket_high(int bucket);  // exclusive

  /// Samples in one bucket.
  std::uint64_t bucket(int b) const {
    if (pending_n_ > 0) settle();
    const std::uint8_t at = slot_[static_cast<std::size_t>(b / kSub)];
    return at == 0 ? 0 : counts_[static_cast<std::size_t>(at - 1) * kSub + static_cast<std::size_t>(b % kSub)];
  }
  /// Whether power-of-two block `c` (buckets c x 64 .. c x 64 + 63) holds a sample.
  bool block_used(int c) const {
    if (pending_n_ > 0) settle();
    return slot_[static_cast<std::size_t>(c)] != 0;
  }
  /// Counts the noted samples into their buckets (every reader of the buckets calls it).
  void settle() const;

 private:
  static constexpr int kChunks = kBuckets / kSub;
  static_assert(kChunks < 255, "a block's place must fit a byte");
  static constexpr int kPending = 16;
  static_assert(kBuckets <= 65536, "a bucket's number must fit 16 bits");
  // Appends the zeroed block of power-of-two `c`; its place + 1.
  std::uint8_t open(std::size_t c) const;
  // The figures every add() updates first, in one cache line.
  std::uint64_t count_ = 0;
  Int128 sum_ = 0;  // exact: histograms merged in any order give the same mean
  // Of the samples so far; the identities of min and max while there is none.
  std::int64_t min_ = std::numeric_limits<std::int64_t>::max();
  std::int64_t max_ = std::numeric_limits<std::int64_t>::min();
  // The buckets of the samples not yet counted (settle(), which the const readers call).
  mutable std::array<std::uint16_t, kPending> pending_{};
  mutable std::uint8_t pending_n_ = 0;
  mutable std::vector<std::uint64_t> counts_;  // kSub counts per block in use, in order of first use
  mutable std::array<std::uint8_t, kChunks> slot_{};  // place + 1 of each power's block in counts_, 0: none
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
