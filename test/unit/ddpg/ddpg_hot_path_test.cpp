// The DDPG hot path: after warm-up, observe() (store, adapt parameter noise, train) makes no heap allocation
// and act() only the returned vector; and one update at the thesis's shape (200-200, batch 32) is timed.
// Allocations are counted by interposing malloc/calloc/realloc in this executable (glibc only), as in the nn
// tests.
#include <gtest/gtest.h>

#include <chrono>
#include <cstddef>
#include <cstdio>
#include <ctime>

#include "ddpg_test_util.h"
#include "snake_rl/common/worker_pool.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/rl/ddpg_agent.h"

// Not under a sanitizer: it owns malloc, and the counter would replace it (SNAKE_RL_SANITIZED: run_sanitizers.sh).
#if defined(__GLIBC__) && !defined(SNAKE_RL_SANITIZED)
#include "../malloc_counter.h"

using namespace snake_rl;
using namespace snake_rl::rl;

TEST(DdpgHotPath, ObserveAndActDoNotAllocateAfterWarmUp)
{
  WorkerPool pool(2);
  for (const std::string noise : {"ou", "gaussian", "param", "none", "td3", "td3_threads"})
  {
    SCOPED_TRACE(noise);
    // Gaussian noise with the twin critic, delayed actor and target smoothing; the critics on two threads
    const bool td3 = noise.rfind("td3", 0) == 0;
    DdpgConfig c = test::smallConfig(td3 ? "gaussian" : noise);
    c.twin_critics = td3;
    c.policy_delay = td3 ? 2 : 1;
    c.target_noise = td3 ? 0.2 : 0.0;
    c.max_grad_norm = 1.0;
    c.critic_weight_decay = 1e-3;
    c.param_noise_reperturb_every = 7;
    DdpgAgent agent(c, test::pendulumObs(), test::pendulumAct(), 41);
    if (noise == "td3_threads")
      agent.setWorkerPool(&pool);
    auto env = env::makePendulumV0(10);
    Eigen::VectorXd obs;
    bool need_reset = true;
    test::drive(agent, *env, 300, obs, need_reset);  // warm-up: past learning_starts and an adaptation
    ASSERT_GT(agent.updates(), 0u);

    // Pre-recorded transitions, so the env's own allocations stay out of the count.
    const Eigen::VectorXd a = agent.act(obs, true);
    env::StepResult r = env->step(a);
    const uint64_t updates_before = agent.updates();
    g_allocations = 0;
    g_counting = true;
    for (int t = 0; t < 50; ++t)
    {
      agent.observe(obs, a, r.reward, r.observation, false, false);
      agent.episodeStart();
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0) << "observe()/episodeStart() allocated";
    EXPECT_EQ(agent.updates(), updates_before + 50);

    g_allocations = 0;
    g_counting = true;
    for (int t = 0; t < 10; ++t)
    {
      const Eigen::VectorXd explore = agent.act(obs, true);
      const Eigen::VectorXd greedy = agent.act(obs, false);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 20) << "act() should allocate only the vector it returns";
  }
}

TEST(DdpgHotPath, TheCounterSeesAllocations)
{
  g_allocations = 0;
  g_counting = true;
  Eigen::VectorXd v(100);
  v.setZero();
  g_counting = false;
  EXPECT_GT(g_allocations, 0);
  EXPECT_EQ(v.sum(), 0.0);
}
#endif

namespace
{
double threadCpuSeconds()
{
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct UpdateCost
{
  double wall_us = 1e300;  // best of three rounds
  double cpu_us = 1e300;   // this thread's CPU time, best of three: what the update costs on a loaded machine
};

UpdateCost costPerUpdate(int obs_dim, int act_dim, int width, int batch)
{
  snake_rl::rl::DdpgConfig c;
  c.actor_hidden = {width, width};
  c.critic_hidden = {width, width};
  c.batch_size = batch;
  c.buffer_size = 10000;
  c.learning_starts = 0;
  c.random_steps = 0;
  snake_rl::rl::DdpgAgent agent(c, snake_rl::rl::test::box(obs_dim, -1, 1), snake_rl::rl::test::box(act_dim, -1, 1), 1);
  Eigen::VectorXd obs = Eigen::VectorXd::Random(obs_dim);
  for (int t = 0; t < 2 * batch; ++t)  // fill the replay and warm up
  {
    const Eigen::VectorXd next = Eigen::VectorXd::Random(obs_dim);
    agent.observe(obs, Eigen::VectorXd::Random(act_dim), 0.1, next, false, false);
    obs = next;
  }
  // update() on a fixed batch: the update alone, without sampling
  snake_rl::rl::Batch batch_data;
  snake_rl::rl::ReplayBuffer copy = agent.replay();
  copy.sample(static_cast<size_t>(batch), batch_data);
  const int n = 500;
  UpdateCost cost;
  for (int round = 0; round < 3; ++round)
  {
    const double cpu0 = threadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < n; ++k)
      agent.update(batch_data);
    const double wall = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    cost.wall_us = std::min(cost.wall_us, wall / n);
    cost.cpu_us = std::min(cost.cpu_us, 1e6 * (threadCpuSeconds() - cpu0) / n);
  }
  return cost;
}
}  // namespace

TEST(DdpgHotPath, UpdateCostAtTheThesisShape)
{
  const UpdateCost pendulum = costPerUpdate(3, 1, 200, 32);
  const UpdateCost swimmer = costPerUpdate(8, 2, 200, 32);
  const UpdateCost tuned = costPerUpdate(3, 1, 128, 128);
  std::printf(
      "DDPG update (critic + actor + both targets), us per update, CPU time (wall):\n"
      "  200-200 batch 32, pendulum %.0f (%.0f), swimmer %.0f (%.0f); 128-128 batch 128 (tuned pendulum) "
      "%.0f (%.0f)\n",
      pendulum.cpu_us, pendulum.wall_us, swimmer.cpu_us, swimmer.wall_us, tuned.cpu_us, tuned.wall_us);
  // Loose bound: a regression (an allocation per layer, a naive product) costs far more.
  EXPECT_LT(swimmer.cpu_us, 1000.0);
}
