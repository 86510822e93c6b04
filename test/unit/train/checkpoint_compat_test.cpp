// Checkpoints written by an earlier build keep loading. The files in test/unit/train/data/ were written by the
// build before DDPG's agent format 3 (its action diagnostics) and the trainer's best-evaluation record: a DDPG
// Pendulum run (agent format 2, no replay buffer) and a PPO swimmer run, both 600 steps with tiny networks.
// Each must load, continue its run and evaluate as that build evaluated it (`evaluate --episodes 3`).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/train/checkpoint.h"
#include "snake_rl/train/session.h"

using namespace snake_rl;
using namespace snake_rl::train;
namespace fs = std::filesystem;

namespace
{
std::string dataFile(const std::string& name)
{
  return std::string(SNAKE_RL_SOURCE_DIR) + "/test/unit/train/data/" + name;
}

struct Fixture
{
  const char* file;
  const char* algorithm;
  const char* env;
  double mean_return;  // what `evaluate --checkpoint FILE --episodes 3` of the writing build printed
};
}  // namespace

TEST(CheckpointCompatibility, FilesOfTheEarlierFormatLoadEvaluateAndResume)
{
  for (const Fixture& f : {Fixture{"ddpg_pendulum_format3_agent2.ckpt", "ddpg", "pendulum", -1550.82},
                           Fixture{"ppo_swimmer_format3.ckpt", "ppo", "swimmer", 15.3327}})
  {
    SCOPED_TRACE(f.file);
    const RunSpec spec = readCheckpointSpec(dataFile(f.file));
    EXPECT_EQ(spec.algorithm, f.algorithm);
    EXPECT_EQ(spec.env, f.env);
    EXPECT_EQ(spec.seed, 3u);

    const auto trainer = loadTrainerForEvaluation(dataFile(f.file), "", 0);
    EXPECT_EQ(trainer->state().step, 600u);
    // No best-evaluation record in these files: the run has none yet.
    EXPECT_EQ(trainer->state().best_eval_return, -std::numeric_limits<double>::infinity());
    EXPECT_EQ(trainer->state().best_eval_step, 0u);
    if (const auto* ddpg = dynamic_cast<const rl::DdpgAgent*>(&trainer->agent()))
    {
      // Format 2 has no action diagnostics: not reported until the next actor step.
      EXPECT_EQ(ddpg->metrics().count("charts/action_saturation"), 0u);
      EXPECT_EQ(ddpg->metrics().count("losses/q_loss"), 1u);
    }
    // The policy is the one that build evaluated (6 digits, as it printed them).
    const double mean = trainer->evaluate(3, true).mean_return;
    EXPECT_NEAR(mean, f.mean_return, 5e-6 * std::abs(f.mean_return) + 1e-4);

    // And the run resumes from it.
    const std::string out = (fs::path(::testing::TempDir()) / ("snake_rl_compat_" + std::string(f.algorithm))).string();
    fs::remove_all(out);
    SessionOptions o;
    o.resume = dataFile(f.file);
    o.total_steps = 800;
    o.out = out;
    Session s(o);
    s.trainer().run();
    EXPECT_EQ(s.trainer().state().step, 800u);
    EXPECT_TRUE(std::isfinite(s.finish().mean_return));
    fs::remove_all(out);
  }
}
