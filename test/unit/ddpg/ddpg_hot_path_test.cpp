// The DDPG hot path: after warm-up, observe() (store, adapt parameter noise, train) makes no heap allocation
// and act() and predict() only the matrix they return. (What an update costs is measured by bench/, not by a timed
// test.) Allocations are counted by interposing malloc/calloc/realloc in this executable (glibc only), as in the nn
// tests.
#include <gtest/gtest.h>

#include <cstddef>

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
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env->step(a);
    const ParallelStep step = singleEnvStep(obs, a, r.reward, r.observation, false, false);
    const Eigen::MatrixXd obs_column = obs;  // the one env's observation as the batch interface takes it
    const uint64_t updates_before = agent.updates();
    g_allocations = 0;
    g_counting = true;
    for (int t = 0; t < 50; ++t)
    {
      agent.observe(step);
      agent.episodeStart(0);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0) << "observe()/episodeStart() allocated";
    EXPECT_EQ(agent.updates(), updates_before + 50);

    g_allocations = 0;
    g_counting = true;
    for (int t = 0; t < 10; ++t)
    {
      const Eigen::MatrixXd explore = agent.act(obs_column);
      const Eigen::MatrixXd greedy = agent.predict(obs_column, false);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 20) << "act() and predict() should allocate only the matrix they return";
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
