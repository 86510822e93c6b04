// The open-loop wave baseline: its gait, its search, its checkpoint.
#include <gtest/gtest.h>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/rl/wave_agent.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;

namespace
{
std::string swimmerUrdf()
{
  return std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/swimmer3.urdf";
}
}  // namespace

TEST(WaveAgent, GaitIsTheTravellingWaveClippedToTheActionBounds)
{
  env::Swimmer sw(swimmerUrdf());
  rl::WaveAgent agent(rl::WaveConfig{}, sw.actionSpace(), 1);
  const Eigen::Vector3d p(0.8, 0.5, 1.0);
  const Eigen::VectorXd a = agent.gait(p, 10);  // t = 0.4 s
  ASSERT_EQ(a.size(), 2);
  EXPECT_DOUBLE_EQ(a[0], 0.8 * std::sin(2 * M_PI * 0.5 * 0.4));
  EXPECT_DOUBLE_EQ(a[1], 0.8 * std::sin(2 * M_PI * 0.5 * 0.4 - 1.0));
  EXPECT_DOUBLE_EQ(agent.gait(Eigen::Vector3d(5.0, 0.25, 0.0), 25)[0], 1.0);  // clipped at the bound
}

TEST(WaveAgent, SearchFindsAGaitThatSwimsForward)
{
  env::SwimmerParams params;
  params.reset_noise_scale = 0.1;
  rl::WaveConfig cfg;
  train::TrainerConfig tc;
  tc.total_steps = 8 * 24 * 1000;  // 8 generations of 24 episodes
  tc.eval_every = 0;
  auto agent = std::make_unique<rl::WaveAgent>(cfg, env::Swimmer(swimmerUrdf()).actionSpace(), 3);
  train::Trainer t(std::make_unique<env::Swimmer>(swimmerUrdf(), params),
                   std::make_unique<env::Swimmer>(swimmerUrdf(), params), std::move(agent), tc, 3, 1000);
  t.run();
  auto& wave = dynamic_cast<rl::WaveAgent&>(t.agent());
  // A hand-picked wave (A 1, f 0.5 Hz, phi 1 rad) scores about 150; the search must at least match it.
  EXPECT_GT(wave.bestReturn(), 150.0) << "best " << wave.best().transpose();
  const auto eval = t.evaluate(5);
  EXPECT_GT(eval.mean_return, 120.0);
}

TEST(WaveAgent, SaveLoadContinuesTheSearchExactly)
{
  env::Swimmer sw(swimmerUrdf());
  rl::WaveConfig cfg;
  cfg.population = 4;
  cfg.elites = 2;
  rl::WaveAgent a(cfg, sw.actionSpace(), 9);
  rl::WaveAgent b(cfg, sw.actionSpace(), 1);
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(8);
  auto episode = [&](rl::WaveAgent& agent, int n)
  {
    for (int e = 0; e < n; ++e)
    {
      agent.episodeStart(0);
      for (int k = 0; k < 5; ++k)
      {
        const auto act = agent.act(obs);
        agent.observe(rl::singleEnvStep(obs, act, act.sum(), obs, false, k == 4));
      }
    }
  };
  episode(a, 6);
  BinaryWriter w;
  a.save(w, {});
  BinaryReader r(w.buffer(), "test");
  b.load(r);
  episode(a, 7);
  episode(b, 7);
  EXPECT_EQ(a.best(), b.best());
  EXPECT_EQ(a.bestReturn(), b.bestReturn());
  EXPECT_EQ(a.act(obs), b.act(obs));
}

TEST(WaveAgent, BadConfigAndDiscreteActionsAreRejected)
{
  rl::WaveConfig cfg;
  cfg.elites = 0;
  EXPECT_THROW(cfg.validate(), ConfigError);
  EXPECT_THROW(rl::WaveAgent(rl::WaveConfig{}, env::Space::discrete(3), 1), InvalidArgument);
}
