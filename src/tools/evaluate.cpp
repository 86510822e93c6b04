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

using snake_rl::tools::parseCount;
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
    for (int i = 1; i < argc; ++i)
    {
      const std::string a = argv[i];
      auto value = [&]() -> std::string
      {
        if (i + 1 >= argc)
          throw snake_rl::InvalidArgument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--help" || a == "-h")
      {
        std::cout << kUsage;
        return 0;
      }
      else if (a == "--checkpoint")
        checkpoint = value();
      else if (a == "--episodes")
        episodes = parseCount(a, value());
      else if (a == "--seed")
        seed = parseCount(a, value());
      else if (a == "--env")
        env = value();
      else if (a == "--stochastic")
        stochastic = true;
      else if (a == "--per-episode")
        per_episode = true;
      else if (a == "--threads")
      {
        threads = parseCount(a, value());
        if (threads == 0 || threads > 256)
          throw snake_rl::InvalidArgument("--threads must lie in [1, 256]");
      }
      else
        throw snake_rl::InvalidArgument("unknown argument '" + a + "'");
    }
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
