// `evaluate`: runs a checkpoint's policy for N episodes and prints `mean_return: X` and `std_return: Y`.
//
//   evaluate --checkpoint F --episodes N [--seed S] [--env E] [--stochastic] [--per-episode]
#include <iostream>
#include <string>

#include "cli_args.h"
#include "snake_rl/common/error.h"
#include "snake_rl/train/session.h"

namespace
{
const char* const kUsage =
    "usage: evaluate --checkpoint FILE --episodes N [--seed S] [--env ENV] [--stochastic] [--per-episode]\n"
    "                [--threads T]\n"
    "Deterministic (mean / greedy) actions unless --stochastic. Episode k uses seed S + k (default S = 0).\n"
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
  try
  {
    bool threads_given = false;
    const bool run = snake_rl::tools::Flags()
                         .text("--checkpoint", checkpoint)
                         .count("--episodes", episodes)
                         .count("--seed", seed)
                         .text("--env", env)
                         .on("--stochastic", stochastic)
                         .on("--per-episode", per_episode)
                         .count("--threads", threads, &threads_given)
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
    auto trainer = snake_rl::train::loadTrainerForEvaluation(checkpoint, env, seed, &spec, static_cast<int>(threads));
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
    return 0;
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "evaluate: error: " << e.what() << "\n";
    return 1;
  }
}
