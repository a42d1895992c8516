#include "analyzer/histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace hil::analyzer {

std::int64_t DurationHistogram::bucket_low(int bucket) {
  if (bucket < kSub) return bucket;
  const int exponent = bucket / kSub - 1 + kSubBits;
  const int mantissa = bucket % kSub;
  return (std::int64_t{1} << exponent) + (static_cast<std::int64_t>(mantissa) << (exponent - kSubBits));
}

std::int64_t DurationHistogram::bucket_high(int bucket) {
  if (bucket < kSub) return bucket + 1;
  const int exponent = bucket / kSub - 1 + kSubBits;
  return bucket_low(bucket) + (std::int64_t{1} << (exponent - kSubBits));
}

std::uint8_t DurationHistogram::open(std::size_t c) const {
  // Room for exactly one more block (reserve, not resize's doubling): a histogram holds
  // the blocks its samples use and no spare ones, thousands of identifiers times three.
  counts_.reserve(counts_.size() + kSub);
  counts_.resize(counts_.size() + kSub, 0);
  slot_[c] = static_cast<std::uint8_t>(counts_.size() / kSub);
  return slot_[c];
}

void DurationHistogram::settle() const {
  // The count and the array read once (the increments cannot change them), and the block
  // found again only when a sample opened one.
  const std::size_t n = pending_n_;
  std::uint64_t* counts = counts_.data();
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned b = pending_[i];
    const std::size_t c = b / kSub;
    std::uint8_t at = slot_[c];
    if (at == 0) [[unlikely]] {
      at = open(c);
      counts = counts_.data();
    }
    ++counts[std::size_t{at} * kSub + b % kSub - kSub];  // block at - 1
  }
  pending_n_ = 0;
}

void DurationHistogram::merge(const DurationHistogram& other) {
  if (other.count_ == 0) return;
  settle();
  other.settle();
  for (std::size_t c = 0; c < slot_.size(); ++c) {
    const std::uint8_t theirs = other.slot_[c];
    if (theirs == 0) continue;
    const std::uint8_t mine = slot_[c] != 0 ? slot_[c] : open(c);
    const std::size_t a = static_cast<std::size_t>(mine - 1) * kSub, b = static_cast<std::size_t>(theirs - 1) * kSub;
    for (std::size_t i = 0; i < kSub; ++i) counts_[a + i] += other.counts_[b + i];
  }
  min_ = std::min(min_, other.min_);
  max_ = std::max(max_, other.max_);
  count_ += other.count_;
  sum_ += other.sum_;
}

std::int64_t DurationHistogram::quantile(double p) const {
  if (count_ == 0) return 0;
  p = std::clamp(p, 0.0, 1.0);
  // Nearest rank: the smallest sample with at least p * count samples at or below it.
  auto rank = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(count_)));
  rank = std::clamp<std::uint64_t>(rank, 1, count_);
  std::uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    if (b % kSub == 0 && !block_used(b / kSub)) {
      b += kSub - 1;  // a power of two without samples
      continue;
    }
    seen += bucket(b);
    if (seen >= rank) {
      const std::int64_t mid = b < kSub ? b : (bucket_low(b) + bucket_high(b) - 1) / 2;
      return std::clamp(mid, min_, max_);
    }
  }
  return max_;
}

LinearBins linear_bins(const DurationHistogram& h, int bins) {
  LinearBins out;
  if (h.count() == 0) return out;
  bins = std::max(1, bins);
  out.low_ns = h.min();
  out.width_ns = std::max<std::int64_t>(1, (h.max() - h.min() + bins) / bins);
  out.counts.assign(static_cast<std::size_t>(bins), 0);
  for (int b = 0; b < DurationHistogram::kBuckets; ++b) {
    const std::uint64_t n = h.bucket(b);
    if (n == 0) continue;
    const std::int64_t v = std::clamp(DurationHistogram::bucket_low(b), h.min(), h.max());
    const auto at = static_cast<std::size_t>(std::min<std::int64_t>(bins - 1, (v - out.low_ns) / out.width_ns));
    out.counts[at] += n;
  }
  return out;
}

}  // namespace hil::analyzer
