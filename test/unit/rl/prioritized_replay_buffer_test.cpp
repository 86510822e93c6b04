// Proportional prioritized replay: max priority for new transitions, priorities from TD errors, importance
// weights against hand-computed numbers, stratified sampling, beta annealing, save/load.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/prioritized_replay_buffer.h"
#include "test_util.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using snake_rl::rl::test::bytesOf;

namespace
{
void addN(ReplayBuffer& buf, int n)
{
  for (int k = 0; k < n; ++k)
  {
    const Eigen::VectorXf obs = Eigen::VectorXf::Constant(buf.obsDim(), static_cast<float>(k));
    buf.add(obs, Eigen::VectorXf::Constant(buf.actDim(), static_cast<float>(k)), static_cast<float>(k), obs, false,
            false);
  }
}

Eigen::VectorXf vec(std::initializer_list<float> v)
{
  Eigen::VectorXf out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (float x : v)
    out(i++) = x;
  return out;
}

// Four transitions with priorities p = (1, 2, 4, 2) after the alpha power: alpha 0.5, epsilon 0.5 and
// |td| + eps = (1, 4, 16, 4).
PrioritizedReplayBuffer handExample(uint64_t seed = 1)
{
  PrioritizedReplayConfig config;
  config.alpha = 0.5;
  config.epsilon = 0.5;
  PrioritizedReplayBuffer buf(4, 2, 1, seed, config);
  addN(buf, 4);
  buf.updatePriorities({0, 1, 2, 3}, vec({0.5f, -3.5f, 15.5f, 3.5f}));
  return buf;
}
}  // namespace

TEST(PrioritizedReplay, NewTransitionsGetTheMaxPrioritySeen)
{
  PrioritizedReplayConfig config;
  config.alpha = 0.6;
  config.epsilon = 0.01;
  PrioritizedReplayBuffer buf(10, 2, 1, 0, config);
  addN(buf, 2);
  EXPECT_EQ(buf.maxPriority(), 1.0);
  EXPECT_EQ(buf.priorityAt(0), 1.0);
  EXPECT_EQ(buf.priorityAt(1), 1.0);

  buf.updatePriorities({0}, vec({3.0f}));
  const double p3 = std::pow(3.01, 0.6);
  EXPECT_DOUBLE_EQ(buf.maxPriority(), p3);
  addN(buf, 1);
  EXPECT_DOUBLE_EQ(buf.priorityAt(2), p3);

  // The max never decreases, even when the transition that set it gets a small priority later.
  buf.updatePriorities({0}, vec({0.0f}));
  EXPECT_DOUBLE_EQ(buf.priorityAt(0), std::pow(0.01, 0.6));
  addN(buf, 1);
  EXPECT_DOUBLE_EQ(buf.priorityAt(3), p3);
}

TEST(PrioritizedReplay, PriorityIsAbsTdPlusEpsilonToTheAlpha)
{
  PrioritizedReplayConfig config;
  config.alpha = 0.7;
  config.epsilon = 1e-3;
  PrioritizedReplayBuffer buf(8, 1, 1, 0, config);
  addN(buf, 4);
  buf.updatePriorities({0, 1, 2, 3}, vec({-2.0f, 0.0f, 0.5f, 10.0f}));
  EXPECT_DOUBLE_EQ(buf.priorityAt(0), std::pow(2.0 + 1e-3, 0.7));
  EXPECT_DOUBLE_EQ(buf.priorityAt(1), std::pow(1e-3, 0.7));
  EXPECT_DOUBLE_EQ(buf.priorityAt(2), std::pow(0.5 + 1e-3, 0.7));
  EXPECT_DOUBLE_EQ(buf.priorityAt(3), std::pow(10.0 + 1e-3, 0.7));
  EXPECT_DOUBLE_EQ(buf.maxPriority(), std::pow(10.0 + 1e-3, 0.7));
}

TEST(PrioritizedReplay, StratifiedSamplingDrawsOneSlotPerSegment)
{
  // Total 9 split into 9 segments of 1: [0,1) falls in slot 0, [1,3) in slot 1, [3,7) in slot 2, [7,9) in slot
  // 3, whatever the draw inside each segment.
  PrioritizedReplayBuffer buf = handExample();
  for (int rep = 0; rep < 20; ++rep)
  {
    const Batch b = buf.sample(9);
    EXPECT_EQ(b.indices, (std::vector<size_t>{0, 1, 1, 2, 2, 2, 2, 3, 3}));
  }
}

