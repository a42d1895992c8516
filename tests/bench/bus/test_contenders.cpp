// The tournament tree that decides the bus's arbitration, against a plain scan of every
// node's offer on random seeded sequences of offers, changes and withdrawals, with few
// offers (the tree looks at the offering leaves) and many (it keeps its inner entries).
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

// Drives a tree and the plain reference through the same seeded offers and withdrawals.
// The chance of a withdrawal changes every 250 steps (1/10, 1/2, 9/10, 1/3), so the number
// of offers climbs to most nodes and falls to none again, passing both of the tree's
// bounds (kSmall/2 and kSmall) many times: the answer is checked while it looks at the
// offering leaves and while it keeps its inner entries. `reference` is the scan to compare
// with. Returns the number of steps where tree and reference disagreed on the winner;
// `small` and `large` count those with at most / more than kSmall offers.
struct Disagreements {
  int small = 0;
  int large = 0;
  int modes_seen = 0;  // bit 0: a step at or below kSmall offers, bit 1: above
};
template <class Reference>
Disagreements compare_with(Reference&& reference) {
  Disagreements d;
  std::mt19937_64 rng(20260);
  for (const int nodes : {1, 2, 3, 7, 8, 9, 16, 64, 65, 130}) {
    ContenderTree tree;
    tree.resize(nodes);
    std::vector<std::optional<std::uint64_t>> offers(static_cast<std::size_t>(nodes));
    constexpr std::uint64_t kWithdraw[] = {10, 2, 1, 3};  // 1 in n (9 in 10 for n = 1)
    for (int step = 0; step < 8000; ++step) {
      const std::uint64_t n = kWithdraw[(step / 250) % 4];
      const int i = static_cast<int>(rng() % static_cast<std::uint64_t>(nodes));
      const bool withdraw = n == 1 ? rng() % 10 != 0 : rng() % n == 0;
      if (withdraw) {
        tree.clear(i);
        offers[static_cast<std::size_t>(i)].reset();
      } else {
        // Few distinct keys, so equal keys on different nodes are common.
        const std::uint64_t key = (rng() % 6) << 21;
        tree.set(i, key);
        offers[static_cast<std::size_t>(i)] = key;
      }
      int count = 0;
      for (const auto& o : offers) count += o ? 1 : 0;
      EXPECT_EQ(tree.size(), count) << nodes << " nodes, step " << step;
      EXPECT_EQ(tree.highest(), scan_highest(offers)) << nodes << " nodes, step " << step;
      EXPECT_EQ(tree.contains(i), offers[static_cast<std::size_t>(i)].has_value());
      const bool small = count <= ContenderTree::kSmall;
      d.modes_seen |= small ? 1 : 2;
      if (tree.best() != reference(offers)) ++(small ? d.small : d.large);
    }
  }
  return d;
}

TEST(ContenderTree, AgreesWithAPlainScanOnRandomOffersAndWithdrawals) {
  const Disagreements d = compare_with(scan_best);
  EXPECT_EQ(d.small, 0);
  EXPECT_EQ(d.large, 0);
  EXPECT_EQ(d.modes_seen, 3) << "the offers did not pass the tree's bounds";
}

// The failing case: a reference that gives equal keys to the higher index. The comparison
// sees it both with few offers and with many, so it tests both ways of finding the winner.
TEST(ContenderTree, TheReferenceComparisonSeesTiesGoToAnotherIndex) {
  const Disagreements d = compare_with([](const std::vector<std::optional<std::uint64_t>>& offers) {
    std::uint64_t best = ContenderTree::kNone;
    std::uint64_t best_key = 0;
    for (std::size_t i = 0; i < offers.size(); ++i) {
      if (!offers[i]) continue;
      if (best == ContenderTree::kNone || *offers[i] <= best_key) {
        best = ContenderTree::pack(*offers[i], static_cast<int>(i));
        best_key = *offers[i];
      }
    }
    return best;
  });
  EXPECT_GT(d.small, 0);
  EXPECT_GT(d.large, 0);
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
