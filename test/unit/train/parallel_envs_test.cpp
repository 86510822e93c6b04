// Parallel envs (trainer.num_envs, trainer.threads): the thread count never changes a number, a run with
// several envs resumes exactly, bad combinations are refused, and an env that fails (EnvUnavailable, the
// ROS env's simulator restart) costs its episode and nothing else.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "snake_rl/common/error.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/env/wrapper.h"
#include "snake_rl/rl/ppo_agent.h"
#include "snake_rl/rl/random_agent.h"
#include "snake_rl/train/session.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;
using namespace snake_rl::train;
namespace fs = std::filesystem;

namespace
{
std::string tempDir(const std::string& name)
{
  const fs::path p = fs::path(::testing::TempDir()) / ("snake_rl_par_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

std::vector<std::string> rowsWithoutWall(const std::string& path)
{
  std::ifstream in(path);
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line))
    rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

SessionOptions ppoPendulum(const std::string& out, int num_envs, int threads)
{
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "pendulum";
  o.total_steps = 6000;
  o.seed = 5;
  o.out = out;
  o.overrides = {"agent.actor_hidden_sizes=[16, 16]",
                 "agent.critic_hidden_sizes=[16, 16]",
                 "agent.n_steps=512",
                 "agent.n_epochs=2",
                 "trainer.eval_every=2000",
                 "trainer.eval_episodes=4",
                 "trainer.num_envs=" + std::to_string(num_envs),
                 "trainer.threads=" + std::to_string(threads)};
  return o;
}

/// Fails like a simulator that died: step number `fail_step` (1-based, counted over the env's life) throws
/// EnvUnavailable; with `reset_failures` > 0 the next that many resets throw too.
class FlakyEnv : public env::Wrapper
{
public:
  FlakyEnv(env::EnvPtr inner, uint64_t fail_step, int reset_failures)
    : Wrapper(std::move(inner)), fail_step_(fail_step), reset_failures_(reset_failures)
  {
  }
  Eigen::VectorXd reset(std::optional<uint64_t> seed) override
  {
    if (failed_ && reset_failures_ > 0)
    {
      --reset_failures_;
      throw EnvUnavailable("flaky env: still down");
    }
    return inner_->reset(seed);
  }
  env::StepResult step(const Eigen::VectorXd& action) override
  {
    if (++steps_ == fail_step_)
    {
      failed_ = true;
      throw EnvUnavailable("flaky env: gone");
    }
    return inner_->step(action);
  }

private:
  uint64_t fail_step_;
  int reset_failures_;
  uint64_t steps_ = 0;
  bool failed_ = false;
};

std::vector<env::EnvPtr> pendulums(int n)
{
  std::vector<env::EnvPtr> v;
  v.reserve(n);
  for (int i = 0; i < n; ++i)
    v.push_back(env::makePendulumV0());
  return v;
}
}  // namespace

TEST(ParallelEnvs, TheThreadCountDoesNotChangeAnyNumber)
{
  std::vector<std::string> episodes[2];
  std::vector<std::string> evaluations[2];
  for (int k = 0; k < 2; ++k)
  {
    const std::string out = tempDir("threads" + std::to_string(k));
    Session s(ppoPendulum(out, 2, k + 1));
    s.trainer().run();
    s.finish();
    episodes[k] = rowsWithoutWall(out + "/episodes.csv");
    evaluations[k] = rowsWithoutWall(out + "/evaluations.csv");
    fs::remove_all(out);
  }
  ASSERT_EQ(episodes[0].size(), 30u);  // 6000 steps of 200-step episodes over two envs
  EXPECT_EQ(episodes[0], episodes[1]);
  EXPECT_EQ(evaluations[0], evaluations[1]);
}

TEST(ParallelEnvs, TwoEnvsLearnFromBothTrajectories)
{
  const std::string out = tempDir("two");
  Session s(ppoPendulum(out, 2, 1));
  s.trainer().run();
  const auto& ppo = dynamic_cast<const rl::PpoAgent&>(s.trainer().agent());
  EXPECT_EQ(ppo.rolloutBuffer().nEnvs(), 2u);
  EXPECT_EQ(ppo.rolloutBuffer().nSteps(), 256u);  // n_steps 512 is the rollout over both envs
  EXPECT_EQ(ppo.stepsObserved(), 6000u);
  EXPECT_EQ(ppo.updates(), 11u);  // floor(6000 / 512)
  EXPECT_EQ(s.trainer().state().step, 6000u);
  fs::remove_all(out);
}

TEST(ParallelEnvs, RefusesWhatCannotRunInParallel)
{
  const std::string out = tempDir("refuse");
  SessionOptions o = ppoPendulum(out, 3, 1);  // 512 is not a multiple of 3
  try
  {
    Session s(o);
    FAIL() << "expected a ConfigError";
  }
  catch (const ConfigError& e)
  {
    EXPECT_NE(std::string(e.what()).find("agent.n_steps"), std::string::npos) << e.what();
  }
  fs::remove_all(out);
  SessionOptions w;
  w.algorithm = "wave";
  w.env = "swimmer";
  w.total_steps = 1000;
  w.out = out;
  w.overrides = {"trainer.num_envs=2"};
  EXPECT_THROW(Session{w}, ConfigError);
  fs::remove_all(out);
  SessionOptions z = ppoPendulum(out, 0, 1);
  EXPECT_THROW(Session{z}, ConfigError);
  fs::remove_all(out);
}

TEST(ParallelEnvs, ACheckpointNeedsTheSameNumberOfEnvs)
{
  const std::string out = tempDir("ckpt");
  Session s(ppoPendulum(out, 2, 1));
  for (int i = 0; i < 100; ++i)
    s.trainer().step();
  const std::string path = s.saveCheckpoint("two");
  const std::string out1 = tempDir("ckpt1");
  Session one(ppoPendulum(out1, 1, 1));
  EXPECT_THROW(one.loadCheckpoint(path), SerializationError);
  EXPECT_EQ(one.trainer().state().step, 0u);
  fs::remove_all(out);
  fs::remove_all(out1);
}

TEST(ParallelEnvs, AFailedEnvStepDropsOnlyItsEpisode)
{
  TrainerConfig cfg;
  cfg.total_steps = 2000;
  cfg.eval_every = 0;
  cfg.num_envs = 2;
  std::vector<env::EnvPtr> envs;
  envs.push_back(env::makePendulumV0());
  envs.push_back(std::make_unique<FlakyEnv>(env::makePendulumV0(), 250, 0));  // dies 50 steps into episode 2
  std::vector<EpisodeRecord> episodes;
  Trainer t(std::move(envs), pendulums(1), std::make_unique<rl::RandomAgent>(env::makePendulumV0()->actionSpace(), 1),
            cfg, 3, 99);
  t.on_episode = [&](const EpisodeRecord& r) { episodes.push_back(r); };
  t.run();
  EXPECT_EQ(t.state().interrupted_episodes, 1u);
  // 1999 real steps after 1000 vector steps (env 1's failed step is not one), so one more: the budget is
  // reached at the first vector step that gets there.
  EXPECT_EQ(t.state().step, 2001u);
  // Env 0: 1001 steps, 5 episodes. Env 1: one episode, the broken one (dropped), then 3 whole ones and an
  // unfinished one: every logged episode is a whole 200-step one.
  EXPECT_EQ(episodes.size(), 9u);
  for (const auto& e : episodes)
    EXPECT_EQ(e.length, 200u);
}

TEST(ParallelEnvs, AnEnvThatCannotResetLeavesTheTrainerAsItWas)
{
  TrainerConfig cfg;
  cfg.total_steps = 1000;
  cfg.eval_every = 0;
  const env::Space box = env::makePendulumV0()->actionSpace();
  rl::PpoConfig pc;
  pc.actor_hidden_sizes = {8};
  pc.critic_hidden_sizes = {8};
  pc.n_steps = 64;
  auto flaky = std::make_unique<FlakyEnv>(env::makePendulumV0(), 30, 2);
  auto ppo = std::make_unique<rl::PpoAgent>(pc, env::makePendulumV0()->observationSpace(), box, 1);
  Trainer t(std::move(flaky), env::makePendulumV0(), std::move(ppo), cfg, 3, 99);
  for (int i = 0; i < 30; ++i)
    t.step();  // the 30th step fails: interrupted
  EXPECT_EQ(t.state().interrupted_episodes, 1u);
  EXPECT_EQ(t.state().step, 29u);
  EXPECT_THROW(t.step(), EnvUnavailable);
  EXPECT_THROW(t.step(), EnvUnavailable);
  EXPECT_EQ(t.state().step, 29u);
  EXPECT_TRUE(t.state().envs[0].need_reset);
  t.run();  // back
  EXPECT_EQ(t.state().step, 1000u);
  const auto& agent = dynamic_cast<const rl::PpoAgent&>(t.agent());
  EXPECT_EQ(agent.stepsObserved(), 1000u);  // the filler transition of the broken step is not counted
}