TEST(PrioritizedReplay, ImportanceWeightsMatchTheHandComputedFormula)
{
  // p = (1, 2, 4, 2), total 9, N 4: P = (1/9, 2/9, 4/9, 2/9), N P = (4/9, 8/9, 16/9, 8/9).
  // beta 0.5: (N P)^-beta = (3/2, 3/(2 sqrt 2), 3/4, 3/(2 sqrt 2)); the max, from p_min = 1, is 3/2, so
  // w = (1, 1/sqrt 2, 1/2, 1/sqrt 2).
  // beta 1: (N P)^-1 = (9/4, 9/8, 9/16, 9/8) / (9/4) = (1, 1/2, 1/4, 1/2).
  const std::map<double, std::vector<double>> expected{{0.5, {1.0, 1.0 / std::sqrt(2.0), 0.5, 1.0 / std::sqrt(2.0)}},
                                                       {1.0, {1.0, 0.5, 0.25, 0.5}}};
  for (const auto& [beta, w] : expected)
  {
    PrioritizedReplayBuffer buf = handExample();
    buf.setBeta(beta);
    const Batch b = buf.sample(9);
    for (size_t j = 0; j < b.size(); ++j)
      EXPECT_NEAR(b.weights(static_cast<Eigen::Index>(j)), w[b.indices[j]], 1e-6)
          << "beta " << beta << " slot " << b.indices[j];
  }
  // beta 0: no correction at all.
  PrioritizedReplayBuffer buf = handExample();
  buf.setBeta(0.0);
  EXPECT_TRUE((buf.sample(9).weights.array() == 1.0f).all());
}

TEST(PrioritizedReplay, MaxWeightIsOneAtTheSmallestPriority)
{
  PrioritizedReplayBuffer buf(64, 2, 1, 5);
  addN(buf, 64);
  Rng rng(9);
  std::vector<size_t> idx(64);
  Eigen::VectorXf td(64);
  for (size_t i = 0; i < 64; ++i)
  {
    idx[i] = i;
    td(static_cast<Eigen::Index>(i)) = static_cast<float>(0.5 + 2.0 * uniform01(rng));
  }
  td(17) = 0.01f;  // the smallest priority, and still likely to be sampled with alpha 0.6
  buf.updatePriorities(idx, td);
  buf.setBeta(0.7);
  float max_w = 0.0f;
  bool saw_min = false;
  for (int rep = 0; rep < 1000; ++rep)
  {
    const Batch b = buf.sample(32);
    for (size_t j = 0; j < b.size(); ++j)
    {
      const float w = b.weights(static_cast<Eigen::Index>(j));
      max_w = std::max(max_w, w);
      EXPECT_GT(w, 0.0f);
      if (b.indices[j] == 17)
      {
        EXPECT_EQ(w, 1.0f);
        saw_min = true;
      }
    }
  }
  EXPECT_TRUE(saw_min);
  EXPECT_EQ(max_w, 1.0f);
}

TEST(PrioritizedReplay, SamplesInProportionToPriority)
{
  // Stratified sampling keeps the expected count of each slot at B P(i); its counts vary less than a
  // multinomial's, so the same chi-square bound applies.
  PrioritizedReplayConfig config;
  config.alpha = 1.0;
  config.epsilon = 1e-6;
  PrioritizedReplayBuffer buf(8, 1, 1, 77, config);
  addN(buf, 8);
  buf.updatePriorities({0, 1, 2, 3, 4, 5, 6, 7}, vec({1, 2, 3, 4, 5, 6, 7, 8}));
  std::vector<double> counts(8, 0.0);
  Batch b;
  for (int rep = 0; rep < 100000 / 25; ++rep)
  {
    buf.sample(25, b);
    for (size_t i : b.indices)
      counts[i] += 1.0;
  }
  std::vector<double> probs(8), wrong(8);
  const double total = 36.0 + 8e-6;
  for (size_t i = 0; i < 8; ++i)
    probs[i] = (static_cast<double>(i) + 1.0 + 1e-6) / total;
  EXPECT_LT(test::chiSquare(counts, probs), test::kChi2Crit7Dof999);
  std::vector<double> uniform(8, 1.0 / 8.0);
  EXPECT_GT(test::chiSquare(counts, uniform), test::kChi2Crit7Dof999);
}

TEST(PrioritizedReplay, BetaAnnealsLinearlyToOne)
{
  PrioritizedReplayConfig config;
  config.beta0 = 0.4;
  config.beta_steps = 1000;
  PrioritizedReplayBuffer buf(4, 1, 1, 0, config);
  EXPECT_DOUBLE_EQ(buf.beta(), 0.4);
  EXPECT_DOUBLE_EQ(buf.betaAt(0), 0.4);
  EXPECT_DOUBLE_EQ(buf.betaAt(500), 0.7);
  EXPECT_DOUBLE_EQ(buf.betaAt(1000), 1.0);
  EXPECT_DOUBLE_EQ(buf.betaAt(100000), 1.0);
  buf.setBeta(buf.betaAt(250));
  EXPECT_DOUBLE_EQ(buf.beta(), 0.55);
  EXPECT_THROW(buf.setBeta(1.5), InvalidArgument);
}

