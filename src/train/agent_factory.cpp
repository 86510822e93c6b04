// Builds agents by algorithm name from the `agent:` section of a run config, and reports the effective
// section (every key, defaults filled in) for OUT/config.yaml.
#include <yaml-cpp/yaml.h>

#include "snake_rl/rl/random_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::train
{
rl::AgentPtr makeAgent(const RunConfig& config, const env::Space& observation_space, const env::Space& action_space,
                       uint64_t seed, std::string* effective_yaml)
{
  if (config.algorithm == "random")
  {
    if (config.agent && !config.agent.IsNull() && config.agent.size() > 0)
      throw ConfigError("agent: the random agent has no parameters");
    if (effective_yaml)
      *effective_yaml = "{}";
    return std::make_unique<rl::RandomAgent>(action_space, seed);
  }
  throw ConfigError("algorithm: unknown '" + config.algorithm + "'");
}

}  // namespace snake_rl::train
