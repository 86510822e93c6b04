// DDPG save/load: a loaded agent continues bit-exactly (actions and parameters after further identical
// training), with and without the replay buffer; mismatched or truncated data is rejected and leaves the
// agent untouched.
#include <gtest/gtest.h>

#include <string>

#include "ddpg_test_util.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/rl/ddpg_agent.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using snake_rl::rl::test::box;
using snake_rl::rl::test::bytesOf;
using snake_rl::rl::test::drive;
using snake_rl::rl::test::pendulumAct;
using snake_rl::rl::test::pendulumObs;
using snake_rl::rl::test::smallConfig;

namespace
{
void loadInto(DdpgAgent& agent, const std::string& bytes)
{
  BinaryReader r(bytes, "checkpoint");
  agent.load(r);
  EXPECT_TRUE(r.atEnd());
}

// Feeds both agents the same env transitions (from A's actions, which B must match) for `steps` steps.
void trainSideBySide(DdpgAgent& a, DdpgAgent& b, env::Env& env, int steps, Eigen::VectorXd& obs, bool& need_reset)
{
  for (int t = 0; t < steps; ++t)
  {
    if (need_reset)
    {
      obs = env.reset();
      a.episodeStart(0);
      b.episodeStart(0);
      need_reset = false;
    }
    const Eigen::VectorXd action_a = a.act(obs);
    const Eigen::VectorXd action_b = b.act(obs);
    ASSERT_EQ(action_a, action_b) << "step " << t;
    ASSERT_EQ(a.predict(obs, false), b.predict(obs, false)) << "step " << t;
    env::StepResult r = env.step(action_a);
    a.observe(rl::singleEnvStep(obs, action_a, r.reward, r.observation, r.terminated, r.truncated));
    b.observe(rl::singleEnvStep(obs, action_b, r.reward, r.observation, r.terminated, r.truncated));
    obs = r.observation;
    need_reset = r.terminated || r.truncated;
  }
}

class DdpgCheckpoint : public ::testing::TestWithParam<std::string>
{
};
}  // namespace

TEST_P(DdpgCheckpoint, LoadedAgentContinuesBitExactly)
{
  // "td3": Gaussian noise with all three TD3 options (twin critic, delayed actor, smoothing-noise stream)
  const bool td3 = GetParam() == "td3";
  DdpgConfig c = smallConfig(td3 ? "gaussian" : GetParam());
  c.twin_critics = td3;
  c.policy_delay = td3 ? 2 : 1;
  c.target_noise = td3 ? 0.2 : 0.0;
  c.normalize_observations = GetParam() != "none";
  c.max_grad_norm = 1.0;
  c.critic_weight_decay = 1e-3;
  DdpgAgent a(c, pendulumObs(), pendulumAct(), 31);
  auto env = env::makePendulumV0(7);
  Eigen::VectorXd obs;
  bool need_reset = true;
  drive(a, *env, 300, obs, need_reset);  // mid-episode
  ASSERT_GT(a.updates(), 0u);

  DdpgAgent b(c, pendulumObs(), pendulumAct(), 999);  // another seed: every random stream must come from the file
  const std::string bytes = bytesOf(a);
  loadInto(b, bytes);
  EXPECT_TRUE(bytesOf(b) == bytes);
  EXPECT_EQ(b.stepsObserved(), a.stepsObserved());
  EXPECT_EQ(b.metrics(), a.metrics());

  trainSideBySide(a, b, *env, 250, obs, need_reset);  // crosses an episode boundary
  EXPECT_EQ(a.actor().params(), b.actor().params());
  EXPECT_EQ(a.critic().params(), b.critic().params());
  EXPECT_EQ(a.actorTarget().params(), b.actorTarget().params());
  EXPECT_EQ(a.criticTarget().params(), b.criticTarget().params());
  EXPECT_EQ(a.critic2().params(), b.critic2().params());
  EXPECT_EQ(a.critic2Target().params(), b.critic2Target().params());
  EXPECT_EQ(a.perturbedActor().params(), b.perturbedActor().params());
  EXPECT_TRUE(bytesOf(a) == bytesOf(b));
  EXPECT_EQ(a.metrics(), b.metrics());
}

INSTANTIATE_TEST_SUITE_P(Noise, DdpgCheckpoint, ::testing::Values("ou", "gaussian", "param", "none", "td3"));

TEST(DdpgCheckpointOptions, WithoutReplayTheBufferStartsEmptyAndTheRestIsKept)
{
  const DdpgConfig c = smallConfig("ou");
  DdpgAgent a(c, pendulumObs(), pendulumAct(), 32);
  auto env = env::makePendulumV0(8);
  drive(a, *env, 200);
  const std::string full = bytesOf(a, true);
  const std::string light = bytesOf(a, false);
  EXPECT_LT(light.size(), full.size());

  DdpgAgent b(c, pendulumObs(), pendulumAct(), 33);
  loadInto(b, light);
  EXPECT_EQ(b.replay().size(), 0u);
  EXPECT_EQ(b.actor().params(), a.actor().params());
  EXPECT_EQ(b.critic().params(), a.critic().params());
  EXPECT_EQ(b.stepsObserved(), a.stepsObserved());
  const Eigen::VectorXd obs = Eigen::Vector3d(0.5, 0.5, 1.0);
  EXPECT_EQ(b.predict(obs, false), a.predict(obs, false));
}

