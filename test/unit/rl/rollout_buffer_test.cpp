// Rollout buffer: GAE against a hand-computed recursion with a termination and a truncation, multi-env layout,
// minibatch permutations, save/load.
#include <gtest/gtest.h>

#include <algorithm>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/rollout_buffer.h"
#include "test_util.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using snake_rl::rl::test::bytesOf;

namespace
{
constexpr double kGamma = 0.9;
constexpr double kLambda = 0.8;

struct Step
{
  float reward, value;
  bool terminated, truncated;
  float truncation_value;
};

// t=1 terminates an episode, t=3 is truncated (final observation worth 2.0), t=5 is the last collected step
// of an episode still running (bootstrap from last_value 1.5).
std::vector<Step> handSequence()
{
  return {{1.0f, 0.5f, false, false, 0.0f},   //
          {2.0f, 1.0f, true, false, 0.0f},    //
          {0.5f, 0.2f, false, false, 0.0f},   //
          {1.0f, 0.4f, false, true, 2.0f},    //
          {-1.0f, 0.3f, false, false, 0.0f},  //
          {0.0f, 0.6f, false, false, 0.0f}};
}
constexpr float kLastValue = 1.5f;

void fill(RolloutBuffer& buf, const std::vector<Step>& steps)
{
  for (size_t t = 0; t < steps.size(); ++t)
  {
    const Step& s = steps[t];
    buf.add(Eigen::VectorXf::Constant(buf.obsDim(), static_cast<float>(t)),
            Eigen::VectorXf::Constant(buf.actDim(), -static_cast<float>(t)), s.reward, s.value,
            -0.1f * static_cast<float>(t), s.terminated, s.truncated, s.truncation_value);
  }
}

Eigen::VectorXf advantagesOf(const std::vector<Step>& steps, float last_value = kLastValue)
{
  RolloutBuffer buf(steps.size(), 2, 1, 0);
  fill(buf, steps);
  buf.computeReturnsAndAdvantage(last_value, kGamma, kLambda);
  return buf.advantages();
}
}  // namespace

TEST(RolloutBuffer, GaeMatchesTheHandComputedRecursion)
{
  RolloutBuffer buf(6, 2, 1, 0);
  fill(buf, handSequence());
  buf.computeReturnsAndAdvantage(kLastValue, kGamma, kLambda);
  // gamma 0.9, lambda 0.8, gamma lambda 0.72; backwards:
  // t5 running, next = last_value 1.5: delta = 0 + 0.9*1.5 - 0.6 = 0.75;          A5 = 0.75
  // t4 next = V4+1 = 0.6:              delta = -1 + 0.9*0.6 - 0.3 = -0.76;       A4 = -0.76 + 0.72*0.75 = -0.22
  // t3 truncated, next = 2.0:          delta = 1 + 0.9*2.0 - 0.4 = 2.4;          A3 = 2.4 (no carry from t4)
  // t2 next = V3 = 0.4:                delta = 0.5 + 0.9*0.4 - 0.2 = 0.66;       A2 = 0.66 + 0.72*2.4 = 2.388
  // t1 terminated, next = 0:           delta = 2 - 1.0 = 1.0;                    A1 = 1.0 (no carry from t2)
  // t0 next = V1 = 1.0:                delta = 1 + 0.9*1.0 - 0.5 = 1.4;          A0 = 1.4 + 0.72*1.0 = 2.12
  const std::vector<double> adv{2.12, 1.0, 2.388, 2.4, -0.22, 0.75};
  const std::vector<double> val{0.5, 1.0, 0.2, 0.4, 0.3, 0.6};
  ASSERT_TRUE(buf.advantagesReady());
  ASSERT_EQ(buf.size(), 6U);
  for (Eigen::Index t = 0; t < 6; ++t)
  {
    EXPECT_NEAR(buf.advantages()(t), adv[t], 1e-6) << "t " << t;
    EXPECT_NEAR(buf.returns()(t), adv[t] + val[t], 1e-6) << "t " << t;
    EXPECT_FLOAT_EQ(buf.returns()(t), buf.advantages()(t) + buf.values()(t)) << "t " << t;
  }
}

