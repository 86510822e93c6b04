// The tasks through the trainer: evaluations report the task's measures (and evaluations.csv has them),
// checkpoints carry the task, and an evaluation under changed env options (evaluate --set) works or is
// refused with a reason.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/train/session.h"

using namespace snake_rl;
using namespace snake_rl::train;
namespace fs = std::filesystem;

namespace
{
std::string tempDir(const std::string& name)
{
  std::string dir = ::testing::TempDir() + "snake_rl_task_eval_" + name;
  fs::remove_all(dir);
  return dir;
}

/// A short PPO run of `task` on the swimmer (100-step episodes), saved as `name`; returns the checkpoint path.
std::string trainShort(const std::string& out, const std::string& task, EvalResult* final_eval)
{
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "swimmer";
  o.total_steps = 1000;
  o.seed = 3;
  o.out = out;
  o.overrides = {"env_options.task=" + task,
                 "env_options.max_episode_steps=100",
                 "agent.n_steps=500",
                 "agent.minibatch_size=100",
                 "trainer.eval_every=0",
                 "trainer.eval_episodes=3",
                 "env_options.goal_distance_min=0.2",
                 "env_options.goal_distance_max=0.6",
                 "env_options.goal_radius=0.5",
                 "env_options.cmd_resample_min=1",
                 "env_options.cmd_resample_max=2"};
  Session s(o);
  s.trainer().run();
  *final_eval = s.finish();
  return out + "/checkpoints/final.ckpt";
}

std::vector<std::string> lines(const std::string& path)
{
  std::ifstream in(path);
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line))
    out.push_back(line);
  return out;
}
}  // namespace

TEST(TaskEvaluation, VelocityRunsReportTrackingErrorsInTheResultAndTheCsv)
{
  const std::string out = tempDir("velocity");
  EvalResult r;
  trainShort(out, "velocity", &r);
  EXPECT_EQ(r.task.task, "velocity");
  EXPECT_EQ(r.task.tracking_steps, 300u);  // 3 episodes of 100 steps
  EXPECT_TRUE(std::isfinite(r.task.trackingRmseSpeed()));
  EXPECT_GT(r.task.trackingRmseSpeed(), 0.0);
  EXPECT_TRUE(std::isnan(r.task.successRate()));
  const std::vector<std::string> csv = lines(out + "/evaluations.csv");
  ASSERT_GE(csv.size(), 2u);
  EXPECT_EQ(csv[0],
            "step,mean_return,std_return,episodes,tracking_rmse_speed,tracking_rmse_yaw_rate,success_rate,"
            "mean_time_to_goal,wall_s");
  // step, mean, std, episodes, two RMSEs, two empty goal columns, wall.
  const std::string& last = csv.back();
  EXPECT_NE(last.find(",,"), std::string::npos) << last;
  EXPECT_NE(last.find(std::to_string(r.task.trackingRmseSpeed()).substr(0, 5)), std::string::npos) << last;
  fs::remove_all(out);
}

TEST(TaskEvaluation, GoalRunsReportSuccessAndTimeToGoal)
{
  const std::string out = tempDir("goal");
  EvalResult r;
  trainShort(out, "goal", &r);
  EXPECT_EQ(r.task.task, "goal");
  EXPECT_GE(r.task.goals_given, 3u);  // at least one per episode
  EXPECT_LE(r.task.goals_reached, r.task.goals_given);
  EXPECT_GE(r.task.successRate(), 0.0);
  EXPECT_LE(r.task.successRate(), 1.0);
  EXPECT_TRUE(std::isnan(r.task.trackingRmseSpeed()));

  // One target per episode (goal_count 1): every episode's target is counted, the first one included.
  const auto one = loadTrainerForEvaluation(
      out + "/checkpoints/final.ckpt", "", 0, nullptr, 0,
      {"env_options.goal_count=1", "env_options.goal_distance_min=3", "env_options.goal_distance_max=4"});
  const EvalResult e = one->evaluate(4);
  EXPECT_EQ(e.task.goals_given, 4u);
  fs::remove_all(out);
}

TEST(TaskEvaluation, ACheckpointCarriesItsTaskAndEvaluatesUnderChangedEnvOptions)
{
  const std::string out = tempDir("set");
  EvalResult trained;
  const std::string ckpt = trainShort(out, "velocity", &trained);

  // Same options: the same numbers as the run's own final evaluation would give for these seeds.
  const auto plain = loadTrainerForEvaluation(ckpt, "", 0);
  const EvalResult a = plain->evaluate(2);
  EXPECT_EQ(a.task.task, "velocity");
  const auto again = loadTrainerForEvaluation(ckpt, "", 0);
  EXPECT_EQ(again->evaluate(2).returns, a.returns);

  // Another command range and fluid: other numbers, no retraining.
  const auto changed = loadTrainerForEvaluation(ckpt, "", 0, nullptr, 0,
                                                {"env_options.cmd_speed_min=0.15", "env_options.viscosity=0.2"});
  const EvalResult b = changed->evaluate(2);
  EXPECT_EQ(b.task.task, "velocity");
  EXPECT_NE(b.returns, a.returns);

  // Not the agent, and not a task of another observation size.
  EXPECT_THROW(loadTrainerForEvaluation(ckpt, "", 0, nullptr, 0, {"agent.gamma=0.5"}), InvalidArgument);
  EXPECT_THROW(loadTrainerForEvaluation(ckpt, "", 0, nullptr, 0, {"env_options.task=forward"}), InvalidArgument);
  EXPECT_THROW(loadTrainerForEvaluation(ckpt, "", 0, nullptr, 0, {"env_options.cmd_speed_max=-1"}), Error);
  fs::remove_all(out);
}
