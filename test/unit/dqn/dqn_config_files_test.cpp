// The shipped DQN configs parse as the CLI parses them (run config, then the agent section into DqnConfig
// with unknown keys rejected), validate, build an agent on their env, and the thesis files hold the thesis's
// numbers. Also: the YAML binding names the key of a bad or unknown agent entry.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/rl/dqn_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

using namespace snake_rl;

namespace
{
struct Loaded
{
  train::RunConfig run;
  rl::DqnConfig agent;
};

Loaded load(const std::string& rel)
{
  const std::string path = std::string(SNAKE_RL_SOURCE_DIR) + "/" + rel;
  Loaded l;
  l.run = train::parseRunConfig(train::parseYaml(readFile(path), path), path);
  train::readFields(l.run.agent, l.agent, "agent");
  l.agent.validate();
  return l;
}

std::string configErrorOf(const std::string& yaml)
{
  try
  {
    rl::DqnConfig c;
    train::readFields(train::parseYaml(yaml, "test"), c, "agent");
    c.validate();
  }
  catch (const ConfigError& e)
  {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DqnConfigFiles, AllParseValidateAndBuildAnAgent)
{
  for (const char* rel : {"config/dqn_cartpole.yaml", "config/dqn_pendulum.yaml", "config/thesis/dqn_cartpole.yaml",
                          "config/thesis/dqn_plain_cartpole.yaml", "config/thesis/dqn_pendulum.yaml"})
  {
    SCOPED_TRACE(rel);
    const Loaded l = load(rel);
    EXPECT_EQ(l.run.algorithm, "dqn");
    env::EnvPtr env = train::makeEnv(l.run, 1);
    ASSERT_TRUE(env->actionSpace().isDiscrete());
    rl::DqnAgent agent(l.agent, env->observationSpace(), env->actionSpace(), 1);
    EXPECT_EQ(agent.predict(env->reset(1), false).size(), 1);
  }
}

TEST(DqnConfigFiles, ThesisFilesHoldTheThesisValues)
{
  for (const char* rel :
       {"config/thesis/dqn_cartpole.yaml", "config/thesis/dqn_plain_cartpole.yaml", "config/thesis/dqn_pendulum.yaml"})
  {
    SCOPED_TRACE(rel);
    const rl::DqnConfig c = load(rel).agent;
    EXPECT_EQ(c.hidden_sizes, (std::vector<int>{20, 20}));
    EXPECT_EQ(c.batch_size, 20);
    EXPECT_EQ(c.target_update_interval, 50u);
    EXPECT_DOUBLE_EQ(c.tau, 1.0);
    EXPECT_DOUBLE_EQ(c.learning_rate, 0.00025);
    EXPECT_DOUBLE_EQ(c.gamma, 0.9);
    EXPECT_DOUBLE_EQ(c.epsilon_start, 0.1);
    EXPECT_DOUBLE_EQ(c.epsilon_end, 0.1);
  }
  const rl::DqnConfig with = load("config/thesis/dqn_cartpole.yaml").agent;
  EXPECT_TRUE(with.double_dqn && with.dueling && with.prioritized);
  const rl::DqnConfig plain = load("config/thesis/dqn_plain_cartpole.yaml").agent;
  EXPECT_FALSE(plain.double_dqn || plain.dueling || plain.prioritized);
  EXPECT_EQ(load("config/thesis/dqn_pendulum.yaml").run.env, "pendulum");
}

TEST(DqnConfigFiles, WritingAndReadingTheStructRoundTrips)
{
  rl::DqnConfig c;
  c.hidden_sizes = {7, 3};
  c.learning_rate = 0.000123456789;
  c.loss = "mse";
  c.prioritized = false;
  c.target_update_interval = 77;
  YAML::Emitter out;
  train::writeFields(out, c);
  rl::DqnConfig back;
  train::readFields(train::parseYaml(out.c_str(), "emitted"), back, "agent");
  EXPECT_EQ(back.hidden_sizes, c.hidden_sizes);
  EXPECT_EQ(back.learning_rate, c.learning_rate);
  EXPECT_EQ(back.loss, c.loss);
  EXPECT_EQ(back.prioritized, c.prioritized);
  EXPECT_EQ(back.target_update_interval, c.target_update_interval);
}

TEST(DqnConfigFiles, BadYamlEntriesNameTheKey)
{
  EXPECT_EQ(configErrorOf("batch_size: 0").rfind("agent.batch_size:", 0), 0u);
  EXPECT_EQ(configErrorOf("batch_size: many").rfind("agent.batch_size:", 0), 0u);
  EXPECT_EQ(configErrorOf("buffer_size: -5").rfind("agent.buffer_size:", 0), 0u);
  EXPECT_EQ(configErrorOf("hidden_sizes: 64").rfind("agent.hidden_sizes:", 0), 0u);
  EXPECT_EQ(configErrorOf("gama: 0.9").rfind("agent.gama: unknown key", 0), 0u);
  EXPECT_EQ(configErrorOf("loss: hinge").rfind("agent.loss:", 0), 0u);
  EXPECT_EQ(configErrorOf("double_dqn: maybe").rfind("agent.double_dqn:", 0), 0u);
  EXPECT_EQ(configErrorOf("gamma: 0.95\nbatch_size: 32"), "");
}