TEST(RolloutBuffer, TruncationBootstrapsFromTheStoredFinalValueAndTerminationFromZero)
{
  const Eigen::VectorXf base = advantagesOf(handSequence());

  // The truncated step's final value enters A3 with gamma and A2 with gamma * gamma lambda; nothing after it.
  auto seq = handSequence();
  seq[3].truncation_value += 1.0f;
  Eigen::VectorXf d = advantagesOf(seq) - base;
  EXPECT_NEAR(d(3), kGamma, 1e-6);
  EXPECT_NEAR(d(2), kGamma * kGamma * kLambda, 1e-6);
  EXPECT_NEAR(d(0), 0.0, 1e-7);
  EXPECT_NEAR(d(1), 0.0, 1e-7);
  EXPECT_NEAR(d(4), 0.0, 1e-7);

  // V(s_4) belongs to the next episode: it must not leak into the truncated step t3 (nor, through it, t2).
  seq = handSequence();
  seq[4].value += 1.0f;
  d = advantagesOf(seq) - base;
  EXPECT_NEAR(d(3), 0.0, 1e-7);
  EXPECT_NEAR(d(2), 0.0, 1e-7);
  EXPECT_NEAR(d(4), -1.0, 1e-6);

  // Likewise V(s_2) must not reach the terminated step t1, and a terminated step ignores any truncation value.
  seq = handSequence();
  seq[2].value += 1.0f;
  seq[1].truncation_value = 100.0f;
  d = advantagesOf(seq) - base;
  EXPECT_NEAR(d(1), 0.0, 1e-7);
  EXPECT_NEAR(d(0), 0.0, 1e-7);

  // Both flags set counts as a termination (no bootstrap).
  seq = handSequence();
  seq[3].terminated = true;
  d = advantagesOf(seq) - base;
  EXPECT_NEAR(d(3), -kGamma * 2.0, 1e-6);

  // last_value is used only because the last step did not end its episode.
  EXPECT_NEAR((advantagesOf(handSequence(), kLastValue + 1.0f) - base)(5), kGamma, 1e-6);
  seq = handSequence();
  seq[5].truncated = true;
  seq[5].truncation_value = 0.3f;
  EXPECT_EQ(advantagesOf(seq, 0.0f)(5), advantagesOf(seq, 50.0f)(5));
}

TEST(RolloutBuffer, MultiEnvLayoutEqualsSeparateSingleEnvRuns)
{
  auto a = handSequence();
  auto b = handSequence();
  std::reverse(b.begin(), b.end());  // a different pattern of episode boundaries in the second env
  RolloutBuffer multi(6, 2, 1, 0, 2);
  for (size_t t = 0; t < 6; ++t)
  {
    Eigen::MatrixXf obs(2, 2), act(1, 2);
    obs.col(0).setConstant(static_cast<float>(t));
    obs.col(1).setConstant(100.0f + static_cast<float>(t));
    act << -static_cast<float>(t), -100.0f - static_cast<float>(t);
    Eigen::Vector2f rew(a[t].reward, b[t].reward), val(a[t].value, b[t].value), lp(0.0f, 0.0f);
    Eigen::Vector2f term(a[t].terminated ? 1.0f : 0.0f, b[t].terminated ? 1.0f : 0.0f);
    Eigen::Vector2f trunc(a[t].truncated ? 1.0f : 0.0f, b[t].truncated ? 1.0f : 0.0f);
    Eigen::Vector2f tv(a[t].truncation_value, b[t].truncation_value);
    multi.add(obs, act, rew, val, lp, term, trunc, tv);
  }
  multi.computeReturnsAndAdvantage(Eigen::Vector2f(kLastValue, -0.7f), kGamma, kLambda);
  const Eigen::VectorXf adv_a = advantagesOf(a), adv_b = advantagesOf(b, -0.7f);
  EXPECT_EQ(multi.size(), 12U);
  EXPECT_EQ(multi.steps(), 6U);
  for (Eigen::Index t = 0; t < 6; ++t)
  {
    EXPECT_EQ(multi.advantages()(2 * t), adv_a(t));
    EXPECT_EQ(multi.advantages()(2 * t + 1), adv_b(t));
    EXPECT_EQ(multi.observations()(0, 2 * t + 1), 100.0f + static_cast<float>(t));
  }
}

