// PPO's per-step path does not allocate after warm-up: observe() makes no heap allocation between updates,
// act() and predict() only the matrix they return (the Agent interface returns by value), and the update's
// minibatch loop none (its allocation count does not grow with the number of epochs). Counted by interposing
// malloc/calloc/realloc in this executable (glibc; operator new and Eigen's allocator both end in malloc).
#include <gtest/gtest.h>

#include <cstddef>

#include "ppo_test_util.h"

// Not under a sanitizer: it owns malloc, and the counter would replace it (SNAKE_RL_SANITIZED: run_sanitizers.sh).
#if defined(__GLIBC__) && !defined(SNAKE_RL_SANITIZED)
#include "../malloc_counter.h"

namespace snake_rl::rl::test
{
namespace
{
class Counter
{
public:
  Counter()
  {
    g_allocations = 0;
    g_counting = true;
  }
  ~Counter() { g_counting = false; }
  long count() const { return g_allocations; }
};

/// Allocations of the update that ends a rollout, after a warm-up rollout.
long updateAllocations(const PpoConfig& c)
{
  ToyEnv env(1000);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 0);
  Eigen::VectorXd obs = env.reset(0);
  drive(agent, env, obs, c.n_steps);  // warm-up: the first update sizes every workspace
  drive(agent, env, obs, c.n_steps - 1);
  const Eigen::VectorXd a = agent.act(obs);
  const env::StepResult r = env.step(a);
  const ParallelStep step = singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated);
  long n = 0;
  {
    Counter counter;
    agent.observe(step);
    n = counter.count();
  }
  EXPECT_EQ(agent.updates(), 2u);
  return n;
}
}  // namespace

TEST(PpoAllocation, StepsBetweenUpdatesAllocateOnlyTheReturnedActions)
{
  for (const char* mode : {"learned", "normal", "morph"})
  {
    PpoConfig c = smallConfig();
    c.std_mode = mode;
    c.normalize_reward = true;
    ToyEnv env(7);
    PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 0);
    Eigen::VectorXd obs = env.reset(0);
    drive(agent, env, obs, c.n_steps + 3);  // warm-up through one update
    ASSERT_EQ(agent.updates(), 1u);
    Eigen::MatrixXd obs_column;  // the one env's observation as the batch interface takes it
    ParallelStep step;
    for (int t = 0; t < 20; ++t)
    {
      long act_allocations = 0;
      long observe_allocations = 0;
      Eigen::MatrixXd a;
      obs_column = obs;
      {
        Counter counter;
        a = agent.act(obs_column);
        agent.predict(obs_column, false);
        act_allocations = counter.count();
      }
      const env::StepResult r = env.step(a);
      step.setSingle(obs, a, r.reward, r.observation, r.terminated, r.truncated);
      {
        Counter counter;
        agent.observe(step);
        if (r.truncated)
          agent.episodeStart(0);
        observe_allocations = counter.count();
      }
      EXPECT_LE(act_allocations, 2) << mode << " step " << t;  // the two returned matrices
      EXPECT_EQ(observe_allocations, 0) << mode << " step " << t;
      obs = r.truncated ? env.reset() : r.observation;
    }
    EXPECT_EQ(agent.updates(), 1u);
  }
}

TEST(PpoAllocation, TheMinibatchLoopDoesNotAllocate)
{
  PpoConfig c = smallConfig();
  c.n_steps = 64;  // whole minibatches only: a remainder batch would resize the batch storage
  c.minibatch_size = 16;
  c.n_epochs = 1;
  const long one_epoch = updateAllocations(c);
  c.n_epochs = 6;
  const long six_epochs = updateAllocations(c);
  EXPECT_EQ(six_epochs, one_epoch);
  EXPECT_LT(one_epoch, 40);  // the metrics map and two variance temporaries per update
}

}  // namespace snake_rl::rl::test
#endif
