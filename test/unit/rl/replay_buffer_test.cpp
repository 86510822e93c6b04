// Uniform replay: ring order, sample consistency, flags kept apart, determinism, save/load.
#include <gtest/gtest.h>

#include <set>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/replay_buffer.h"
#include "test_util.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using snake_rl::rl::test::bytesOf;

namespace
{
// Transition k is recognizable from every field, so a sampled column can be checked for consistency.
void addTransition(ReplayBuffer& buf, int k)
{
  const float f = static_cast<float>(k);
  Eigen::VectorXf obs = Eigen::VectorXf::Constant(buf.obsDim(), f);
  obs(0) = f;
  Eigen::VectorXf action = Eigen::VectorXf::Constant(buf.actDim(), -f);
  Eigen::VectorXf next_obs = obs.array() + 0.5f;
  buf.add(obs, action, 10.0f * f, next_obs, k % 3 == 0, k % 5 == 0);
}

void fillRandom(ReplayBuffer& buf, int n, uint64_t seed)
{
  Rng rng(seed);
  for (int k = 0; k < n; ++k)
  {
    Eigen::VectorXf obs(buf.obsDim()), act(buf.actDim()), next(buf.obsDim());
    for (int i = 0; i < obs.size(); ++i)
      obs(i) = static_cast<float>(normal(rng));
    for (int i = 0; i < act.size(); ++i)
      act(i) = static_cast<float>(normal(rng));
    for (int i = 0; i < next.size(); ++i)
      next(i) = static_cast<float>(normal(rng));
    buf.add(obs, act, static_cast<float>(normal(rng)), next, uniform01(rng) < 0.1, uniform01(rng) < 0.1);
  }
}

bool sameBatch(const Batch& a, const Batch& b)
{
  return a.indices == b.indices && (a.obs.array() == b.obs.array()).all() &&
         (a.actions.array() == b.actions.array()).all() && (a.rewards.array() == b.rewards.array()).all() &&
         (a.next_obs.array() == b.next_obs.array()).all() && (a.terminated.array() == b.terminated.array()).all() &&
         (a.truncated.array() == b.truncated.array()).all() && (a.weights.array() == b.weights.array()).all();
}
}  // namespace

TEST(ReplayBuffer, RingOverwritesOldestFirst)
{
  ReplayBuffer buf(3, 2, 1, 0);
  EXPECT_EQ(buf.capacity(), 3U);
  EXPECT_EQ(buf.size(), 0U);
  std::vector<size_t> slots;
  for (int k = 0; k < 5; ++k)
  {
    Eigen::VectorXf obs = Eigen::VectorXf::Constant(2, static_cast<float>(k));
    slots.push_back(buf.add(obs, Eigen::VectorXf::Zero(1), 0.0f, obs, false, false));
    EXPECT_EQ(buf.size(), std::min<size_t>(k + 1, 3));
  }
  EXPECT_EQ(slots, (std::vector<size_t>{0, 1, 2, 0, 1}));
  EXPECT_TRUE(buf.full());
  EXPECT_EQ(buf.capacity(), 3U);
  EXPECT_EQ(buf.position(), 2U);
  // Transitions 0 and 1 were the oldest and were replaced by 3 and 4; 2 survives in slot 2.
  EXPECT_EQ(buf.obsAt(0)(0), 3.0f);
  EXPECT_EQ(buf.obsAt(1)(0), 4.0f);
  EXPECT_EQ(buf.obsAt(2)(0), 2.0f);
}

