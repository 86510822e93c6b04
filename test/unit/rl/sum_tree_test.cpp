// Sum and min segment trees: totals, prefix-sum search at the boundaries, proportional sampling (chi-square).
#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/rl/sum_tree.h"
#include "test_util.h"

using namespace snake_rl;
using namespace snake_rl::rl;

TEST(SumTree, TotalFollowsUpdates)
{
  SumTree tree(5);  // not a power of two: 8 leaves inside, 3 of them never used
  EXPECT_EQ(tree.capacity(), 5U);
  EXPECT_EQ(tree.total(), 0.0);
  tree.update(0, 1.0);
  tree.update(4, 2.5);
  EXPECT_EQ(tree.total(), 3.5);
  tree.update(2, 0.25);
  EXPECT_EQ(tree.total(), 3.75);
  tree.update(4, 0.5);  // overwrite, not add
  EXPECT_EQ(tree.total(), 1.75);
  EXPECT_EQ(tree.get(4), 0.5);
  tree.update(0, 0.0);
  EXPECT_EQ(tree.total(), 0.75);
  EXPECT_THROW(tree.update(5, 1.0), InvalidArgument);
  EXPECT_THROW(tree.update(1, -1.0), InvalidArgument);
  EXPECT_THROW(tree.update(1, std::nan("")), InvalidArgument);
  EXPECT_EQ(tree.total(), 0.75);
}

TEST(SumTree, FindReturnsTheLeafWhoseRangeHoldsThePrefixSum)
{
  SumTree tree(4);
  const std::vector<double> p{1.0, 2.0, 3.0, 4.0};  // ranges [0,1) [1,3) [3,6) [6,10)
  for (size_t i = 0; i < p.size(); ++i)
    tree.update(i, p[i]);
  EXPECT_EQ(tree.find(0.0), 0U);
  EXPECT_EQ(tree.find(0.999), 0U);
  EXPECT_EQ(tree.find(1.0), 1U);  // a range's lower edge belongs to it
  EXPECT_EQ(tree.find(2.999), 1U);
  EXPECT_EQ(tree.find(3.0), 2U);
  EXPECT_EQ(tree.find(5.999), 2U);
  EXPECT_EQ(tree.find(6.0), 3U);
  EXPECT_EQ(tree.find(9.999), 3U);
  EXPECT_EQ(tree.find(10.0), 3U);  // total itself: the last leaf
  EXPECT_THROW(tree.find(-0.1), InvalidArgument);
  EXPECT_THROW(tree.find(10.5), InvalidArgument);
  EXPECT_THROW(tree.find(std::nan("")), InvalidArgument);
}

TEST(SumTree, FindNeverReturnsAZeroLeaf)
{
  SumTree tree(8);
  tree.update(0, 1.0);
  tree.update(2, 2.0);  // leaf 1 is 0; leaves 3..7 are 0
  EXPECT_EQ(tree.find(0.0), 0U);
  EXPECT_EQ(tree.find(1.0), 2U);  // skips the empty leaf 1
  EXPECT_EQ(tree.find(3.0), 2U);  // total: the last positive leaf, not an empty one to its right
  SumTree only_last(8);
  only_last.update(7, 0.5);
  EXPECT_EQ(only_last.find(0.0), 7U);
  EXPECT_EQ(only_last.find(0.5), 7U);
  SumTree empty(4);
  EXPECT_THROW(empty.find(0.0), InvalidArgument);
}

TEST(SumTree, SetLeavesRebuildsTheSameTreeBitExactly)
{
  Rng rng(3);
  SumTree a(1000), b(1000);
  std::vector<double> leaves(1000);
  for (int k = 0; k < 5000; ++k)
  {
    const auto i = static_cast<size_t>(uniformIndex(rng, 1000));
    const double p = uniform01(rng) * 10.0;
    a.update(i, p);
    leaves[i] = p;
  }
  b.setLeaves(leaves);
  EXPECT_EQ(a.leaves(), leaves);
  EXPECT_EQ(a.total(), b.total());
  for (int k = 0; k < 1000; ++k)
  {
    const double m = uniform01(rng) * a.total();
    EXPECT_EQ(a.find(m), b.find(m));
  }
}

TEST(SumTree, SamplesInProportionToPriority)
{
  // 8 distinct priorities, 100k draws of find(U * total): Pearson's chi-square against the priorities must stay
  // below the 99.9% critical value for 7 dof, while a distribution with one priority off by 10% is rejected,
  // which shows the test has the power to see a wrong sampler.
  SumTree tree(8);
  const std::vector<double> p{1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0};
  for (size_t i = 0; i < p.size(); ++i)
    tree.update(i, p[i]);
  Rng rng(12345);
  std::vector<double> counts(8, 0.0);
  constexpr int kDraws = 100000;
  for (int k = 0; k < kDraws; ++k)
    counts[tree.find(uniform01(rng) * tree.total())] += 1.0;

  std::vector<double> probs(8), wrong(8);
  std::vector<double> q = p;
  q[3] *= 1.1;
  double sum_q = 0.0;
  for (double x : q)
    sum_q += x;
  for (size_t i = 0; i < 8; ++i)
  {
    probs[i] = p[i] / 36.0;
    wrong[i] = q[i] / sum_q;
  }
  const double chi2 = test::chiSquare(counts, probs);
  const double chi2_wrong = test::chiSquare(counts, wrong);
  EXPECT_LT(chi2, test::kChi2Crit7Dof999);
  EXPECT_GT(chi2_wrong, test::kChi2Crit7Dof999);
  std::vector<double> uniform(8, 1.0 / 8.0);
  EXPECT_GT(test::chiSquare(counts, uniform), test::kChi2Crit7Dof999);
}

TEST(MinTree, TracksTheSmallestLeafSet)
{
  MinTree tree(6);
  EXPECT_EQ(tree.min(), std::numeric_limits<double>::infinity());
  tree.update(3, 2.0);
  EXPECT_EQ(tree.min(), 2.0);
  tree.update(5, 0.5);
  tree.update(0, 1.0);
  EXPECT_EQ(tree.min(), 0.5);
  tree.update(5, 3.0);  // the minimum is overwritten: the next smallest takes over
  EXPECT_EQ(tree.min(), 1.0);
  EXPECT_EQ(tree.get(5), 3.0);
  EXPECT_THROW(tree.update(6, 1.0), InvalidArgument);
  tree.clear();
  EXPECT_EQ(tree.min(), std::numeric_limits<double>::infinity());
}
