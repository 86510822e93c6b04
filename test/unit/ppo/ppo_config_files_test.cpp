// The shipped PPO configs parse with exactly PpoConfig's keys, validate, and build an agent on their env.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "snake_rl/rl/ppo_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::rl::test
{
namespace
{
struct Loaded
{
  train::RunConfig run;
  PpoConfig agent;
};

Loaded load(const std::string& name)
{
  const std::string path = std::string(SNAKE_RL_SOURCE_DIR) + "/config/" + name;
  std::ifstream file(path);
  EXPECT_TRUE(file.good()) << path;
  std::stringstream text;
  text << file.rdbuf();
  Loaded l{train::parseRunConfig(train::parseYaml(text.str(), path), path), PpoConfig()};
  train::readFields(l.run.agent, l.agent, "agent");
  return l;
}

/// Checks that every key visit() names is present in a YAML map.
struct KeyCheck
{
  const YAML::Node& node;
  const std::string& name;
  template <typename T>
  void operator()(const char* key, T& /*field*/, const char* /*doc*/)
  {
    EXPECT_TRUE(node[key]) << name << " lacks agent." << key;
  }
};

/// Every PpoConfig key present in the file: the YAML mirrors the struct key for key.
void expectEveryKeyPresent(const train::RunConfig& run, const std::string& name)
{
  KeyCheck check{run.agent, name};
  PpoConfig c;
  c.visit(check);
}
}  // namespace

TEST(PpoConfigFiles, ShippedConfigsParseValidateAndBuild)
{
  for (const char* name :
       {"ppo_swimmer.yaml", "ppo_pendulum.yaml", "thesis/ppo_swimmer.yaml", "thesis/ppo_fixed_swimmer.yaml",
        "thesis/ppo_uniform_swimmer.yaml", "thesis/ppo_normal_swimmer.yaml"})
  {
    SCOPED_TRACE(name);
    const Loaded l = load(name);
    EXPECT_EQ(l.run.algorithm, "ppo");
    EXPECT_NO_THROW(l.agent.validate());
    expectEveryKeyPresent(l.run, name);
    env::EnvPtr env = train::makeEnv(l.run, 0);
    EXPECT_NO_THROW(PpoAgent(l.agent, env->observationSpace(), env->actionSpace(), 0));
  }
}

TEST(PpoConfigFiles, ThesisConfigsHoldTheThesisHyperparameters)
{
  for (const char* mode : {"learned", "fixed", "uniform", "normal"})
  {
    const std::string name =
        std::string("thesis/ppo_") + (std::string(mode) == "learned" ? "" : std::string(mode) + "_") + "swimmer.yaml";
    SCOPED_TRACE(name);
    const PpoConfig c = load(name).agent;
    EXPECT_EQ(c.actor_hidden_sizes, (std::vector<int>{100, 100}));
    EXPECT_EQ(c.critic_hidden_sizes, (std::vector<int>{100, 100}));
    EXPECT_EQ(c.rollout_episodes, 5);
    EXPECT_GE(c.n_steps, 5000);
    EXPECT_DOUBLE_EQ(c.lr_actor, 0.00025);
    EXPECT_DOUBLE_EQ(c.lr_critic, 0.0025);
    EXPECT_DOUBLE_EQ(c.gamma, 1.0);
    EXPECT_DOUBLE_EQ(c.gae_lambda, 0.98);
    EXPECT_DOUBLE_EQ(c.clip_range, 0.2);
    EXPECT_EQ(c.std_mode, mode);
    EXPECT_DOUBLE_EQ(c.uniform_std_low, 0.5);
    EXPECT_DOUBLE_EQ(c.uniform_std_high, 1.5);
  }
}

TEST(PpoConfigFiles, StructDefaultsAreTheSwimmerConfig)
{
  // config/ppo_swimmer.yaml is the CLI default; the struct's defaults say the same, so a partial YAML
  // means "our swimmer settings, except ...".
  const Loaded l = load("ppo_swimmer.yaml");
  YAML::Emitter from_file, from_struct;
  train::writeFields(from_file, l.agent);
  train::writeFields(from_struct, PpoConfig());
  EXPECT_EQ(std::string(from_file.c_str()), std::string(from_struct.c_str()));
}

}  // namespace snake_rl::rl::test
