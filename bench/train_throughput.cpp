// train_throughput: env steps/s of PPO training on the swimmer (a train::Session and its trainer's run(),
// exactly what `train --algorithm ppo --env swimmer` does, minus evaluations) against env steps/s of the
// same swimmer env stepped alone with random actions, the same number of steps, in the same run.
// Measurements alternate physics, training, physics (and more pairs with --reps); the ratio is the training
// rate over the mean of the physics runs (target >= 0.5: training costs at most as much as the physics).
// Evaluations are excluded: trainer.eval_every=0 leaves only the final one, which Session::finish() would
// run and this program never calls. Building the session (config, envs, agent, run directory) is not timed.
//
// usage: train_throughput [--steps N] [--reps R] [--seed S] [--config YAML] [--set section.key=value]...
//   N env steps per measurement (default 204800: 100 PPO rollouts of 2048 steps, ~10-20 s per side on the
//   project's machine); R training runs (default 1), each followed by a physics run.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <numeric>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/session.h"

namespace train = snake_rl::train;

namespace
{
constexpr int kActionTable = 1000;  // random actions drawn once, cycled, so the loop pays for no draws

struct Rate
{
  double wall = 0.0;  // env steps per wall-clock second
  double cpu = 0.0;   // env steps per second of process CPU time
};

class Stopwatch
{
public:
  Stopwatch() : wall0_(std::chrono::steady_clock::now()), cpu0_(cpuSeconds()) {}
  Rate rate(uint64_t steps) const
  {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
    const double cpu = cpuSeconds() - cpu0_;
    return {static_cast<double>(steps) / wall, static_cast<double>(steps) / cpu};
  }

private:
  static double cpuSeconds()
  {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  std::chrono::steady_clock::time_point wall0_;
  double cpu0_;
};

double mean(const std::vector<double>& v)
{
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

int usage(const char* why)
{
  std::fprintf(stderr,
               "train_throughput: %s\nusage: train_throughput [--steps N] [--reps R] [--seed S] [--config YAML] "
               "[--set section.key=value]...\n",
               why);
  return 2;
}
}  // namespace

int main(int argc, char** argv)
{
  long long steps_arg = 204800;
  int reps = 1;
  uint64_t seed = 1;
  std::string config_path;
  std::vector<std::string> overrides;
  for (int i = 1; i < argc; ++i)
  {
    const std::string flag = argv[i];
    if (i + 1 >= argc)
      return usage(("missing value after " + flag).c_str());
    const std::string value = argv[++i];
    if (flag == "--steps")
      steps_arg = std::atoll(value.c_str());
    else if (flag == "--reps")
      reps = std::atoi(value.c_str());
    else if (flag == "--seed")
      seed = std::strtoull(value.c_str(), nullptr, 10);
    else if (flag == "--config")
      config_path = value;
    else if (flag == "--set")
      overrides.push_back(value);
    else
      return usage(("unknown option " + flag).c_str());
  }
  if (steps_arg <= 0 || reps <= 0)
    return usage("--steps and --reps must be positive");
  const auto steps = static_cast<uint64_t>(steps_arg);

  const std::filesystem::path out_root =
      std::filesystem::temp_directory_path() / ("snake_rl_train_throughput." + std::to_string(::getpid()));
  int status = 0;
  try
  {
    std::filesystem::remove_all(out_root);
    std::filesystem::create_directories(out_root);

    train::SessionOptions options;
    options.algorithm = "ppo";
    options.env = "swimmer";
    options.config_path = config_path;
    options.total_steps = steps;
    options.seed = seed;
    options.force = true;
    options.overrides = {"trainer.eval_every=0"};  // no periodic evaluation; the final one is finish()'s
    options.overrides.insert(options.overrides.end(), overrides.begin(), overrides.end());
    auto make_session = [&](const std::string& name)
    {
      train::SessionOptions o = options;
      o.out = (out_root / name).string();
      return train::Session(o);
    };

    // The physics side uses the env the session builds, from the same resolved config.
    train::Session probe = make_session("probe");
    const train::RunConfig& config = probe.config();
    snake_rl::env::EnvPtr env = train::makeEnv(config, seed);
    const snake_rl::env::Space& space = env->actionSpace();
    snake_rl::Rng rng(seed);
    std::vector<Eigen::VectorXd> actions(kActionTable, Eigen::VectorXd(space.dim()));
    for (Eigen::VectorXd& a : actions)
      for (Eigen::Index i = 0; i < a.size(); ++i)
        a[i] = snake_rl::uniform(rng, space.low[i], space.high[i]);

    const std::string source =
        config_path.empty() ? train::defaultConfigPath("ppo", "swimmer") + " (the default)" : config_path;
    std::printf("PPO on %s, config %s, seed %llu\n", config.env.c_str(), source.c_str(),
                static_cast<unsigned long long>(seed));
    if (const YAML::Node n_steps = config.agent["n_steps"])
    {
      const auto rollout = n_steps.as<uint64_t>();
      std::printf("rollout n_steps %llu: %llu updates per measurement%s\n", static_cast<unsigned long long>(rollout),
                  static_cast<unsigned long long>(steps / rollout),
                  steps % rollout ? " (the tail after the last update runs without one: steps is not a multiple)" : "");
    }
    std::printf(
        "%llu env steps per measurement; physics: the same env with random actions in the box, resets "
        "when an episode ends; training: trainer.eval_every=0, no final evaluation\n",
        static_cast<unsigned long long>(steps));

    auto run_physics = [&]
    {
      double sink = 0.0;
      const Stopwatch watch;
      env->reset(seed);
      for (uint64_t k = 0; k < steps; ++k)
      {
        const snake_rl::env::StepResult r = env->step(actions[k % kActionTable]);
        sink += r.reward;
        if (r.terminated || r.truncated)
          env->reset();
      }
      const Rate rate = watch.rate(steps);
      std::printf("physics: %.0f env steps/s (cpu %.0f)  (checksum %.6g)\n", rate.wall, rate.cpu, sink);
      std::fflush(stdout);
      return rate;
    };
    auto run_training = [&](int r)
    {
      train::Session session = make_session("train_" + std::to_string(r));
      train::Trainer& trainer = session.trainer();
      const Stopwatch watch;
      trainer.run();
      const uint64_t done = trainer.state().step;
      const Rate rate = watch.rate(done);
      std::printf("train:   %.0f env steps/s (cpu %.0f), %llu steps, %llu episodes, mean recent return %.1f\n",
                  rate.wall, rate.cpu, static_cast<unsigned long long>(done),
                  static_cast<unsigned long long>(trainer.state().episode), trainer.meanRecentReturn());
      std::fflush(stdout);
      if (done != steps)
        throw snake_rl::InvalidArgument("training stopped after " + std::to_string(done) + " of " +
                                        std::to_string(steps) + " steps");
      return rate;
    };

    std::vector<double> physics_wall, physics_cpu, train_wall, train_cpu;
    auto add_physics = [&]
    {
      const Rate r = run_physics();
      physics_wall.push_back(r.wall);
      physics_cpu.push_back(r.cpu);
    };
    add_physics();
    for (int r = 0; r < reps; ++r)
    {
      const Rate t = run_training(r);
      train_wall.push_back(t.wall);
      train_cpu.push_back(t.cpu);
      add_physics();
    }

    const double physics = mean(physics_wall);
    const double trained = mean(train_wall);
    std::printf("physics_steps_per_s: %.0f (mean of %zu runs)\n", physics, physics_wall.size());
    std::printf("train_steps_per_s: %.0f (mean of %zu runs)\n", trained, train_wall.size());
    std::printf("ratio_cpu_time: %.3f (the same on process CPU time)\n", mean(train_cpu) / mean(physics_cpu));
    std::printf("ratio: %.3f (target >= 0.5)\n", trained / physics);
  }
  catch (const snake_rl::Error& e)
  {
    std::fprintf(stderr, "train_throughput: %s\n", e.what());
    status = 1;
  }
  catch (const std::filesystem::filesystem_error& e)
  {
    std::fprintf(stderr, "train_throughput: %s\n", e.what());
    status = 1;
  }
  std::error_code ignored;
  std::filesystem::remove_all(out_root, ignored);
  return status;
}
