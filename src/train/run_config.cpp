// Run configuration: parsing, defaults, env construction.
#include "snake_rl/train/run_config.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/discretize_action.h"
#include "snake_rl/env/observation_history.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/env/time_limit.h"
#include "snake_rl/train/config.h"

#ifndef SNAKE_RL_SHARE_DIR
#error "SNAKE_RL_SHARE_DIR must name the package directory (set by CMakeLists.txt)"
#endif

namespace snake_rl::train
{
namespace fs = std::filesystem;

namespace
{
std::string joinNames(const std::vector<std::string>& names)
{
  std::string s;
  for (const auto& n : names)
    s += (s.empty() ? "" : ", ") + n;
  return s;
}

bool isUrdfPath(const std::string& env)
{
  return env.size() > 5 && env.substr(env.size() - 5) == ".urdf";
}
}  // namespace

const std::vector<std::string>& algorithmNames()
{
  static const std::vector<std::string> kNames{"dqn", "ddpg", "ppo", "random", "wave", "steer_wave"};
  return kNames;
}

const std::vector<std::string>& envNames()
{
  static const std::vector<std::string> kNames{"cartpole", "pendulum", "swimmer"};
  return kNames;
}

std::string packageDir()
{
  if (const char* dir = std::getenv("SNAKE_RL_DIR"); dir && *dir)
    return dir;
  return SNAKE_RL_SHARE_DIR;
}

RunConfig parseRunConfig(const YAML::Node& root, const std::string& source)
{
  if (!root || root.IsNull())
    throw ConfigError(source + ": empty config");
  if (!root.IsMap())
    throw ConfigError(source + ": expected a map with keys algorithm, env, trainer, env_options, agent");
  RunConfig cfg;
  for (const auto& kv : root)
  {
    const std::string key = keyName(kv.first, source);
    if (key == "algorithm" || key == "env")
    {
      if (!kv.second.IsScalar())
        throw ConfigError(source + ": " + key + ": expected a string");
      (key == "algorithm" ? cfg.algorithm : cfg.env) = kv.second.Scalar();
    }
    else if (key == "trainer")
      readFields(kv.second, cfg.trainer, "trainer");
    else if (key == "env_options")
      readFields(kv.second, cfg.env_options, "env_options");
    else if (key == "agent")
    {
      if (!kv.second.IsNull() && !kv.second.IsMap())
        throw ConfigError(source + ": agent: expected a map of keys");
      cfg.agent = kv.second;
    }
    else
      throw ConfigError(source + ": " + key + ": unknown key (known: algorithm, env, trainer, env_options, agent)");
  }
  const auto& algos = algorithmNames();
  if (!cfg.algorithm.empty() && std::find(algos.begin(), algos.end(), cfg.algorithm) == algos.end())
    throw ConfigError(source + ": algorithm: unknown '" + cfg.algorithm + "' (known: " + joinNames(algos) + ")");
  env::validate(cfg.env_options.swimmer);
  if (cfg.env_options.history < 0 || cfg.env_options.history > env::ObservationHistory::kMaxLength)
    throw ConfigError(source + ": env_options.history: must lie in [0, " +
                      std::to_string(env::ObservationHistory::kMaxLength) + "] (0: off), got " +
                      std::to_string(cfg.env_options.history));
  if (cfg.env_options.discretize_bins < 2)
    throw ConfigError(source + ": env_options.discretize_bins: must be >= 2");
  return cfg;
}

std::string RunConfig::toYaml(const std::string& agent_yaml) const
{
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "algorithm" << YAML::Value << algorithm;
  out << YAML::Key << "env" << YAML::Value << env;
  out << YAML::Key << "trainer" << YAML::Value;
  writeFields(out, trainer);
  out << YAML::Key << "env_options" << YAML::Value;
  writeFields(out, env_options);
  out << YAML::EndMap;
  std::string text = out.c_str();
  text += "\nagent:\n";
  // The agent's section comes as its own YAML map text; indent it under `agent:`.
  std::string line;
  for (char c : agent_yaml)
  {
    if (c == '\n')
    {
      text += "  " + line + "\n";
      line.clear();
    }
    else
      line += c;
  }
  if (!line.empty())
    text += "  " + line + "\n";
  return text;
}

std::string defaultConfigPath(const std::string& algorithm, const std::string& env)
{
  const std::string env_key = isUrdfPath(env) ? "swimmer" : env;
  const std::string path = packageDir() + "/config/" + algorithm + "_" + env_key + ".yaml";
  return fs::exists(path) ? path : std::string();
}

std::string resolveUrdf(const std::string& env)
{
  if (env == "swimmer")
    return packageDir() + "/urdf/swimmer3.urdf";
  if (isUrdfPath(env))
    return env;
  throw InvalidArgument("unknown env '" + env + "' (known: " + joinNames(envNames()) + ", or a path to a .urdf file)");
}

env::EnvPtr makeEnv(const RunConfig& config, uint64_t seed)
{
  env::EnvPtr e;
  int default_limit = 200;
  if ((config.env == "cartpole" || config.env == "pendulum") && config.env_options.swimmer.privileged_fluid)
    throw ConfigError("env_options.privileged_fluid: " + config.env + " has no fluid (a swimmer's option)");
  if (config.env == "cartpole")
    e = std::make_unique<env::CartPole>(seed);
  else if (config.env == "pendulum")
    e = std::make_unique<env::Pendulum>(seed);
  else
  {
    env::SwimmerParams params = config.env_options.swimmer;
    params.seed = seed;
    // The swimmer applies its own time limit (it reports the truncation itself); the wrapper is not needed.
    if (config.env_options.max_episode_steps >= 0)
      params.max_episode_steps = config.env_options.max_episode_steps;
    e = std::make_unique<env::Swimmer>(resolveUrdf(config.env), params);
    default_limit = 0;
  }
  const int limit = config.env_options.max_episode_steps >= 0 ? config.env_options.max_episode_steps : default_limit;
  if (default_limit > 0 && limit > 0)
    e = std::make_unique<env::TimeLimit>(std::move(e), limit);
  e = wrapForPolicy(config, std::move(e));
  if (config.algorithm == "dqn" && !e->actionSpace().isDiscrete())
    e = std::make_unique<env::DiscretizeAction>(std::move(e), config.env_options.discretize_bins);
  return e;
}

env::EnvPtr wrapForPolicy(const RunConfig& config, env::EnvPtr env)
{
  if (config.env_options.history == 0)
    return env;
  try
  {
    return std::make_unique<env::HistoryObservation>(std::move(env), config.env_options.history);
  }
  catch (const InvalidArgument& e)
  {
    throw ConfigError(std::string("env_options.history: ") + e.what());
  }
}

}  // namespace snake_rl::train