TEST(ReplayBuffer, SampledColumnsHoldOneTransitionEach)
{
  ReplayBuffer buf(64, 3, 2, 7);
  for (int k = 0; k < 100; ++k)  // wraps: slots hold transitions 64..99 and 36..63
    addTransition(buf, k);
  const Batch b = buf.sample(512);
  ASSERT_EQ(b.size(), 512U);
  ASSERT_EQ(b.obs.rows(), 3);
  ASSERT_EQ(b.obs.cols(), 512);
  ASSERT_EQ(b.actions.rows(), 2);
  std::set<size_t> seen;
  for (Eigen::Index j = 0; j < 512; ++j)
  {
    const float k = b.obs(0, j);
    const int ki = static_cast<int>(k);
    EXPECT_GE(ki, 36);  // overwritten transitions never come back
    EXPECT_EQ(b.obs.col(j), buf.obsAt(b.indices[j]));
    EXPECT_TRUE((b.actions.col(j).array() == -k).all());
    EXPECT_EQ(b.rewards(j), 10.0f * k);
    EXPECT_TRUE((b.next_obs.col(j).array() == b.obs.col(j).array() + 0.5f).all());
    EXPECT_EQ(b.terminated(j), ki % 3 == 0 ? 1.0f : 0.0f);
    EXPECT_EQ(b.truncated(j), ki % 5 == 0 ? 1.0f : 0.0f);
    EXPECT_EQ(b.weights(j), 1.0f);
    seen.insert(b.indices[j]);
  }
  EXPECT_GT(seen.size(), 55U);  // 512 uniform draws from 64 slots miss almost none
}

TEST(ReplayBuffer, KeepsTerminatedAndTruncatedApart)
{
  ReplayBuffer buf(4, 1, 1, 0);
  const Eigen::VectorXf z = Eigen::VectorXf::Zero(1);
  buf.add(z, z, 0.0f, z, true, false);
  buf.add(z, z, 0.0f, z, false, true);
  buf.add(z, z, 0.0f, z, true, true);
  buf.add(z, z, 0.0f, z, false, false);
  EXPECT_TRUE(buf.terminatedAt(0));
  EXPECT_FALSE(buf.truncatedAt(0));
  EXPECT_FALSE(buf.terminatedAt(1));
  EXPECT_TRUE(buf.truncatedAt(1));
  EXPECT_TRUE(buf.terminatedAt(2));
  EXPECT_TRUE(buf.truncatedAt(2));
  EXPECT_FALSE(buf.terminatedAt(3));
  EXPECT_FALSE(buf.truncatedAt(3));
}

TEST(ReplayBuffer, SameSeedGivesSameSamples)
{
  ReplayBuffer a(100, 3, 2, 42), b(100, 3, 2, 42), c(100, 3, 2, 43);
  fillRandom(a, 100, 1);
  fillRandom(b, 100, 1);
  fillRandom(c, 100, 1);
  for (int i = 0; i < 5; ++i)
  {
    const Batch ba = a.sample(32), bb = b.sample(32), bc = c.sample(32);
    EXPECT_TRUE(sameBatch(ba, bb));
    EXPECT_NE(ba.indices, bc.indices);
  }
}

TEST(ReplayBuffer, SampleIntoReusesStorage)
{
  ReplayBuffer buf(100, 4, 2, 3);
  fillRandom(buf, 50, 2);
  Batch out;
  buf.sample(32, out);
  const float* obs = out.obs.data();
  const float* next = out.next_obs.data();
  const float* rew = out.rewards.data();
  const size_t* idx = out.indices.data();
  for (int i = 0; i < 10; ++i)
    buf.sample(32, out);
  EXPECT_EQ(out.obs.data(), obs);
  EXPECT_EQ(out.next_obs.data(), next);
  EXPECT_EQ(out.rewards.data(), rew);
  EXPECT_EQ(out.indices.data(), idx);
}