TEST(DdpgCheckpointOptions, TheLoadingAgentsLearningRatesApply)
{
  // `train --resume CKPT --set agent.actor_lr=...`: the resumed run steps with the new rates, not the file's.
  const DdpgConfig c = smallConfig("gaussian");
  DdpgAgent a(c, pendulumObs(), pendulumAct(), 34);
  auto env = env::makePendulumV0(9);
  Eigen::VectorXd obs;
  bool need_reset = true;
  drive(a, *env, 200, obs, need_reset);
  ASSERT_GT(a.updates(), 0u);
  const std::string bytes = bytesOf(a);

  DdpgConfig slower = c;
  slower.actor_lr = c.actor_lr / 10.0;
  slower.critic_lr = c.critic_lr / 10.0;
  DdpgAgent b(slower, pendulumObs(), pendulumAct(), 34);
  loadInto(b, bytes);
  EXPECT_EQ(b.actor().params(), a.actor().params());
  EXPECT_FALSE(bytesOf(b) == bytes);  // the saved step sizes are b's

  const Eigen::VectorXf critic_before = a.critic().params();
  trainSideBySide(a, b, *env, 1, obs, need_reset);  // one step: one critic update each, from equal states
  const double moved_a = (a.critic().params() - critic_before).norm();
  const double moved_b = (b.critic().params() - critic_before).norm();
  ASSERT_GT(moved_a, 0.0);
  EXPECT_NEAR(moved_b / moved_a, 0.1, 1e-3);  // same gradient, same moments: Adam's step scales with the rate
}

TEST(DdpgCheckpointErrors, MismatchedAgentsAreRejected)
{
  DdpgAgent a(smallConfig("ou"), pendulumObs(), pendulumAct(), 34);
  const std::string bytes = bytesOf(a);

  const auto expect_rejected = [&bytes](DdpgAgent& target, const std::string& needle)
  {
    const std::string before = bytesOf(target);
    BinaryReader r(bytes, "checkpoint");
    try
    {
      target.load(r);
      ADD_FAILURE() << "load did not throw (expected '" << needle << "')";
    }
    catch (const SerializationError& e)
    {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_TRUE(bytesOf(target) == before) << "a failed load changed the agent";
  };

  DdpgConfig wider = smallConfig("ou");
  wider.critic_hidden = {16, 17};
  DdpgAgent b(wider, pendulumObs(), pendulumAct(), 34);
  expect_rejected(b, "architecture mismatch");

  DdpgAgent c(smallConfig("param"), pendulumObs(), pendulumAct(), 34);
  expect_rejected(c, "noise");

  DdpgAgent d(smallConfig("ou"), box(4, -1, 1), pendulumAct(), 34);
  expect_rejected(d, "obs_dim");

  DdpgConfig bigger_buffer = smallConfig("ou");
  bigger_buffer.buffer_size = 6000;
  DdpgAgent e(bigger_buffer, pendulumObs(), pendulumAct(), 34);
  expect_rejected(e, "capacity");

  DdpgConfig normalized = smallConfig("ou");
  normalized.normalize_observations = true;
  DdpgAgent f(normalized, pendulumObs(), pendulumAct(), 34);
  expect_rejected(f, "normalize_observations");

  DdpgConfig twin = smallConfig("ou");
  twin.twin_critics = true;
  DdpgAgent g(twin, pendulumObs(), pendulumAct(), 34);
  expect_rejected(g, "twin_critics");
}

TEST(DdpgCheckpointErrors, TruncatedOrCorruptDataIsRejectedAndLeavesTheAgentUntouched)
{
  const DdpgConfig c = smallConfig("param");
  DdpgAgent a(c, pendulumObs(), pendulumAct(), 35);
  auto env = env::makePendulumV0(9);
  drive(a, *env, 120);
  const std::string bytes = bytesOf(a);

  DdpgAgent b(c, pendulumObs(), pendulumAct(), 36);
  drive(b, *env, 50);
  const std::string before = bytesOf(b);
  const size_t stride = bytes.size() / 97 + 1;
  for (size_t n = 0; n < bytes.size(); n += stride)
  {
    BinaryReader r(bytes.data(), n, "prefix");
    EXPECT_THROW(b.load(r), SerializationError) << "prefix of " << n << " bytes";
    ASSERT_TRUE(bytesOf(b) == before) << "a failed load of " << n << " bytes changed the agent";
  }
  std::string foreign = bytes;
  foreign[10] ^= 0x55;  // inside the section tag
  BinaryReader r(foreign, "corrupt");
  EXPECT_THROW(b.load(r), SerializationError);
  EXPECT_TRUE(bytesOf(b) == before);
}