TEST(PrioritizedReplay, SamplesThroughTheBaseInterface)
{
  PrioritizedReplayBuffer per = handExample();
  per.setBeta(1.0);
  ReplayBuffer& base = per;
  const Batch b = base.sample(9);
  EXPECT_EQ(b.indices, (std::vector<size_t>{0, 1, 1, 2, 2, 2, 2, 3, 3}));
  EXPECT_FLOAT_EQ(b.weights(3), 0.25f);  // slot 2 (p = 4) at beta 1
}

TEST(PrioritizedReplay, BadPriorityUpdateChangesNothing)
{
  PrioritizedReplayBuffer buf = handExample();
  const std::string before = bytesOf(buf);
  EXPECT_THROW(buf.updatePriorities({0, 4}, vec({1.0f, 1.0f})), InvalidArgument);  // slot 4 holds nothing
  EXPECT_THROW(buf.updatePriorities({0, 1}, vec({1.0f, std::nanf("")})), InvalidArgument);
  EXPECT_THROW(buf.updatePriorities({0, 1}, vec({1.0f})), ShapeError);
  EXPECT_EQ(bytesOf(buf), before);
  PrioritizedReplayConfig bad;
  bad.epsilon = 0.0;
  EXPECT_THROW(PrioritizedReplayBuffer(4, 1, 1, 0, bad), InvalidArgument);
}

TEST(PrioritizedReplay, SaveLoadRoundTripIsBitExactAndContinuesTheSampleStream)
{
  PrioritizedReplayBuffer a(50, 3, 2, 21);
  addN(a, 70);  // wrapped
  Rng rng(4);
  for (int rep = 0; rep < 10; ++rep)
  {
    const Batch b = a.sample(16);
    Eigen::VectorXf td(16);
    for (Eigen::Index j = 0; j < 16; ++j)
      td(j) = static_cast<float>(normal(rng));
    a.updatePriorities(b.indices, td);
  }
  a.setBeta(0.8);
  const std::string bytes = bytesOf(a);

  PrioritizedReplayBuffer b(50, 3, 2, 0);
  BinaryReader r(bytes, "per");
  b.load(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_EQ(bytesOf(b), bytes);
  EXPECT_EQ(b.beta(), 0.8);
  EXPECT_EQ(b.maxPriority(), a.maxPriority());
  for (int rep = 0; rep < 5; ++rep)
  {
    const Batch ba = a.sample(16), bb = b.sample(16);
    EXPECT_EQ(ba.indices, bb.indices);
    EXPECT_TRUE((ba.weights.array() == bb.weights.array()).all());
    EXPECT_TRUE((ba.obs.array() == bb.obs.array()).all());
  }
  // Without content: empty after load, max priority and beta kept.
  PrioritizedReplayBuffer c(50, 3, 2, 0);
  {
    const std::string no_content = bytesOf(a, false);  // the reader does not own its bytes
    BinaryReader r2(no_content, "per");
    c.load(r2);
  }
  EXPECT_EQ(c.size(), 0U);
  EXPECT_EQ(c.maxPriority(), a.maxPriority());
  addN(c, 1);
  EXPECT_EQ(c.priorityAt(0), a.maxPriority());
}

TEST(PrioritizedReplay, MismatchedOrCorruptLoadThrowsAndLeavesBufferUntouched)
{
  const PrioritizedReplayBuffer src = handExample();
  const std::string bytes = bytesOf(src);

  PrioritizedReplayConfig other_alpha;
  other_alpha.alpha = 0.6;
  other_alpha.epsilon = 0.5;
  PrioritizedReplayBuffer dst(4, 2, 1, 3, other_alpha);
  addN(dst, 3);
  test::expectLoadRejected(dst, bytes, "alpha");

  PrioritizedReplayBuffer dst_cap(8, 2, 1, 3);
  addN(dst_cap, 3);
  test::expectLoadRejected(dst_cap, bytes, "capacity");

  PrioritizedReplayConfig same;
  same.alpha = 0.5;
  same.epsilon = 0.5;
  PrioritizedReplayBuffer ok(4, 2, 1, 3, same);
  addN(ok, 2);
  test::expectTruncationsRejected(ok, bytes);

  // A plain replay section is not a prioritized one.
  ReplayBuffer plain(4, 2, 1, 0);
  test::expectLoadRejected(ok, bytesOf(plain), "PrioritizedReplayBuffer");
}