TEST(ReplayBuffer, RejectsBadInputWithoutChangingState)
{
  ReplayBuffer buf(10, 3, 2, 0);
  fillRandom(buf, 4, 0);
  const std::string before = bytesOf(buf);
  Eigen::VectorXf obs = Eigen::VectorXf::Zero(3), act = Eigen::VectorXf::Zero(2);
  EXPECT_THROW(buf.add(Eigen::VectorXf::Zero(4), act, 0.0f, obs, false, false), ShapeError);
  EXPECT_THROW(buf.add(obs, Eigen::VectorXf::Zero(1), 0.0f, obs, false, false), ShapeError);
  Eigen::VectorXf nan_obs = obs;
  nan_obs(1) = std::nanf("");
  EXPECT_THROW(buf.add(obs, act, 0.0f, nan_obs, false, false), InvalidArgument);
  EXPECT_THROW(buf.add(obs, act, std::numeric_limits<float>::infinity(), obs, false, false), InvalidArgument);
  EXPECT_EQ(bytesOf(buf), before);
  EXPECT_THROW(buf.sample(0), InvalidArgument);
  ReplayBuffer empty(10, 3, 2, 0);
  EXPECT_THROW(empty.sample(4), InvalidArgument);
  EXPECT_THROW(ReplayBuffer(0, 3, 2, 0), InvalidArgument);
}

TEST(ReplayBuffer, SaveLoadRoundTripIsBitExactAndContinuesTheSampleStream)
{
  for (int n : {30, 100, 157})  // partly filled, exactly full, wrapped
  {
    ReplayBuffer a(100, 5, 2, 11);
    fillRandom(a, n, 5);
    a.sample(16);  // advance the RNG so the saved state is not the seed's
    const std::string bytes = bytesOf(a);

    ReplayBuffer b(100, 5, 2, 999);
    BinaryReader r(bytes, "buffer");
    b.load(r);
    EXPECT_TRUE(r.atEnd());
    EXPECT_EQ(bytesOf(b), bytes);
    EXPECT_EQ(b.size(), a.size());
    EXPECT_EQ(b.position(), a.position());
    for (int i = 0; i < 5; ++i)
      EXPECT_TRUE(sameBatch(a.sample(64), b.sample(64)));
    // And the two continue to fill identically.
    fillRandom(a, 10, 6);
    fillRandom(b, 10, 6);
    EXPECT_EQ(bytesOf(a), bytesOf(b));
  }
}

TEST(ReplayBuffer, SaveWithoutContentRestoresRngAndLoadsEmpty)
{
  ReplayBuffer a(100, 2, 1, 5);
  fillRandom(a, 40, 1);
  const std::string bytes = bytesOf(a, false);
  EXPECT_LT(bytes.size(), bytesOf(a).size());
  ReplayBuffer b(100, 2, 1, 6);
  fillRandom(b, 20, 2);
  BinaryReader r(bytes, "buffer");
  b.load(r);
  EXPECT_EQ(b.size(), 0U);
  EXPECT_EQ(b.position(), 0U);
  // The RNG came along: the same new content gives the same samples.
  ReplayBuffer c(100, 2, 1, 0);
  {
    BinaryReader r2(bytes, "buffer");
    c.load(r2);
  }
  fillRandom(b, 10, 3);
  fillRandom(c, 10, 3);
  EXPECT_TRUE(sameBatch(b.sample(8), c.sample(8)));
}

TEST(ReplayBuffer, MismatchedOrCorruptLoadThrowsAndLeavesBufferUntouched)
{
  ReplayBuffer src(50, 3, 2, 1);
  fillRandom(src, 20, 1);
  const std::string bytes = bytesOf(src);

  ReplayBuffer dst(60, 3, 2, 2);
  fillRandom(dst, 7, 2);
  test::expectLoadRejected(dst, bytes, "capacity");
  ReplayBuffer dst_obs(50, 4, 2, 2);
  test::expectLoadRejected(dst_obs, bytes, "obs_dim");
  ReplayBuffer dst_act(50, 3, 1, 2);
  test::expectLoadRejected(dst_act, bytes, "act_dim");

  ReplayBuffer same(50, 3, 2, 2);
  fillRandom(same, 7, 2);
  std::string corrupt = bytes;
  corrupt[10] ^= 0x20;  // inside the section tag
  test::expectLoadRejected(same, corrupt, "expected section");
  test::expectTruncationsRejected(same, bytes, 7);
}
