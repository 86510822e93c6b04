// The shipped DDPG run configs: each parses as a run config, its `agent` section lists every DdpgConfig key
// (nothing silently defaulted) and validates; the thesis files carry the thesis's table; the tuned Pendulum
// file equals DdpgConfig's defaults.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

using namespace snake_rl;

namespace
{
struct KeyLister
{
  std::set<std::string> keys;
  template <typename T>
  void operator()(const char* key, T& /*field*/, const char* doc)
  {
    EXPECT_TRUE(doc != nullptr && *doc != '\0') << key << " has no doc string";
    EXPECT_TRUE(keys.insert(key).second) << key << " is listed twice";
  }
};

struct Loaded
{
  train::RunConfig run;
  rl::DdpgConfig agent;
};

Loaded load(const std::string& relative)
{
  const std::string path = std::string(SNAKE_RL_SOURCE_DIR) + "/" + relative;
  Loaded out;
  out.run = train::parseRunConfig(train::parseYaml(readFile(path), path), path);
  train::readFields(out.run.agent, out.agent, "agent");
  return out;
}

std::string yamlOf(const rl::DdpgConfig& c)
{
  YAML::Emitter e;
  train::writeFields(e, c);
  return e.c_str();
}

const std::vector<std::string> kFiles{"config/ddpg_pendulum.yaml", "config/ddpg_swimmer.yaml",
                                      "config/thesis/ddpg_pendulum.yaml", "config/thesis/ddpg_swimmer.yaml",
                                      "config/thesis/ddpg_param_noise_pendulum.yaml"};
}  // namespace

TEST(DdpgConfigFiles, EveryFileParsesListsEveryKeyAndValidates)
{
  KeyLister all;
  rl::DdpgConfig().visit(all);
  for (const std::string& file : kFiles)
  {
    SCOPED_TRACE(file);
    const Loaded l = load(file);
    EXPECT_EQ(l.run.algorithm, "ddpg");
    EXPECT_NO_THROW(l.agent.validate());
    std::set<std::string> present;
    for (const auto& kv : l.run.agent)
      present.insert(kv.first.as<std::string>());
    EXPECT_EQ(present, all.keys);
  }
}

TEST(DdpgConfigFiles, ThesisFilesCarryTheThesisTable)
{
  for (const std::string file : {"config/thesis/ddpg_pendulum.yaml", "config/thesis/ddpg_swimmer.yaml",
                                 "config/thesis/ddpg_param_noise_pendulum.yaml"})
  {
    SCOPED_TRACE(file);
    const rl::DdpgConfig c = load(file).agent;
    EXPECT_EQ(c.actor_hidden, (std::vector<int>{200, 200}));
    EXPECT_EQ(c.critic_hidden, (std::vector<int>{200, 200}));
    EXPECT_EQ(c.batch_size, 32);
    EXPECT_EQ(c.actor_lr, 1e-4);
    EXPECT_EQ(c.critic_lr, 1e-3);
    EXPECT_EQ(c.buffer_size, 1000000u);
    EXPECT_EQ(c.tau, 1e-3);
    EXPECT_EQ(c.ou_theta, 0.15);
    EXPECT_EQ(c.ou_sigma, 0.2);
  }
  EXPECT_EQ(load("config/thesis/ddpg_pendulum.yaml").agent.noise, "ou");
  EXPECT_EQ(load("config/thesis/ddpg_swimmer.yaml").agent.noise, "ou");
  EXPECT_EQ(load("config/thesis/ddpg_param_noise_pendulum.yaml").agent.noise, "param");
  EXPECT_EQ(load("config/thesis/ddpg_pendulum.yaml").run.env, "pendulum");
  EXPECT_EQ(load("config/thesis/ddpg_swimmer.yaml").run.env, "swimmer");
}

TEST(DdpgConfigFiles, TunedPendulumFileEqualsTheDefaults)
{
  EXPECT_EQ(yamlOf(load("config/ddpg_pendulum.yaml").agent), yamlOf(rl::DdpgConfig()));
  EXPECT_EQ(train::defaultConfigPath("ddpg", "pendulum"), train::packageDir() + "/config/ddpg_pendulum.yaml");
}

TEST(DdpgConfigFiles, UnknownKeysAndWrongTypesNameTheKey)
{
  rl::DdpgConfig c;
  try
  {
    train::readFields(YAML::Load("{tau: 0.01, taus: 3}"), c, "agent");
    ADD_FAILURE() << "no error";
  }
  catch (const ConfigError& e)
  {
    EXPECT_EQ(std::string(e.what()).rfind("agent.taus: unknown key", 0), 0u) << e.what();
  }
  try
  {
    train::readFields(YAML::Load("{batch_size: many}"), c, "agent");
    ADD_FAILURE() << "no error";
  }
  catch (const ConfigError& e)
  {
    EXPECT_EQ(std::string(e.what()).rfind("agent.batch_size: expected an integer", 0), 0u) << e.what();
  }
}

TEST(DdpgConfigFiles, ThesisShapedAgentsBuild)
{
  const Loaded l = load("config/thesis/ddpg_param_noise_pendulum.yaml");
  env::Pendulum pendulum;
  rl::DdpgAgent agent(l.agent, pendulum.observationSpace(), pendulum.actionSpace(), 1);
  EXPECT_EQ(agent.critic().layer(1).inDim(), 200 + 1);
  EXPECT_EQ(agent.actor().numParams(), 3 * 200 + 200 + 200 * 200 + 200 + 200 * 1 + 1);
}
