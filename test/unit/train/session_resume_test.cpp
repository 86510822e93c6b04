// Issue 3's resume guarantee, for every algorithm: run A trains to step 4000 writing a checkpoint at step
// 2000; run B resumes from A's step-2000 checkpoint and trains to 4000. B's episodes.csv rows must equal A's
// rows after step 2000 exactly (wall time aside), and so must the final evaluation. Small networks and
// short warm-ups make sure updates (and, for off-policy agents, the replay buffer) matter before step 2000.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/train/session.h"

using namespace snake_rl;
using namespace snake_rl::train;
namespace fs = std::filesystem;

namespace
{
struct Case
{
  std::string algorithm;
  std::string env;
  std::vector<std::string> overrides;
};

std::string tempDir(const std::string& name)
{
  const fs::path p = fs::path(::testing::TempDir()) / ("snake_rl_resume_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

/// Rows of a CSV whose column `step_column` (0-based) is > step, without the last column (wall_s) unless
/// `keep_last`.
std::vector<std::string> rowsAfter(const std::string& csv, uint64_t step, int step_column, bool keep_last = false)
{
  std::ifstream in(csv);
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line))
  {
    std::stringstream ss(line);
    std::string at;
    for (int c = 0; c <= step_column; ++c)
      std::getline(ss, at, ',');
    if (std::stoull(at) > step)
      rows.push_back(keep_last ? line : line.substr(0, line.rfind(',')));  // drop wall_s
  }
  return rows;
}

void PrintTo(const Case& c, std::ostream* os)
{
  *os << c.algorithm << " on " << c.env;
}

class ResumeTest : public ::testing::TestWithParam<Case>
{
};
}  // namespace

TEST_P(ResumeTest, ResumedRunReproducesTheOriginalEpisodesExactly)
{
  const Case& c = GetParam();
  const std::string out_a = tempDir(c.algorithm + "_a");
  const std::string out_b = tempDir(c.algorithm + "_b");
  std::vector<std::string> base = {"trainer.eval_every=1000", "trainer.eval_episodes=2"};
  base.insert(base.end(), c.overrides.begin(), c.overrides.end());

  double final_a = 0.0;
  TrainerState state_a;
  {
    SessionOptions o;
    o.algorithm = c.algorithm;
    o.env = c.env;
    o.overrides = base;
    o.total_steps = 4000;
    o.checkpoint_every = 2000;
    o.seed = 11;
    o.out = out_a;
    Session s(o);
    s.trainer().run();
    final_a = s.finish().mean_return;
    EXPECT_GT(s.trainer().agent().stepsObserved(), 0u);
    state_a = s.trainer().state();
  }
  double final_b = 0.0;
  TrainerState state_b;
  {
    SessionOptions o;
    o.resume = out_a + "/checkpoints/step_2000.ckpt";
    o.total_steps = 4000;
    o.out = out_b;
    Session s(o);
    ASSERT_EQ(s.trainer().state().step, 2000u);
    s.trainer().run();
    final_b = s.finish().mean_return;
    state_b = s.trainer().state();
  }
  const auto rows_a = rowsAfter(out_a + "/episodes.csv", 2000, 1);
  const auto rows_b = rowsAfter(out_b + "/episodes.csv", 2000, 1);
  ASSERT_FALSE(rows_a.empty());
  EXPECT_EQ(rows_b, rows_a);
  EXPECT_EQ(final_b, final_a);
  EXPECT_EQ(rowsAfter(out_b + "/evaluations.csv", 2000, 0), rowsAfter(out_a + "/evaluations.csv", 2000, 0));
  // The agent's diagnostics and the best evaluation so far continue too.
  const auto metrics_a = rowsAfter(out_a + "/metrics.csv", 2000, 0, true);
  EXPECT_EQ(rowsAfter(out_b + "/metrics.csv", 2000, 0, true), metrics_a);
  if (c.algorithm != "wave")
  {
    EXPECT_FALSE(metrics_a.empty());
  }
  EXPECT_EQ(state_b.best_eval_return, state_a.best_eval_return);
  EXPECT_EQ(state_b.best_eval_step, state_a.best_eval_step);
  EXPECT_GT(state_a.best_eval_step, 0u);
  fs::remove_all(out_a);
  fs::remove_all(out_b);
}

