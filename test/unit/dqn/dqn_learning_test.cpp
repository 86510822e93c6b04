// DQN learns: with our tuned config (config/dqn_cartpole.yaml, read as the CLI reads it) it solves CartPole-v0
// by gym's criterion, a mean of 195 over 100 consecutive training episodes, within the target of 300 episodes.
// The seed (1) was fixed before any tuning; DISABLED_SeedSweep runs seeds 1..N of any config for the report:
//   SNAKE_RL_DQN_SEEDS=5 SNAKE_RL_DQN_CONFIG=config/thesis/dqn_cartpole.yaml
//   SNAKE_RL_DQN_SET="agent.gamma=0.95;agent.hidden_sizes=[32, 32]" snake_rl_test_dqn --gtest_also_run_disabled_tests
//   --gtest_filter='*SeedSweep*'
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <sstream>
#include <string>

#include "snake_rl/common/file_io.h"
#include "snake_rl/rl/dqn_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;

namespace
{
struct LearningResult
{
  uint64_t solved_at = 0;  // episode that completed the first 100-episode window with mean >= 195; 0: never
  uint64_t episodes = 0;
  uint64_t steps = 0;
  double best_window = -HUGE_VAL;  // best 100-episode mean seen
  double last_window = 0.0;        // mean of the last (up to) 100 episodes
  double seconds = 0.0;
};

train::RunConfig loadRunConfig(const std::string& path, const std::string& overrides)
{
  YAML::Node root = train::parseYaml(readFile(path), path);
  std::stringstream ss(overrides);
  for (std::string item; std::getline(ss, item, ';');)
    if (!item.empty())
      train::applyOverride(root, item);
  return train::parseRunConfig(root, path);
}

// Trains through the Trainer as the CLI would, stopping once solved or after `max_episodes`.
LearningResult trainUntilSolved(const train::RunConfig& run, uint64_t seed, uint64_t max_episodes, double threshold)
{
  rl::DqnConfig config;
  train::readFields(run.agent, config, "agent");
  env::EnvPtr env = train::makeEnv(run, seed);
  env::EnvPtr eval_env = train::makeEnv(run, seed + 1000);
  auto agent = std::make_unique<rl::DqnAgent>(config, env->observationSpace(), env->actionSpace(), seed);
  train::TrainerConfig tc;
  tc.total_steps = 0;
  tc.total_episodes = max_episodes;
  tc.eval_every = 0;
  train::Trainer trainer(std::move(env), std::move(eval_env), std::move(agent), tc, seed, seed + 1000);

  LearningResult result;
  std::deque<double> window;
  double sum = 0.0;
  trainer.on_episode = [&](const train::EpisodeRecord& rec)
  {
    window.push_back(rec.episode_return);
    sum += rec.episode_return;
    if (window.size() > 100)
    {
      sum -= window.front();
      window.pop_front();
    }
    if (std::getenv("SNAKE_RL_DQN_VERBOSE") != nullptr && rec.episode % 10 == 0)
    {
      double recent = 0.0;
      for (size_t k = window.size() - std::min<size_t>(10, window.size()); k < window.size(); ++k)
        recent += window[k] / 10.0;
      const rl::Metrics m = trainer.agent().metrics();
      std::printf("  episode %llu step %llu mean10 %.1f q %.2f loss %.4f eps %.3f\n",
                  static_cast<unsigned long long>(rec.episode), static_cast<unsigned long long>(rec.step), recent,
                  m.count("losses/q_values") ? m.at("losses/q_values") : 0.0,
                  m.count("losses/q_loss") ? m.at("losses/q_loss") : 0.0,
                  m.count("charts/epsilon") ? m.at("charts/epsilon") : 0.0);
    }
    if (window.size() == 100)
    {
      result.best_window = std::max(result.best_window, sum / 100.0);
      if (result.solved_at == 0 && sum / 100.0 >= threshold)
        result.solved_at = rec.episode;
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  while (result.solved_at == 0 && trainer.step())
  {
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.episodes = trainer.state().episode;
  result.steps = trainer.state().step;
  result.last_window = window.empty() ? 0.0 : sum / static_cast<double>(window.size());
  return result;
}

std::string sourcePath(const std::string& rel)
{
  return std::string(SNAKE_RL_SOURCE_DIR) + "/" + rel;
}

const char* envOr(const char* name, const char* fallback)
{
  const char* v = std::getenv(name);
  return v && *v ? v : fallback;
}
}  // namespace

TEST(DqnLearning, SolvesCartPoleWithin300Episodes)
{
  const train::RunConfig run = loadRunConfig(sourcePath("config/dqn_cartpole.yaml"), "");
  const LearningResult r = trainUntilSolved(run, 1, 300, 195.0);
  std::printf("[dqn cartpole seed 1] solved at episode %llu (%llu steps, %.1f s); best 100-mean %.1f\n",
              static_cast<unsigned long long>(r.solved_at), static_cast<unsigned long long>(r.steps), r.seconds,
              r.best_window);
  EXPECT_GT(r.solved_at, 0u) << "not solved in 300 episodes; best 100-episode mean " << r.best_window;
}

TEST(DqnLearning, DISABLED_SeedSweep)
{
  const std::string path = envOr("SNAKE_RL_DQN_CONFIG", sourcePath("config/dqn_cartpole.yaml").c_str());
  const int seeds = std::atoi(envOr("SNAKE_RL_DQN_SEEDS", "5"));
  const int first_seed = std::atoi(envOr("SNAKE_RL_DQN_FIRST_SEED", "1"));
  const uint64_t max_episodes = std::strtoull(envOr("SNAKE_RL_DQN_EPISODES", "1000"), nullptr, 10);
  const double threshold = std::atof(envOr("SNAKE_RL_DQN_THRESHOLD", "195"));
  const train::RunConfig run = loadRunConfig(path, envOr("SNAKE_RL_DQN_SET", ""));
  int solved = 0;
  for (int s = first_seed; s < first_seed + seeds; ++s)
  {
    const LearningResult r = trainUntilSolved(run, static_cast<uint64_t>(s), max_episodes, threshold);
    solved += r.solved_at > 0;
    std::printf("seed %d: solved_at %llu  episodes %llu  steps %llu  best100 %.1f  last100 %.1f  %.1f s\n", s,
                static_cast<unsigned long long>(r.solved_at), static_cast<unsigned long long>(r.episodes),
                static_cast<unsigned long long>(r.steps), r.best_window, r.last_window, r.seconds);
    std::fflush(stdout);
  }
  std::printf("%s: %d of %d seeds solved (threshold %.1f, budget %llu episodes)\n", path.c_str(), solved, seeds,
              threshold, static_cast<unsigned long long>(max_episodes));
}