TEST(RolloutBuffer, MinibatchesPartitionAShuffledRollout)
{
  RolloutBuffer buf(10, 2, 1, 5);
  auto seq = handSequence();
  seq.insert(seq.end(), seq.begin(), seq.begin() + 4);
  fill(buf, seq);
  buf.computeReturnsAndAdvantage(kLastValue, kGamma, kLambda);
  const auto batches = buf.minibatchIndices(4);
  ASSERT_EQ(batches.size(), 3U);
  EXPECT_EQ(batches[0].size(), 4U);
  EXPECT_EQ(batches[2].size(), 2U);  // the remainder
  std::vector<size_t> all;
  for (const auto& b : batches)
    all.insert(all.end(), b.begin(), b.end());
  std::vector<size_t> sorted = all;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < 10; ++i)
    EXPECT_EQ(sorted[i], i);
  std::vector<size_t> identity(10);
  for (size_t i = 0; i < 10; ++i)
    identity[i] = i;
  EXPECT_NE(all, identity);  // shuffled

  // Same seed, same permutations; each epoch a new one.
  RolloutBuffer twin(10, 2, 1, 5);
  fill(twin, seq);
  std::vector<size_t> p1, p2, p3;
  twin.permutation(p1);
  EXPECT_EQ(p1, all);
  twin.permutation(p2);
  EXPECT_NE(p1, p2);
  RolloutBuffer other(10, 2, 1, 6);
  fill(other, seq);
  other.permutation(p3);
  EXPECT_NE(p1, p3);

  RolloutBatch mb;
  buf.getBatch(batches[0], mb);
  for (Eigen::Index j = 0; j < 4; ++j)
  {
    const auto i = static_cast<Eigen::Index>(batches[0][static_cast<size_t>(j)]);
    EXPECT_EQ(mb.obs(0, j), static_cast<float>(i));
    EXPECT_EQ(mb.actions(0, j), -static_cast<float>(i));
    EXPECT_EQ(mb.old_values(j), buf.values()(i));
    EXPECT_EQ(mb.old_log_probs(j), -0.1f * static_cast<float>(i));
    EXPECT_EQ(mb.advantages(j), buf.advantages()(i));
    EXPECT_EQ(mb.returns(j), buf.returns()(i));
  }
  EXPECT_THROW(buf.getBatch({10}, mb), InvalidArgument);
}

TEST(RolloutBuffer, PartialRolloutsFullBufferAndBadInput)
{
  RolloutBuffer buf(4, 2, 1, 0);
  RolloutBatch mb;
  EXPECT_THROW(buf.computeReturnsAndAdvantage(0.0f, kGamma, kLambda), InvalidArgument);
  auto seq = handSequence();
  seq.resize(2);  // a rollout cut after two steps, as when collecting a fixed number of episodes
  fill(buf, seq);
  EXPECT_THROW(buf.getBatch({0}, mb), InvalidArgument);  // advantages not computed yet
  buf.computeReturnsAndAdvantage(0.0f, kGamma, kLambda);
  EXPECT_EQ(buf.size(), 2U);
  EXPECT_NEAR(buf.advantages()(0), 2.12, 1e-6);  // same as the hand example: t1 terminates
  fill(buf, seq);
  EXPECT_TRUE(buf.full());
  EXPECT_FALSE(buf.advantagesReady());  // new data invalidates the advantages
  EXPECT_THROW(fill(buf, seq), InvalidArgument);
  buf.reset();
  EXPECT_EQ(buf.size(), 0U);

  const Eigen::VectorXf obs = Eigen::VectorXf::Zero(2), act = Eigen::VectorXf::Zero(1);
  EXPECT_THROW(buf.add(Eigen::VectorXf::Zero(3), act, 0.0f, 0.0f, 0.0f, false, false), ShapeError);
  EXPECT_THROW(buf.add(obs, act, std::nanf(""), 0.0f, 0.0f, false, false), InvalidArgument);
  EXPECT_EQ(buf.size(), 0U);
  RolloutBuffer multi(4, 2, 1, 0, 2);
  EXPECT_THROW(multi.add(obs, act, 0.0f, 0.0f, 0.0f, false, false), InvalidArgument);  // single-env form
  const Eigen::MatrixXf o2 = Eigen::MatrixXf::Zero(2, 2), a2 = Eigen::MatrixXf::Zero(1, 2);
  const Eigen::Vector2f z = Eigen::Vector2f::Zero(), half(0.5f, 0.0f);
  EXPECT_THROW(multi.add(o2, a2, z, z, z, half, z, z), InvalidArgument);  // a flag must be 0 or 1
}

TEST(RolloutBuffer, SaveLoadRoundTripContinuesExactly)
{
  RolloutBuffer a(8, 2, 1, 13);
  fill(a, handSequence());
  a.computeReturnsAndAdvantage(kLastValue, kGamma, kLambda);
  std::vector<size_t> skip;
  a.permutation(skip);
  const std::string bytes = bytesOf(a);

  RolloutBuffer b(8, 2, 1, 0);
  BinaryReader r(bytes, "rollout");
  b.load(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_EQ(bytesOf(b), bytes);
  EXPECT_TRUE(b.advantagesReady());
  EXPECT_EQ(a.minibatchIndices(3), b.minibatchIndices(3));

  RolloutBuffer wrong_steps(9, 2, 1, 0);
  test::expectLoadRejected(wrong_steps, bytes, "n_steps");
  RolloutBuffer wrong_envs(8, 2, 1, 0, 2);
  test::expectLoadRejected(wrong_envs, bytes, "n_envs");
  RolloutBuffer wrong_obs(8, 3, 1, 0);
  test::expectLoadRejected(wrong_obs, bytes, "obs_dim");
  RolloutBuffer target(8, 2, 1, 1);
  fill(target, {{1.0f, 1.0f, false, false, 0.0f}});
  test::expectTruncationsRejected(target, bytes);
}