INSTANTIATE_TEST_SUITE_P(
    EveryAlgorithm, ResumeTest,
    ::testing::Values(
        Case{"dqn",
             "cartpole",
             {"agent.hidden_sizes=[32, 32]", "agent.learning_starts=200", "agent.buffer_size=5000",
              "agent.epsilon_decay_steps=1000", "agent.prioritized=true", "agent.double_dqn=true",
              "agent.dueling=true"}},
        Case{"ddpg",
             "pendulum",
             {"agent.actor_hidden=[32, 32]", "agent.critic_hidden=[32, 32]", "agent.learning_starts=300",
              "agent.random_steps=300", "agent.buffer_size=10000", "agent.noise=ou"}},
        Case{"ddpg",
             "pendulum",
             {"agent.actor_hidden=[32, 32]", "agent.critic_hidden=[32, 32]", "agent.learning_starts=300",
              "agent.random_steps=300", "agent.buffer_size=10000", "agent.noise=param"}},
        Case{"ppo",
             "pendulum",
             {"agent.actor_hidden_sizes=[32, 32]", "agent.critic_hidden_sizes=[32, 32]", "agent.n_steps=768",
              "agent.minibatch_size=64", "agent.n_epochs=2", "agent.normalize_observations=true",
              "agent.normalize_reward=true"}},
        Case{"ppo",
             "swimmer",
             {"agent.actor_hidden_sizes=[16, 16]", "agent.critic_hidden_sizes=[16, 16]", "agent.rollout_episodes=1",
              "agent.minibatch_size=100", "agent.n_epochs=1", "agent.std_mode=normal",
              "env_options.max_episode_steps=300"}},
        Case{"ppo",
             "pendulum",
             {"agent.actor_hidden_sizes=[32, 32]", "agent.critic_hidden_sizes=[32, 32]", "agent.n_steps=768",
              "agent.minibatch_size=64", "agent.n_epochs=2", "trainer.num_envs=2", "trainer.threads=2"}},
        Case{"ppo",
             "swimmer",
             {"agent.actor_hidden_sizes=[16, 16]", "agent.critic_hidden_sizes=[16, 16]", "agent.rollout_episodes=1",
              "agent.minibatch_size=100", "agent.n_epochs=1", "agent.std_mode=uniform",
              "env_options.max_episode_steps=300", "trainer.num_envs=2"}},
        // An observation history of 3 with 2 envs: the stacks resume with the envs.
        Case{"ppo",
             "swimmer",
             {"agent.actor_hidden_sizes=[16, 16]", "agent.critic_hidden_sizes=[16, 16]", "agent.rollout_episodes=1",
              "agent.minibatch_size=100", "agent.n_epochs=1", "env_options.max_episode_steps=300", "trainer.num_envs=2",
              "env_options.history=3"}},
        // Every kind of domain randomization at once: the draws, the delay line and the noise stream resume.
        Case{"ppo",
             "swimmer",
             {"agent.actor_hidden_sizes=[16, 16]", "agent.critic_hidden_sizes=[16, 16]", "agent.rollout_episodes=1",
              "agent.minibatch_size=100", "agent.n_epochs=1", "env_options.max_episode_steps=300", "trainer.num_envs=2",
              "env_options.dr_viscosity_min=0.25", "env_options.dr_viscosity_max=4", "env_options.dr_density_min=0.5",
              "env_options.dr_density_max=2", "env_options.dr_gear_min=0.8", "env_options.dr_gear_max=1.2",
              "env_options.dr_mass_min=0.7", "env_options.dr_mass_max=1.3", "env_options.dr_observation_noise=0.02",
              "env_options.dr_action_delay_max=2"}},
        Case{"ddpg",
             "pendulum",
             {"agent.actor_hidden=[32, 32]", "agent.critic_hidden=[32, 32]", "agent.learning_starts=300",
              "agent.random_steps=300", "agent.buffer_size=10000", "agent.noise=ou", "trainer.num_envs=2"}},
        Case{"ddpg",
             "pendulum",
             {"agent.actor_hidden=[32, 32]", "agent.critic_hidden=[32, 32]", "agent.learning_starts=300",
              "agent.random_steps=300", "agent.buffer_size=10000", "agent.noise=gaussian", "agent.twin_critics=true",
              "agent.policy_delay=2", "agent.target_noise=0.2"}},
        Case{"wave", "swimmer", {"agent.population=3", "agent.elites=1", "env_options.max_episode_steps=250"}}),
    [](const ::testing::TestParamInfo<Case>& info)
    { return info.param.algorithm + "_" + info.param.env + "_" + std::to_string(info.index); });

TEST(Checkpoints, OnlyTheNewestPeriodicCheckpointsAreKept)
{
  const std::string out = tempDir("keep");
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "pendulum";
  o.total_steps = 1000;
  o.checkpoint_every = 200;
  o.seed = 2;
  o.out = out;
  o.overrides = {"agent.n_steps=100", "agent.minibatch_size=50", "trainer.keep_checkpoints=2", "trainer.eval_every=0",
                 "trainer.eval_episodes=1"};
  {
    Session s(o);
    s.saveCheckpoint("best");  // a named one: never pruned
    s.trainer().run();
    s.finish();
  }
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(out + "/checkpoints"))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"best.ckpt", "final.ckpt", "step_1000.ckpt", "step_800.ckpt"}));
  fs::remove_all(out);
}

