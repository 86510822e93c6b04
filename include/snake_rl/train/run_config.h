// The configuration of a whole run, as one YAML file:
//
//   algorithm: ppo            # dqn | ddpg | ppo
//   env: swimmer              # cartpole | pendulum | swimmer | <path to a URDF>
//   trainer: {...}            # TrainerConfig
//   env_options: {...}        # EnvConfig
//   agent: {...}              # the algorithm's own struct (DqnConfig, DdpgConfig, PpoConfig)
//
// The CLI and the ROS policy node read it, apply --set overrides, build the envs and the agent, and write
// the effective config (every key, defaults filled in) to OUT/config.yaml.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "snake_rl/env/env.h"
#include "snake_rl/env/swimmer_params.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/train/trainer.h"

namespace snake_rl::train
{
/// Env options shared by every env kind; the swimmer's physics is SwimmerParams.
struct EnvConfig
{
  int discretize_bins = 11;    // bins per action dimension when a discrete agent (DQN) meets a box env
  int max_episode_steps = -1;  // -1: the env's own limit (200 CartPole/Pendulum, 1000 swimmer); 0: none
  int history = 0;             // > 0: the policy also sees the last `history` observations and actions
  env::SwimmerParams swimmer;  // used for `swimmer` and URDF envs

  template <class V>
  void visit(V& v)
  {
    v("discretize_bins", discretize_bins, "bins per action dimension for DQN on a continuous env");
    v("max_episode_steps", max_episode_steps, "-1: the env's own limit; 0: none");
    v("history", history, "k > 0: observe the last k observations and actions too (env/observation_history.h)");
    v("timestep", swimmer.timestep, "swimmer: MuJoCo timestep (s)");
    v("integrator", swimmer.integrator, "swimmer: RK4 | Euler | implicit");
    v("viscosity", swimmer.viscosity, "swimmer: fluid viscosity");
    v("density", swimmer.density, "swimmer: fluid density (kg/m^3)");
    v("geom_density", swimmer.geom_density, "swimmer: link density (kg/m^3)");
    v("armature", swimmer.armature, "swimmer: joint armature");
    v("gear", swimmer.gear, "swimmer: motor gear (N m per unit effort)");
    v("frame_skip", swimmer.frame_skip, "swimmer: physics steps per control step");
    v("ctrl_cost_weight", swimmer.ctrl_cost_weight, "swimmer: control cost weight");
    v("reset_noise_scale", swimmer.reset_noise_scale, "swimmer: uniform reset noise on qpos and qvel");
    env::visitTaskFields(swimmer, v);
  }
};

struct RunConfig
{
  std::string algorithm;
  std::string env;
  TrainerConfig trainer;
  EnvConfig env_options;
  YAML::Node agent;  // validated by makeAgent against the algorithm's struct

  /// Every key with its effective value; `agent_yaml` is the agent's effective section (from makeAgent).
  std::string toYaml(const std::string& agent_yaml) const;
};

/// Names the CLI accepts.
const std::vector<std::string>& algorithmNames();
const std::vector<std::string>& envNames();

/// Reads a run config; unknown keys and wrong types throw ConfigError naming the key.
RunConfig parseRunConfig(const YAML::Node& root, const std::string& source);

/// The default config file for an algorithm and env: <package>/config/<algorithm>_<env>.yaml (URDF envs use
/// the swimmer's). Empty if there is none.
std::string defaultConfigPath(const std::string& algorithm, const std::string& env);

/// The package's source/share directory (SNAKE_RL_SHARE_DIR at build time, overridable by $SNAKE_RL_DIR).
std::string packageDir();

/// Resolves an env name or URDF path: "swimmer" -> <package>/urdf/swimmer3.urdf; throws InvalidArgument for
/// unknown names listing the known ones.
std::string resolveUrdf(const std::string& env);

/// Builds the env of `config` for `algorithm` (discretized for DQN on box actions) with the given seed.
env::EnvPtr makeEnv(const RunConfig& config, uint64_t seed);
/// `env` as the policy sees it: with env_options.history > 0, inside a HistoryObservation (ConfigError for an
/// env with discrete actions). makeEnv applies it; an env from a factory (the ROS env) gets it here.
env::EnvPtr wrapForPolicy(const RunConfig& config, env::EnvPtr env);

/// Builds the agent; writes its effective config section (YAML map text) to `effective_yaml` if given.
rl::AgentPtr makeAgent(const RunConfig& config, const env::Space& observation_space, const env::Space& action_space,
                       uint64_t seed, std::string* effective_yaml = nullptr);

}  // namespace snake_rl::train
