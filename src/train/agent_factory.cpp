// Builds agents by algorithm name from the `agent:` section of a run config, and reports the effective
// section (every key, defaults filled in) for OUT/config.yaml.
#include <yaml-cpp/yaml.h>

#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/rl/dqn_agent.h"
#include "snake_rl/rl/ppo_agent.h"
#include "snake_rl/rl/random_agent.h"
#include "snake_rl/rl/steer_wave_agent.h"
#include "snake_rl/rl/wave_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::train
{
namespace
{
/// Reads the agent section into `Cfg` (unknown keys and wrong types are errors naming `agent.<key>`), validates
/// it, and writes back the effective section with every key.
template <typename Cfg>
Cfg readAgentConfig(const RunConfig& config, std::string* effective_yaml)
{
  Cfg cfg;
  readFields(config.agent, cfg, "agent");
  cfg.validate();
  if (effective_yaml)
  {
    YAML::Emitter out;
    writeFields(out, cfg);
    *effective_yaml = out.c_str();
  }
  return cfg;
}
}  // namespace

rl::AgentPtr makeAgent(const RunConfig& config, const env::Space& observation_space, const env::Space& action_space,
                       uint64_t seed, std::string* effective_yaml)
{
  // Only PPO keeps its critic's input apart from its actor's; any other agent would act on the privileged tail.
  if (observation_space.privileged > 0 && config.algorithm != "ppo")
    throw ConfigError("env_options.privileged_fluid: only ppo's critic can use a privileged observation (" +
                      config.algorithm + " would act on it)");
  if (config.algorithm == "dqn")
  {
    const auto cfg = readAgentConfig<rl::DqnConfig>(config, effective_yaml);
    return std::make_unique<rl::DqnAgent>(cfg, observation_space, action_space, seed);
  }
  if (config.algorithm == "ddpg")
  {
    const auto cfg = readAgentConfig<rl::DdpgConfig>(config, effective_yaml);
    return std::make_unique<rl::DdpgAgent>(cfg, observation_space, action_space, seed);
  }
  if (config.algorithm == "ppo")
  {
    const auto cfg = readAgentConfig<rl::PpoConfig>(config, effective_yaml);
    return std::make_unique<rl::PpoAgent>(cfg, observation_space, action_space, seed);
  }
  if (config.algorithm == "random")
  {
    if (config.agent && !config.agent.IsNull() && config.agent.size() > 0)
      throw ConfigError("agent: the random agent has no parameters");
    if (effective_yaml)
      *effective_yaml = "{}";
    return std::make_unique<rl::RandomAgent>(action_space, seed);
  }
  if (config.algorithm == "wave")
  {
    rl::WaveConfig cfg = readAgentConfig<rl::WaveConfig>(config, effective_yaml);
    return std::make_unique<rl::WaveAgent>(cfg, action_space, seed);
  }
  if (config.algorithm == "steer_wave")
  {
    rl::SteerWaveConfig cfg = readAgentConfig<rl::SteerWaveConfig>(config, effective_yaml);
    return std::make_unique<rl::SteerWaveAgent>(cfg, config.env_options.swimmer.task, observation_space, action_space,
                                                seed);
  }
  throw ConfigError("algorithm: unknown '" + config.algorithm + "'");
}

}  // namespace snake_rl::train
