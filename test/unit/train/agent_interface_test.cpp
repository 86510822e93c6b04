// The batch-only Agent interface, for every agent the factory builds: predict() on several observations gives
// each one's action alone; a per-env agent fed a batch of n envs ends where one env fed the same transitions
// in env order ends (checkpoint bytes); wrong shapes are refused before anything changes.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/train/run_config.h"

using namespace snake_rl;

namespace
{
struct Case
{
  std::string algorithm;
  std::string env;  // an env name of the CLI
};

train::RunConfig runConfig(const Case& c)
{
  train::RunConfig config;
  config.algorithm = c.algorithm;
  config.env = c.env;
  return config;
}

rl::AgentPtr makeAgent(const Case& c, const env::Env& e, uint64_t seed)
{
  return train::makeAgent(runConfig(c), e.observationSpace(), e.actionSpace(), seed);
}

std::string checkpointBytes(const rl::Agent& agent)
{
  BinaryWriter out;
  agent.save(out, rl::SaveOptions{});
  return out.release();
}

// m observations from env `e` after a few random steps each.
Eigen::MatrixXd observations(env::Env& e, int m)
{
  Eigen::MatrixXd obs(e.observationSpace().dim(), m);
  for (int j = 0; j < m; ++j)
  {
    Eigen::VectorXd o = e.reset(100 + static_cast<uint64_t>(j));
    for (int k = 0; k < j; ++k)
      o = e.step(e.actionSpace().isDiscrete() ? Eigen::VectorXd::Constant(1, k % 2)
                                              : Eigen::VectorXd::Constant(e.actionSpace().dim(), 0.3 * (k % 3 - 1)))
              .observation;
    obs.col(j) = o;
  }
  return obs;
}
}  // namespace

TEST(AgentInterface, PredictOnSeveralObservationsGivesEachOnesActionAlone)
{
  for (const Case& c : {Case{"ppo", "swimmer"}, Case{"ddpg", "pendulum"}, Case{"dqn", "cartpole"}})
  {
    SCOPED_TRACE(c.algorithm);
    auto e = train::makeEnv(runConfig(c), 3);
    const Eigen::MatrixXd obs = observations(*e, 4);
    auto batch = makeAgent(c, *e, 5);
    auto single = makeAgent(c, *e, 5);
    const Eigen::MatrixXd together = batch->predict(obs, false);
    ASSERT_EQ(together.cols(), 4);
    ASSERT_EQ(together.rows(), e->actionSpace().dim());
    for (int j = 0; j < 4; ++j)
    {
      const Eigen::MatrixXd alone = single->predict(obs.col(j), false);
      EXPECT_EQ(alone.cols(), 1);
      EXPECT_TRUE(alone.col(0) == together.col(j)) << "column " << j;  // bit for bit
    }
    // A deterministic predict draws nothing: the two agents still checkpoint the same bytes.
    EXPECT_TRUE(checkpointBytes(*batch) == checkpointBytes(*single)) << "the checkpoints differ";
  }
}

TEST(AgentInterface, APerEnvAgentLearnsFromABatchAsOneEnvFromItsColumnsInOrder)
{
  for (const char* algorithm : {"ddpg", "random"})
  {
    SCOPED_TRACE(algorithm);
    const Case c{algorithm, "pendulum"};
    train::RunConfig config = runConfig(c);
    if (c.algorithm == "ddpg")
    {
      // Updates and the actor's own actions within the 40 steps.
      config.agent["random_steps"] = 20;
      config.agent["learning_starts"] = 20;
      config.agent["batch_size"] = 8;
    }
    auto e = train::makeEnv(config, 3);
    auto batched = train::makeAgent(config, e->observationSpace(), e->actionSpace(), 9);
    auto one_env = train::makeAgent(config, e->observationSpace(), e->actionSpace(), 9);
    batched->setParallelEnvs(3);
    const int obs_dim = e->observationSpace().dim();
    rl::ParallelStep step;
    step.obs = observations(*e, 3);
    rl::ParallelStep single;
    for (int t = 0; t < 40; ++t)
    {
      // Both agents act on the same observations (the per-env one column by column), so their draws match.
      step.actions = batched->act(step.obs);
      for (int j = 0; j < 3; ++j)
        EXPECT_TRUE(one_env->act(step.obs.col(j)).col(0) == step.actions.col(j)) << "step " << t << " column " << j;
      step.rewards = Eigen::VectorXd::LinSpaced(3, -1.0, 1.0 + t);
      step.next_obs = step.obs + Eigen::MatrixXd::Constant(obs_dim, 3, 0.01);
      step.terminated.assign(3, 0);
      step.truncated.assign(3, 0);
      step.interrupted.assign(3, 0);
      step.interrupted[1] = t % 5 == 0 ? 1 : 0;  // an interrupted column carries no transition
      step.truncated[2] = t % 7 == 6 ? 1 : 0;
      batched->observe(step);
      for (int j = 0; j < 3; ++j)
      {
        if (step.interrupted[static_cast<size_t>(j)])
          continue;
        single.setSingle(step.obs.col(j), step.actions.col(j), step.rewards[j], step.next_obs.col(j),
                         step.terminated[static_cast<size_t>(j)] != 0, step.truncated[static_cast<size_t>(j)] != 0);
        one_env->observe(single);
      }
      step.obs = step.next_obs;
    }
    EXPECT_EQ(batched->stepsObserved(), one_env->stepsObserved());
    EXPECT_EQ(batched->stepsObserved(), 40u * 3u - 8u);
    EXPECT_TRUE(checkpointBytes(*batched) == checkpointBytes(*one_env)) << "the checkpoints differ";
  }
}

TEST(AgentInterface, WrongShapesAreRefused)
{
  for (const Case& c : {Case{"ppo", "swimmer"}, Case{"ddpg", "pendulum"}, Case{"dqn", "cartpole"}})
  {
    SCOPED_TRACE(c.algorithm);
    auto e = train::makeEnv(runConfig(c), 3);
    auto agent = makeAgent(c, *e, 2);
    agent->setParallelEnvs(2);
    const std::string before = checkpointBytes(*agent);
    const Eigen::MatrixXd three = observations(*e, 3);
    EXPECT_THROW(agent->act(three), ShapeError);  // three columns for two training envs
    EXPECT_TRUE(checkpointBytes(*agent) == before) << "a refused act changed the agent";
    const Eigen::MatrixXd two = three.leftCols(2);
    rl::ParallelStep step;
    step.obs = two;
    step.actions = agent->act(two);
    step.rewards = Eigen::VectorXd::Zero(2);
    step.next_obs = two.topRows(two.rows() - 1);  // a row short
    step.terminated.assign(2, 0);
    step.truncated.assign(2, 0);
    step.interrupted.assign(2, 0);
    EXPECT_THROW(agent->observe(step), ShapeError);
    step.next_obs = two;
    step.interrupted.assign(1, 0);  // one flag for two envs
    EXPECT_THROW(agent->observe(step), ShapeError);
    EXPECT_EQ(agent->stepsObserved(), 0u);
    step.interrupted.assign(2, 0);
    agent->observe(step);  // the mended step is taken
    EXPECT_EQ(agent->stepsObserved(), 2u);
  }
}
