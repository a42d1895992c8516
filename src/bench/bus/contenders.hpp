#pragma once
// Who wins the next arbitration, without looking at every controller: a tournament tree
// over node indices. Leaf i holds node i's offer as one word, the arbitration key in the
// high 32 bits and the index in the low 32 (arbitration_key() fits in 32 bits), or
// kNone; every inner entry holds the lower of its two children. So the root is the
// lowest key and, at equal keys, the lowest index (the tie rule of virtual_bus.hpp), and a
// changed offer costs at most log2(nodes) steps, stopping early where a minimum does not
// change. Beside it a bit per node, for the highest index holding an offer.
//
// Few contenders: on a bus that is not saturated most frames have one or two offers
// behind them, and then each offer made and each frame sent climbed the whole tree for a
// minimum that a look at the few offers gives at once. So the inner entries are kept only
// while more than kSmall nodes offer: at or below kSmall/2 offers they are left alone and
// the offers are also kept, packed, in a list of at most kSmall (few_, in no order), which
// best() reads in one cache line; when the offers pass kSmall the inner entries are rebuilt
// from the leaves, once, and the list is dropped. The gap between the two bounds keeps a
// count that hovers around one of them from rebuilding again and again. Leaves are always
// kept, so both ways give the same answer.
//
// Written by hand: Boost.Heap's mutable heaps allocate a node per element and order equal
// keys by insertion, not by index; std::priority_queue cannot change or remove an entry.

#include <bit>
#include <cstdint>
#include <vector>

namespace hil::bench {

class ContenderTree {
 public:
  static constexpr std::uint64_t kNone = UINT64_MAX;
  /// More offers than this: the inner entries are kept (rebuilt when the count passes it).
  static constexpr int kSmall = 4;

  static std::uint64_t pack(std::uint64_t key, int index) {
    return (key << 32) | static_cast<std::uint32_t>(index);
  }
  static int index_of(std::uint64_t packed) { return static_cast<int>(packed & 0xFFFFFFFFU); }
  static std::uint64_t key_of(std::uint64_t packed) { return packed >> 32; }

  /// Room for nodes 0..n-1; existing offers are kept.
  void resize(int n) {
    std::size_t leaves = 1;
    while (leaves < static_cast<std::size_t>(n)) leaves *= 2;
    if (leaves == leaves_) return;
    std::vector<std::uint64_t> old(leaves_ == 0 ? 0 : leaves_);
    for (std::size_t i = 0; i < old.size(); ++i) old[i] = tree_[leaves_ + i];
    leaves_ = leaves;
    tree_.assign(2 * leaves_, kNone);
    members_.assign((leaves_ + 63) / 64, 0);
    count_ = 0;
    built_ = false;
    nfew_ = 0;
    for (std::size_t i = 0; i < old.size(); ++i) {
      if (old[i] != kNone) set(static_cast<int>(i), key_of(old[i]));
    }
  }

  /// Node `index` offers `key` (replacing what it offered).
  void set(int index, std::uint64_t key) {
    std::uint64_t& word = members_[static_cast<std::size_t>(index) / 64];
    const std::uint64_t bit = 1ULL << (static_cast<unsigned>(index) % 64);
    if ((word & bit) == 0) {
      word |= bit;
      ++count_;
    }
    const std::uint64_t value = pack(key, index);
    if (built_) {
      update(index, value);
      return;
    }
    tree_[leaves_ + static_cast<std::size_t>(index)] = value;
    if (count_ > kSmall) {
      build();
      return;
    }
    for (int k = 0; k < nfew_; ++k) {
      if (index_of(few_[k]) == index) {
        few_[k] = value;
        return;
      }
    }
    few_[nfew_++] = value;
  }
  /// Node `index` offers nothing.
  void clear(int index) {
    std::uint64_t& word = members_[static_cast<std::size_t>(index) / 64];
    const std::uint64_t bit = 1ULL << (static_cast<unsigned>(index) % 64);
    if ((word & bit) != 0) {
      word &= ~bit;
      --count_;
    }
    tree_[leaves_ + static_cast<std::size_t>(index)] = kNone;
    if (built_) {
      if (count_ > kSmall / 2) {
        update(index, kNone);
        return;
      }
      // Down to a few: the list from the leaves, and the inner entries left alone.
      built_ = false;
      nfew_ = 0;
      for (std::size_t w = 0; w < members_.size(); ++w) {
        for (std::uint64_t bits = members_[w]; bits != 0; bits &= bits - 1) {
          few_[nfew_++] = tree_[leaves_ + w * 64 + static_cast<std::size_t>(std::countr_zero(bits))];
        }
      }
      return;
    }
    for (int k = 0; k < nfew_; ++k) {
      if (index_of(few_[k]) == index) {
        few_[k] = few_[--nfew_];
        return;
      }
    }
  }
  bool contains(int index) const {
    return ((members_[static_cast<std::size_t>(index) / 64] >> (static_cast<unsigned>(index) % 64)) & 1U) != 0;
  }
  /// The winner, packed (key_of, index_of), or kNone when nobody offers.
  std::uint64_t best() const {
    if (built_) return tree_[1];
    std::uint64_t m = kNone;
    for (int k = 0; k < nfew_; ++k) m = few_[k] < m ? few_[k] : m;
    return m;
  }
  /// Nodes with an offer.
  int size() const { return count_; }
  /// The highest index with an offer, or -1.
  int highest() const {
    for (std::size_t w = members_.size(); w-- > 0;) {
      if (members_[w] != 0) return static_cast<int>(w * 64) + 63 - std::countl_zero(members_[w]);
    }
    return -1;
  }

 private:
  void update(int index, std::uint64_t value) {
    std::size_t p = leaves_ + static_cast<std::size_t>(index);
    tree_[p] = value;
    for (p /= 2; p >= 1; p /= 2) {
      const std::uint64_t a = tree_[2 * p];
      const std::uint64_t b = tree_[2 * p + 1];
      const std::uint64_t m = a < b ? a : b;
      if (tree_[p] == m) break;  // above here nothing changes
      tree_[p] = m;
    }
  }

  // The inner entries from the leaves, bottom up.
  void build() {
    for (std::size_t p = leaves_; p-- > 1;) {
      const std::uint64_t a = tree_[2 * p];
      const std::uint64_t b = tree_[2 * p + 1];
      tree_[p] = a < b ? a : b;
    }
    built_ = true;
    nfew_ = 0;
  }

  // The offers while the inner entries are not kept (built_ false), packed, in no order.
  std::uint64_t few_[kSmall] = {};
  int nfew_ = 0;
  std::size_t leaves_ = 0;
  int count_ = 0;       // nodes with an offer
  bool built_ = false;  // the inner entries hold the minima of their leaves
  std::vector<std::uint64_t> tree_;     // [1] root, [leaves_ + i] node i
  std::vector<std::uint64_t> members_;  // bit i: node i has an offer
};

}  // namespace hil::bench
