#pragma once
// Who wins the next arbitration, without looking at every controller: a tournament tree
// over node indices. Leaf i holds node i's offer as one word, the arbitration key in the
// high 32 bits and the index in the low 32 (arbitration_key() fits in 32 bits), or
// kNone; every inner entry holds the lower of its two children. So the root is the
// lowest key and, at equal keys, the lowest index (the tie rule of virtual_bus.hpp), and a
// changed offer costs at most log2(nodes) steps, stopping early where a minimum does not
// change. Beside it a bit per node, for the highest index holding an offer.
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
    for (std::size_t i = 0; i < old.size(); ++i) {
      if (old[i] != kNone) set(static_cast<int>(i), key_of(old[i]));
    }
  }

  /// Node `index` offers `key` (replacing what it offered).
  void set(int index, std::uint64_t key) {
    members_[static_cast<std::size_t>(index) / 64] |= 1ULL << (static_cast<unsigned>(index) % 64);
    update(index, pack(key, index));
  }
  /// Node `index` offers nothing.
  void clear(int index) {
    members_[static_cast<std::size_t>(index) / 64] &= ~(1ULL << (static_cast<unsigned>(index) % 64));
    update(index, kNone);
  }
  bool contains(int index) const {
    return ((members_[static_cast<std::size_t>(index) / 64] >> (static_cast<unsigned>(index) % 64)) & 1U) != 0;
  }
  /// The winner, packed (key_of, index_of), or kNone when nobody offers.
  std::uint64_t best() const { return tree_.size() > 1 ? tree_[1] : kNone; }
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

  std::size_t leaves_ = 0;
  std::vector<std::uint64_t> tree_;     // [1] root, [leaves_ + i] node i
  std::vector<std::uint64_t> members_;  // bit i: node i has an offer
};

}  // namespace hil::bench
