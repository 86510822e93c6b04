// The per-step hot path does not allocate: once warmed up, observe() (store, sample, targets, loss, backward,
// clip, Adam, priorities, target copies) makes no heap allocation, and predict() and act() only the matrix they return.
// Counted by interposing malloc/calloc/realloc in this executable (glibc only), as the nn layer's test does.
#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "dqn_test_util.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/rl/dqn_agent.h"

// Not under a sanitizer: it owns malloc, and the counter would replace it (SNAKE_RL_SANITIZED: run_sanitizers.sh).
#if defined(__GLIBC__) && !defined(SNAKE_RL_SANITIZED)
#include "../malloc_counter.h"

using namespace snake_rl;
using namespace snake_rl::rl;

namespace
{
// Pre-recorded CartPole transitions, one-env steps built beforehand, so the measured loop itself allocates
// nothing.
std::vector<rl::ParallelStep> record(int n, uint64_t seed)
{
  std::vector<rl::ParallelStep> t;
  auto env = env::makeCartPoleV0(seed);
  Rng rng(seed);
  Eigen::VectorXd obs = env->reset(seed);
  for (int i = 0; i < n; ++i)
  {
    const Eigen::VectorXd a = Eigen::VectorXd::Constant(1, static_cast<double>(uniformIndex(rng, 2)));
    env::StepResult r = env->step(a);
    t.push_back(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    obs = (r.terminated || r.truncated) ? env->reset() : r.observation;
  }
  return t;
}

long allocationsOfObserve(bool prioritized, bool double_dqn, bool dueling, const char* loss)
{
  DqnConfig c = test::smallTrainingConfig();
  c.prioritized = prioritized;
  c.double_dqn = double_dqn;
  c.dueling = dueling;
  c.loss = loss;
  c.target_update_interval = 7;  // several copies inside the measured window
  c.gradient_steps = 2;
  DqnAgent agent(c, test::boxSpace(4), env::Space::discrete(2), 1);
  const std::vector<rl::ParallelStep> t = record(400, 1);
  for (int i = 0; i < 200; ++i)  // warm-up: first updates size every buffer
    agent.observe(t[static_cast<size_t>(i)]);
  const uint64_t updates_before = agent.updates();
  g_allocations = 0;
  g_counting = true;
  for (int i = 200; i < 400; ++i)
    agent.observe(t[static_cast<size_t>(i)]);
  g_counting = false;
  EXPECT_EQ(agent.updates() - updates_before, 400u);  // the measured window did train
  return g_allocations;
}
}  // namespace

TEST(DqnNoAllocation, ObserveWithUpdatesAllocatesNothing)
{
  // The counter sees allocations at all (else every zero below would be vacuous).
  g_allocations = 0;
  g_counting = true;
  auto* probe = new std::vector<int>(16);
  g_counting = false;
  delete probe;
  ASSERT_GT(g_allocations, 0);

  EXPECT_EQ(allocationsOfObserve(true, true, true, "mse"), 0);
  EXPECT_EQ(allocationsOfObserve(false, false, false, "huber"), 0);
  EXPECT_EQ(allocationsOfObserve(true, false, true, "huber"), 0);
}

TEST(DqnNoAllocation, ActingAllocatesOnlyTheReturnedActions)
{
  DqnAgent agent(test::smallTrainingConfig(), test::boxSpace(4), env::Space::discrete(2), 1);
  const Eigen::MatrixXd s = Eigen::Vector4d(0.01, -0.02, 0.03, 0.0);  // one observation column
  agent.predict(s, false);
  g_allocations = 0;
  g_counting = true;
  double sum = 0.0;
  for (int i = 0; i < 100; ++i)
    sum += agent.predict(s, false)(0, 0) + agent.act(s)(0, 0);
  g_counting = false;
  EXPECT_LE(g_allocations, 200);
  EXPECT_GE(sum, 0.0);
}
#endif
