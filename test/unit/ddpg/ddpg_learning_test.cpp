// DDPG learns Pendulum with our tuned defaults (config/ddpg_pendulum.yaml) through the real trainer: the mean
// deterministic evaluation return reaches -400 within 100 episodes (the target is -200).
//
// Tuning and seed sweeps without recompiling:
//   SNAKE_RL_DDPG_SEEDS="1 2 3 4 5"            seeds to run (default "1 2 3")
//   SNAKE_RL_DDPG_FULL=1                        run all 100 episodes (default: stop at the first eval >= -200)
//   SNAKE_RL_DDPG_SET="agent.batch_size=64;agent.noise=param"   overrides, as the CLI's --set
//   SNAKE_RL_DDPG_CONFIG=config/thesis/ddpg_pendulum.yaml      another run config
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "snake_rl/common/file_io.h"
#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;

namespace
{
std::string envOr(const char* name, const std::string& fallback)
{
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

struct Outcome
{
  double final_return = 0.0;
  double best_return = -1e300;
  long first_400 = -1;  // episode count at the first evaluation >= -400, -1 if never
  long first_200 = -1;
  double seconds = 0.0;
};

Outcome trainSeed(const train::RunConfig& run, const rl::DdpgConfig& agent_config, uint64_t seed, bool full)
{
  env::EnvPtr env = train::makeEnv(run, seed);
  env::EnvPtr eval_env = train::makeEnv(run, seed + 1000);
  const env::Space eval_space = eval_env->actionSpace();
  auto agent = std::make_unique<rl::DdpgAgent>(agent_config, env->observationSpace(), env->actionSpace(), seed);
  train::Trainer trainer(std::move(env), std::move(eval_env), std::move(agent), run.trainer, seed, 10000 + seed);
  Outcome out;
  trainer.on_evaluation = [&](const train::EvalResult& r)
  {
    const long episodes = static_cast<long>(trainer.state().episode);
    out.final_return = r.mean_return;
    out.best_return = std::max(out.best_return, r.mean_return);
    if (out.first_400 < 0 && r.mean_return >= -400.0)
      out.first_400 = episodes;
    if (out.first_200 < 0 && r.mean_return >= -200.0)
      out.first_200 = episodes;
    // How much of the box the greedy policy uses (a saturated actor is DDPG's typical failure) and the losses.
    auto& ddpg = dynamic_cast<rl::DdpgAgent&>(trainer.agent());
    const Eigen::MatrixXd probes = Eigen::MatrixXd::Random(ddpg.actor().inputDim(), 64);
    int saturated = 0;
    for (Eigen::Index j = 0; j < probes.cols(); ++j)
    {
      const Eigen::VectorXd a = ddpg.predict(probes.col(j), false);
      const Eigen::VectorXd u = (a - eval_space.low).cwiseQuotient(eval_space.high - eval_space.low);
      saturated += (u.array() < 0.005 || u.array() > 0.995).any() ? 1 : 0;
    }
    const rl::Metrics m = ddpg.metrics();
    std::printf("  seed %lu step %6lu episode %4ld  eval %8.1f +- %6.1f  saturated %2d/64  q %8.2f  q_loss %8.4f\n",
                static_cast<unsigned long>(seed), static_cast<unsigned long>(r.step), episodes, r.mean_return,
                r.std_return, saturated, m.count("losses/q_values") ? m.at("losses/q_values") : 0.0,
                m.count("losses/q_loss") ? m.at("losses/q_loss") : 0.0);
    std::fflush(stdout);
  };
  const auto t0 = std::chrono::steady_clock::now();
  // Without `full` the run ends once the target of -200 is reached: that is all this test needs to know.
  trainer.run([&] { return !full && out.first_200 >= 0; });
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}
}  // namespace

TEST(DdpgLearning, PendulumReachesMinus400Within100Episodes)
{
  const std::string path =
      envOr("SNAKE_RL_DDPG_CONFIG", std::string(SNAKE_RL_SOURCE_DIR) + "/config/ddpg_pendulum.yaml");
  YAML::Node root = train::parseYaml(readFile(path), path);
  std::stringstream overrides(envOr("SNAKE_RL_DDPG_SET", ""));
  for (std::string set; std::getline(overrides, set, ';');)
    if (!set.empty())
      train::applyOverride(root, set);
  const train::RunConfig run = train::parseRunConfig(root, path);
  ASSERT_EQ(run.algorithm, "ddpg");
  const bool tuned_pendulum = std::getenv("SNAKE_RL_DDPG_CONFIG") == nullptr;
  if (tuned_pendulum)
  {
    ASSERT_EQ(run.env, "pendulum");
    ASSERT_LE(run.trainer.total_steps, 20000u) << "the target is within 100 episodes";
  }
  rl::DdpgConfig agent_config;
  train::readFields(run.agent, agent_config, "agent");

  const bool full = envOr("SNAKE_RL_DDPG_FULL", tuned_pendulum ? "0" : "1") != "0";
  std::stringstream seeds(envOr("SNAKE_RL_DDPG_SEEDS", "1 2 3"));
  for (uint64_t seed; seeds >> seed;)
  {
    const Outcome o = trainSeed(run, agent_config, seed, full);
    std::printf(
        "seed %lu: final %.1f, best %.1f, first >= -400 at episode %ld, first >= -200 at episode %ld (%.1f s)\n",
        static_cast<unsigned long>(seed), o.final_return, o.best_return, o.first_400, o.first_200, o.seconds);
    if (tuned_pendulum)
    {
      EXPECT_GE(o.best_return, -400.0) << "seed " << seed;
    }
  }
}
