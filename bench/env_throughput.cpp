// env_throughput: steps/s of Swimmer::step against a bare mj_step loop (frame_skip mj_steps per env step)
// on the same compiled model, the same start state and the same control sequence, in the same run.
// Repetitions alternate the two loops; the medians and their ratio (env / bare, target >= 0.9) are
// printed, the ratio last.
//
// usage: env_throughput [--model URDF] [--steps N] [--reps R]
//   default model: urdf/swimmer3.urdf under $SNAKE_RL_SOURCE_DIR or found by walking up from the executable.
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/env/swimmer.h"

namespace
{
constexpr int kEpisodeSteps = 1000;  // both loops restart from the same state every 1000 steps

std::string defaultModel()
{
  std::vector<std::string> roots;
  if (const char* dir = std::getenv("SNAKE_RL_SOURCE_DIR"))
    roots.emplace_back(dir);
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n > 0)
  {
    exe[n] = '\0';
    std::string dir(exe);
    for (auto slash = dir.find_last_of('/'); slash != std::string::npos && slash > 0; slash = dir.find_last_of('/'))
    {
      dir.resize(slash);
      roots.push_back(dir);
      roots.push_back(dir + "/share/snake_rl");
    }
  }
  for (const std::string& root : roots)
    if (std::ifstream(root + "/urdf/swimmer3.urdf").good())
      return root + "/urdf/swimmer3.urdf";
  return "urdf/swimmer3.urdf";
}

double median(std::vector<double> v)
{
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int usage(const char* why)
{
  std::fprintf(stderr, "env_throughput: %s\nusage: env_throughput [--model URDF] [--steps N] [--reps R]\n", why);
  return 2;
}
}  // namespace

int main(int argc, char** argv)
{
  std::string model_path = defaultModel();
  long steps = 20000;
  int reps = 7;
  for (int i = 1; i < argc; ++i)
  {
    const std::string flag = argv[i];
    if (i + 1 >= argc)
      return usage(("missing value after " + flag).c_str());
    const std::string value = argv[++i];
    if (flag == "--model")
      model_path = value;
    else if (flag == "--steps")
      steps = std::atol(value.c_str());
    else if (flag == "--reps")
      reps = std::atoi(value.c_str());
    else
      return usage(("unknown option " + flag).c_str());
  }
  if (steps <= 0 || reps <= 0)
    return usage("--steps and --reps must be positive");

  try
  {
    snake_rl::env::Swimmer env(model_path);
    const mjModel* m = env.model();
    const int nu = m->nu;
    const int frame_skip = env.params().frame_skip;

    // One episode of the travelling wave, precomputed so neither loop pays for sin().
    std::vector<Eigen::VectorXd> actions(kEpisodeSteps, Eigen::VectorXd(nu));
    for (int k = 0; k < kEpisodeSteps; ++k)
      for (int i = 0; i < nu; ++i)
        actions[k][i] = std::sin(2.0 * M_PI * 0.5 * k * env.controlPeriod() - i * 1.0);

    // The env's start state (reset(0)), which the bare loop copies, so both integrate the same trajectory.
    env.reset(0);
    const std::vector<mjtNum> qpos0(env.data()->qpos, env.data()->qpos + m->nq);
    const std::vector<mjtNum> qvel0(env.data()->qvel, env.data()->qvel + m->nv);
    mjData* d = mj_makeData(m);

    double sink = 0.0;  // keeps the loops' results alive
    auto run_env = [&]
    {
      env.reset(0);
      const auto t0 = std::chrono::steady_clock::now();
      for (long k = 0; k < steps; ++k)
      {
        const int e = static_cast<int>(k % kEpisodeSteps);
        if (e == 0 && k > 0)
          env.reset(0);
        const snake_rl::env::StepResult r = env.step(actions[e]);
        sink += r.reward;
      }
      return steps / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    auto reset_bare = [&]
    {
      mj_resetData(m, d);
      std::copy(qpos0.begin(), qpos0.end(), d->qpos);
      std::copy(qvel0.begin(), qvel0.end(), d->qvel);
      mj_forward(m, d);
    };
    auto run_bare = [&]
    {
      reset_bare();
      const auto t0 = std::chrono::steady_clock::now();
      for (long k = 0; k < steps; ++k)
      {
        const int e = static_cast<int>(k % kEpisodeSteps);
        if (e == 0 && k > 0)
          reset_bare();
        for (int i = 0; i < nu; ++i)
          d->ctrl[i] = actions[e][i];
        for (int s = 0; s < frame_skip; ++s)
          mj_step(m, d);
        sink += d->qpos[0];
      }
      return steps / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };

    std::printf("model %s: nq %d, nu %d, frame_skip %d, %ld env steps per repetition, %d repetitions\n",
                model_path.c_str(), m->nq, nu, frame_skip, steps, reps);
    run_env();  // warm-up: page in the code and data
    run_bare();
    std::vector<double> env_rate, bare_rate;
    for (int r = 0; r < reps; ++r)
    {
      // Alternate the order so a slow phase of the machine does not fall on one loop only.
      if (r % 2 == 0)
      {
        env_rate.push_back(run_env());
        bare_rate.push_back(run_bare());
      }
      else
      {
        bare_rate.push_back(run_bare());
        env_rate.push_back(run_env());
      }
      std::printf("rep %d: env %.0f steps/s, bare %.0f steps/s\n", r, env_rate.back(), bare_rate.back());
    }
    mj_deleteData(d);
    const double env_median = median(env_rate);
    const double bare_median = median(bare_rate);
    std::printf("(checksum %.6g)\n", sink);
    std::printf("env  median: %.0f env steps/s (%.0f mj_step/s)\n", env_median, env_median * frame_skip);
    std::printf("bare median: %.0f env steps/s (%.0f mj_step/s)\n", bare_median, bare_median * frame_skip);
    std::printf("ratio: %.3f\n", env_median / bare_median);
  }
  catch (const snake_rl::Error& e)
  {
    std::fprintf(stderr, "env_throughput: %s\n", e.what());
    return 1;
  }
  return 0;
}
