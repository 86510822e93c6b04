// `evaluate`: runs a checkpoint's policy for N episodes and prints `mean_return: X` and `std_return: Y`, and
// the task's measures (velocity: tracking RMSEs; goal: success rate, time to goal).
//
//   evaluate --checkpoint F --episodes N [--seed S] [--env E] [--set env_options.k=v]... [--stochastic]
//            [--per-episode]
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cli_args.h"
#include "snake_rl/common/error.h"
#include "snake_rl/train/session.h"

namespace
{
const char* const kUsage =
    "usage: evaluate --checkpoint FILE --episodes N [--seed S] [--env ENV] [--set env_options.KEY=VALUE]...\n"
    "                [--stochastic] [--per-episode] [--threads T]\n"
    "Deterministic (mean / greedy) actions unless --stochastic. Episode k uses seed S + k (default S = 0).\n"
    "--set: evaluate under changed env options (another fluid, command range, goal distance), no retraining.\n"
    "--threads: deterministic episodes run T at a time (default: the checkpoint's trainer.threads); the\n"
    "numbers do not depend on it.\n";

}  // namespace

int main(int argc, char** argv)
{
  std::string checkpoint;
  std::string env;
  uint64_t episodes = 0;
  uint64_t seed = 0;
  bool stochastic = false;
  bool per_episode = false;
  uint64_t threads = 0;
  std::vector<std::string> overrides;
  try
  {
    bool threads_given = false;
    const bool run =
        snake_rl::tools::Flags()
            .text("--checkpoint", checkpoint)
            .count("--episodes", episodes)
            .count("--seed", seed)
            .text("--env", env)
            .on("--stochastic", stochastic)
            .on("--per-episode", per_episode)
            .count("--threads", threads, &threads_given)
            .value("--set", [&overrides](const std::string&, const std::string& v) { overrides.push_back(v); })
            .parse(argc, argv);
    if (!run)
    {
      std::cout << kUsage;
      return 0;
    }
    if (threads_given && (threads == 0 || threads > 256))
      throw snake_rl::InvalidArgument("--threads must lie in [1, 256]");
    if (checkpoint.empty())
      throw snake_rl::InvalidArgument("--checkpoint is required");
    if (episodes == 0)
      throw snake_rl::InvalidArgument("--episodes must be a positive integer");
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "evaluate: " << e.what() << "\n" << kUsage;
    return 2;
  }
  try
  {
    snake_rl::train::RunSpec spec;
    auto trainer =
        snake_rl::train::loadTrainerForEvaluation(checkpoint, env, seed, &spec, static_cast<int>(threads), overrides);
    const auto result = trainer->evaluate(static_cast<int>(episodes), !stochastic);
    std::cout << "algorithm: " << spec.algorithm << "\n"
              << "env: " << (env.empty() ? spec.env : env) << "\n"
              << "trained_steps: " << trainer->state().step << "\n";
    if (per_episode)
      for (size_t k = 0; k < result.returns.size(); ++k)
        std::cout << "episode " << k << ": return " << result.returns[k] << " length " << result.lengths[k] << "\n";
    std::cout << "episodes: " << result.returns.size() << "\n"
              << "mean_return: " << result.mean_return << "\n"
              << "std_return: " << result.std_return << "\n";
    const snake_rl::env::TaskMetrics& t = result.task;
    if (!t.task.empty())
      std::cout << "task: " << t.task << "\n";
    if (t.task == "velocity")
      std::cout << "tracking_rmse_speed: " << t.trackingRmseSpeed() << "\n"
                << "tracking_rmse_yaw_rate: " << t.trackingRmseYawRate() << "\n"
                << "settled_rmse_speed: " << t.settledRmseSpeed() << "\n"
                << "settled_rmse_yaw_rate: " << t.settledRmseYawRate() << "\n"
                << "mean_speed: " << t.meanSpeed() << "\n"
                << "mean_yaw_rate: " << t.meanYawRate() << "\n";
    if (t.task == "goal")
      std::cout << "success_rate: " << t.successRate() << "\n"
                << "mean_time_to_goal: " << t.meanTimeToGoal() << "\n"
                << "goals_reached: " << t.goals_reached << "\n"
                << "goals_given: " << t.goals_given << "\n";
    return 0;
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "evaluate: error: " << e.what() << "\n";
    return 1;
  }
  catch (const std::exception& e)
  {
    std::cerr << "evaluate: unexpected error: " << e.what() << "\n";
    return 1;
  }
}
