// `train`: headless training without a ROS master.
//
//   train --algorithm {dqn,ddpg,ppo,wave,steer_wave,random} --env {cartpole,pendulum,swimmer,<urdf>} [--config F]
//   [--set k=v]...
//         (--steps N | --episodes N) --seed S --out DIR [--checkpoint-every N] [--resume CKPT] [--force] [--quiet]
//
// Writes OUT/config.yaml, OUT/episodes.csv, OUT/evaluations.csv, OUT/checkpoints/{step_N,final}.ckpt and
// prints `mean_return: X` and `std_return: Y` of the final deterministic evaluation.
#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>

#include "cli_args.h"
#include "snake_rl/common/error.h"
#include "snake_rl/train/session.h"

namespace
{
volatile std::sig_atomic_t g_interrupted = 0;
void onSignal(int)
{
  g_interrupted = 1;
}

const char* const kUsage =
    "usage: train --algorithm {dqn,ddpg,ppo,wave,steer_wave,random} --env {cartpole,pendulum,swimmer,<path.urdf>}\n"
    "             (--steps N | --episodes N) --seed S --out DIR\n"
    "             [--config FILE] [--set section.key=value]... [--checkpoint-every N]\n"
    "             [--resume CKPT] [--force] [--quiet]\n"
    "Without --config the package's config/<algorithm>_<env>.yaml is used when it exists.\n";

}  // namespace

int main(int argc, char** argv)
{
  snake_rl::train::SessionOptions o;
  bool quiet = false;
  bool have_seed = false;
  try
  {
    const bool run = snake_rl::tools::Flags()
                         .text("--algorithm", o.algorithm)
                         .text("--env", o.env)
                         .text("--config", o.config_path)
                         .value("--set", [&o](const std::string&, const std::string& v) { o.overrides.push_back(v); })
                         .count("--steps", o.total_steps)
                         .count("--episodes", o.total_episodes)
                         .count("--seed", o.seed, &have_seed)
                         .text("--out", o.out)
                         .count("--checkpoint-every", o.checkpoint_every)
                         .text("--resume", o.resume)
                         .on("--force", o.force)
                         .on("--quiet", quiet)
                         .parse(argc, argv);
    if (!run)
    {
      std::cout << kUsage;
      return 0;
    }
    if (o.resume.empty() && (o.algorithm.empty() || o.env.empty()))
      throw snake_rl::InvalidArgument("--algorithm and --env are required");
    if (o.out.empty())
      throw snake_rl::InvalidArgument("--out is required");
    if (o.resume.empty() && !have_seed)
      throw snake_rl::InvalidArgument("--seed is required");
    if (o.resume.empty() && !o.total_steps && !o.total_episodes)
      throw snake_rl::InvalidArgument("one of --steps or --episodes is required");
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "train: " << e.what() << "\n" << kUsage;
    return 2;
  }

  try
  {
    snake_rl::train::Session session(o);
    auto& trainer = session.trainer();
    std::cerr << "train: " << session.spec().algorithm << " on " << session.spec().env << ", seed "
              << session.spec().seed << ", run directory " << session.directory().path() << "\n";
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    // A signal also ends an evaluation in progress (one of many episodes would otherwise hold it).
    trainer.should_stop = [] { return g_interrupted != 0; };
    snake_rl::train::ProgressLine progress(trainer.config().progress_interval, !quiet);
    progress.update(trainer);
    while (!trainer.done() && !g_interrupted)
    {
      trainer.step();
      progress.update(trainer);
    }
    progress.finish(trainer);
    const auto interrupted = [&session, &trainer]
    {
      const std::string path = session.saveCheckpoint("interrupted");
      std::cerr << "train: interrupted at step " << trainer.state().step << "; resume with --resume " << path << "\n";
      return 130;
    };
    if (g_interrupted)
      return interrupted();
    const auto result = session.finish();
    if (result.interrupted)
      return interrupted();
    std::cout << "steps: " << trainer.state().step << "\n"
              << "episodes: " << trainer.state().episode << "\n"
              << "mean_return: " << result.mean_return << "\n"
              << "std_return: " << result.std_return << "\n"
              << "run_dir: " << session.directory().path() << "\n"
              << "checkpoint: " << session.directory().checkpointPath("final") << "\n";
    if (trainer.config().keep_best && trainer.state().best_eval_step > 0)
      std::cout << "best_eval_return: " << trainer.state().best_eval_return << "\n"
                << "best_eval_step: " << trainer.state().best_eval_step << "\n"
                << "best_checkpoint: " << session.directory().checkpointPath("best") << "\n";
    return 0;
  }
  catch (const snake_rl::Error& e)
  {
    std::cerr << "train: error: " << e.what() << "\n";
    return 1;
  }
  catch (const std::exception& e)
  {
    std::cerr << "train: unexpected error: " << e.what() << "\n";
    return 1;
  }
}