TEST(Checkpoints, BestCheckpointHoldsTheBestPeriodicEvaluationsPolicy)
{
  const std::string out = tempDir("best");
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "pendulum";
  o.total_steps = 3000;
  o.seed = 4;
  o.out = out;
  o.overrides = {"agent.n_steps=200", "agent.minibatch_size=50", "trainer.eval_every=500", "trainer.eval_episodes=2",
                 "agent.lr_actor=0.003"};
  std::vector<EvalResult> evaluations;
  {
    Session s(o);
    auto log = s.trainer().on_evaluation;
    s.trainer().on_evaluation = [&](const EvalResult& r)
    {
      evaluations.push_back(r);
      log(r);
    };
    s.trainer().run();
    s.finish();
  }
  ASSERT_EQ(evaluations.size(), 6u);
  const auto best = std::max_element(evaluations.begin(), evaluations.end(),
                                     [](const auto& a, const auto& b) { return a.mean_return < b.mean_return; });
  double running = -std::numeric_limits<double>::infinity();
  for (const EvalResult& r : evaluations)
  {
    EXPECT_EQ(r.best, r.mean_return > running) << "step " << r.step;
    running = std::max(running, r.mean_return);
  }
  // The test is only worth its name if the best is not simply the last.
  ASSERT_NE(best->step, evaluations.back().step) << "pick a config whose evaluations do not rise monotonically";

  RunSpec spec;
  auto trainer = loadTrainerForEvaluation(out + "/checkpoints/best.ckpt", "", o.seed + kEvalSeedOffset, &spec);
  EXPECT_EQ(trainer->state().step, best->step);
  EXPECT_EQ(trainer->state().best_eval_return, best->mean_return);
  EXPECT_EQ(trainer->evaluate(2, true).mean_return, best->mean_return);
  fs::remove_all(out);
}

TEST(Checkpoints, BestCheckpointLeavesTheReplayBufferOut)
{
  const std::string out = tempDir("best_replay");
  SessionOptions o;
  o.algorithm = "ddpg";
  o.env = "pendulum";
  o.total_steps = 600;
  o.seed = 4;
  o.out = out;
  o.overrides = {"agent.actor_hidden=[16]", "agent.critic_hidden=[16]", "agent.learning_starts=200",
                 "agent.random_steps=200",  "agent.buffer_size=1000",   "trainer.eval_every=400",
                 "trainer.eval_episodes=1"};
  {
    Session s(o);
    s.trainer().run();
    s.finish();
  }
  const auto replay_size = [](const std::string& path)
  { return dynamic_cast<rl::DdpgAgent&>(loadTrainerForEvaluation(path, "", 0)->agent()).replay().size(); };
  EXPECT_EQ(replay_size(out + "/checkpoints/best.ckpt"), 0u);
  EXPECT_EQ(replay_size(out + "/checkpoints/final.ckpt"), 600u);
  fs::remove_all(out);
}

TEST(Checkpoints, KeepBestOffWritesNoBestCheckpoint)
{
  const std::string out = tempDir("nobest");
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "pendulum";
  o.total_steps = 1000;
  o.seed = 4;
  o.out = out;
  o.overrides = {"agent.n_steps=200", "agent.minibatch_size=50", "trainer.eval_every=500", "trainer.eval_episodes=1",
                 "trainer.keep_best=false"};
  {
    Session s(o);
    s.trainer().run();
    s.finish();
  }
  EXPECT_FALSE(fs::exists(out + "/checkpoints/best.ckpt"));
  EXPECT_TRUE(fs::exists(out + "/checkpoints/final.ckpt"));
  fs::remove_all(out);
}

TEST(SessionConfig, OverrideTextWithAMapAsAKeyIsAConfigErrorNamingTheOverrides)
{
  // The start service's YAML overrides are merged into the config file's tree before it is parsed; a complex key
  // there ("? [a, b]: 1") must be refused as one in a config file is, not end in yaml-cpp's bad conversion.
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "pendulum";
  o.out = tempDir("complex_key");
  for (const char* text : {"agent: {? [a, b]: 1}", "? {x: 1}: 2"})
  {
    o.config_text = text;
    try
    {
      Session s(o);
      ADD_FAILURE() << "no throw for " << text;
    }
    catch (const ConfigError& e)
    {
      EXPECT_NE(std::string(e.what()).find("config overrides: a key must be a name"), std::string::npos) << e.what();
    }
  }
  fs::remove_all(o.out);
}
