// The one interface every learning algorithm implements (DQN, DDPG, PPO, and the open-loop baseline), so
// the trainer, the CLI and the ROS policy node drive any of them the same way.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "snake_rl/env/env.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace rl
{
/// Named scalars an agent reports after its updates, with CleanRL's fixed names where they apply:
/// "losses/value_loss", "losses/policy_loss", "losses/entropy", "losses/approx_kl", "losses/clip_fraction",
/// "losses/q_loss", "losses/actor_loss", "charts/epsilon", "charts/param_noise_stddev", "charts/learning_rate".
using Metrics = std::map<std::string, double>;

struct SaveOptions
{
  /// Off-policy agents: include the replay buffer (needed for an exact resume; large).
  bool include_replay = true;
};

class Agent
{
public:
  virtual ~Agent() = default;

  /// "dqn", "ddpg", "ppo", ...; stored in checkpoints and checked on load.
  virtual std::string algorithm() const = 0;

  /// The action for `obs` in the env's action space (a discrete action is a 1-vector holding the index).
  /// With `explore` the agent samples or adds noise and remembers what its update needs (PPO: log-prob and
  /// value); without it the action is deterministic (greedy / mean) and nothing is recorded.
  virtual Eigen::VectorXd act(const Eigen::VectorXd& obs, bool explore) = 0;

  /// The transition that followed the last act(obs, explore=true). The agent stores it and updates when
  /// due (every step after warm-up for off-policy agents, at the end of a rollout for PPO).
  /// `terminated` and `truncated` follow gym: only `terminated` stops bootstrapping.
  virtual void observe(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
                       const Eigen::VectorXd& next_obs, bool terminated, bool truncated) = 0;

  /// Called by the trainer when a training episode starts (reset OU noise, resample a per-trajectory std,
  /// re-perturb the parameter-noise actor).
  virtual void episodeStart() {}

  /// Called by the trainer before each evaluation episode (an open-loop gait restarts its clock).
  virtual void evaluationEpisodeStart() {}

  /// Latest losses and schedules; empty until the first update.
  virtual Metrics metrics() const = 0;

  /// Number of training transitions observed.
  virtual uint64_t stepsObserved() const = 0;

  /// Everything needed to continue exactly: weights, target weights, optimizer moments, normalizer
  /// statistics, noise states, RNG states, counters (and the replay buffer per `options`).
  virtual void save(BinaryWriter& out, const SaveOptions& options) const = 0;

  /// Restores what save() wrote. Throws SerializationError on any mismatch; callers that must keep a running
  /// agent intact on failure load into a fresh agent and swap (train::Checkpoint does).
  virtual void load(BinaryReader& in) = 0;
};

using AgentPtr = std::unique_ptr<Agent>;

}  // namespace rl
}  // namespace snake_rl
