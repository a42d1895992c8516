// The tournament tree that decides the bus's arbitration, against a plain scan of every
// node's offer on random seeded sequences of offers, changes and withdrawals.
#include "bench/bus/contenders.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

namespace hil::bench {
namespace {

// The reference: every node looked at, lowest key first, then lowest index.
std::uint64_t scan_best(const std::vector<std::optional<std::uint64_t>>& offers) {
  std::uint64_t best = ContenderTree::kNone;
  for (std::size_t i = 0; i < offers.size(); ++i) {
    if (!offers[i]) continue;
    const std::uint64_t v = ContenderTree::pack(*offers[i], static_cast<int>(i));
    if (v < best) best = v;
  }
  return best;
}

int scan_highest(const std::vector<std::optional<std::uint64_t>>& offers) {
  for (std::size_t i = offers.size(); i-- > 0;) {
    if (offers[i]) return static_cast<int>(i);
  }
  return -1;
}

TEST(ContenderTree, AgreesWithAPlainScanOnRandomOffersAndWithdrawals) {
  std::mt19937_64 rng(20260);
  for (const int nodes : {1, 2, 3, 7, 8, 9, 64, 65, 130}) {
    ContenderTree tree;
    tree.resize(nodes);
    std::vector<std::optional<std::uint64_t>> offers(static_cast<std::size_t>(nodes));
    for (int step = 0; step < 4000; ++step) {
      const int i = static_cast<int>(rng() % static_cast<std::uint64_t>(nodes));
      if (rng() % 3 == 0) {
        tree.clear(i);
        offers[static_cast<std::size_t>(i)].reset();
      } else {
        // Few distinct keys, so equal keys on different nodes are common.
        const std::uint64_t key = (rng() % 6) << 21;
        tree.set(i, key);
        offers[static_cast<std::size_t>(i)] = key;
      }
      ASSERT_EQ(tree.best(), scan_best(offers)) << nodes << " nodes, step " << step;
      ASSERT_EQ(tree.highest(), scan_highest(offers)) << nodes << " nodes, step " << step;
      ASSERT_EQ(tree.contains(i), offers[static_cast<std::size_t>(i)].has_value());
    }
  }
}

TEST(ContenderTree, EqualKeysGoToTheLowerIndexAndGrowingKeepsTheOffers) {
  ContenderTree tree;
  tree.resize(3);
  EXPECT_EQ(tree.best(), ContenderTree::kNone);
  EXPECT_EQ(tree.highest(), -1);
  tree.set(2, 0x100);
  tree.set(1, 0x100);
  EXPECT_EQ(ContenderTree::index_of(tree.best()), 1);
  EXPECT_EQ(ContenderTree::key_of(tree.best()), 0x100U);
  tree.resize(70);  // more nodes: what was offered stays
  EXPECT_EQ(ContenderTree::index_of(tree.best()), 1);
  tree.set(69, 0x0FF);
  EXPECT_EQ(ContenderTree::index_of(tree.best()), 69);
  EXPECT_EQ(tree.highest(), 69);
  tree.clear(69);
  tree.clear(1);
  EXPECT_EQ(ContenderTree::index_of(tree.best()), 2);
  EXPECT_EQ(tree.highest(), 2);
}

}  // namespace
}  // namespace hil::bench
