// PPO learns: the shipped swimmer and pendulum configs (and the swimmer's with the adaptive and morph std
// modes), driven by the real Trainer for a small budget, clearly beat the random policy in deterministic
// evaluation. Thresholds were set from runs on several seeds (the
// numbers are in the comments), with margin; the test uses one fixed seed.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "snake_rl/common/random.h"
#include "snake_rl/rl/ppo_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/trainer.h"

namespace snake_rl::rl::test
{
namespace
{
train::RunConfig shippedConfig(const std::string& name)
{
  const std::string path = std::string(SNAKE_RL_SOURCE_DIR) + "/config/" + name;
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return train::parseRunConfig(train::parseYaml(text.str(), path), path);
}

/// Trains the config's PPO agent for `steps` and returns the mean deterministic return of `episodes` episodes.
double trainAndEvaluate(const train::RunConfig& run, uint64_t steps, int episodes, uint64_t seed)
{
  PpoConfig config;
  train::readFields(run.agent, config, "agent");
  // The config's parallel envs and threads, as `train` runs it.
  train::TrainerConfig tc = run.trainer;
  tc.total_steps = steps;
  tc.total_episodes = 0;
  tc.eval_every = 0;
  std::vector<env::EnvPtr> envs;
  envs.reserve(tc.num_envs);
  for (int i = 0; i < tc.num_envs; ++i)
    envs.push_back(train::makeEnv(run, seed + static_cast<uint64_t>(i)));
  std::vector<env::EnvPtr> eval_envs;
  eval_envs.push_back(train::makeEnv(run, seed + 1000));
  auto agent = std::make_unique<PpoAgent>(config, envs[0]->observationSpace(), envs[0]->actionSpace(), seed);
  train::Trainer trainer(std::move(envs), std::move(eval_envs), std::move(agent), tc, seed, 1000);
  trainer.run();
  EXPECT_EQ(trainer.agent().stepsObserved(), steps);
  return trainer.evaluate(episodes, true).mean_return;
}

/// Mean return of uniformly random actions over `episodes` episodes.
double randomPolicyReturn(const train::RunConfig& run, int episodes)
{
  env::EnvPtr env = train::makeEnv(run, 0);
  const env::Space& space = env->actionSpace();
  Rng rng(5);
  double total = 0.0;
  for (int k = 0; k < episodes; ++k)
  {
    env->reset(1000 + static_cast<uint64_t>(k));
    for (;;)
    {
      Eigen::VectorXd a(space.dim());
      for (int i = 0; i < space.dim(); ++i)
        a[i] = uniform(rng, space.low[i], space.high[i]);
      const env::StepResult r = env->step(a);
      total += r.reward;
      if (r.terminated || r.truncated)
        break;
    }
  }
  return total / episodes;
}
}  // namespace

TEST(PpoLearning, SwimmerBeatsTheRandomPolicyClearly)
{
  const train::RunConfig run = shippedConfig("ppo_swimmer.yaml");
  const double random_return = randomPolicyReturn(run, 5);
  EXPECT_LT(random_return, 20.0);
  // 100k steps of config/ppo_swimmer.yaml (two envs), seed 1: 310 (5 deterministic episodes; without the entropy
  // bonus, ent_coef 0, seeds 1..5 gave 268, 275, 314, 218, 171, and with one env 202, 214, 297, 227, 231);
  // the random policy scores about 0 to 15, the gait PPO with lambda 0.95 settles in about 150.
  const double learned = trainAndEvaluate(run, 100000, 5, 1);
  RecordProperty("random_return", std::to_string(random_return));
  RecordProperty("learned_return", std::to_string(learned));
  EXPECT_GT(learned, 120.0) << "random policy: " << random_return;
}

// The thesis's two proposals learn too (docs/RESULTS.md "Exploration: the thesis's two proposals"). Seeds 1-5,
// config/ppo_swimmer.yaml, the CLI's 5-episode evaluation (avx512 path): `adaptive` at 100k steps 117, 140, 262, 62,
// 226; `morph` (its adaptive drive) at 200k steps 220, 165, 153, 56, 214 (at 100k one seed of three was still at -5:
// the uniform part's draws carry little gradient, so it learns about half as fast).
TEST(PpoLearning, TheAdaptiveStdAndTheMorphingDistributionLearnTheSwimmer)
{
  train::RunConfig run = shippedConfig("ppo_swimmer.yaml");
  run.agent["std_mode"] = "adaptive";
  const double adaptive = trainAndEvaluate(run, 100000, 5, 1);
  RecordProperty("adaptive_return", std::to_string(adaptive));
  EXPECT_GT(adaptive, 60.0);
  run.agent["std_mode"] = "morph";
  const double morph = trainAndEvaluate(run, 200000, 5, 1);
  RecordProperty("morph_return", std::to_string(morph));
  EXPECT_GT(morph, 60.0);
}

TEST(PpoLearning, PendulumImprovesMarkedly)
{
  const train::RunConfig run = shippedConfig("ppo_pendulum.yaml");
  const double random_return = randomPolicyReturn(run, 10);
  EXPECT_LT(random_return, -900.0);
  // 50k steps on seeds 1..5: -207 to -231 on the avx512 path, -186 to -208 on the generic one (20 deterministic
  // episodes, the CLI's evaluate).
  const double learned = trainAndEvaluate(run, 50000, 20, 1);
  RecordProperty("random_return", std::to_string(random_return));
  RecordProperty("learned_return", std::to_string(learned));
  EXPECT_GT(learned, -500.0) << "random policy: " << random_return;
}

}  // namespace snake_rl::rl::test
