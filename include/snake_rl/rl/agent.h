// The one interface every learning algorithm implements (DQN, DDPG, PPO, and the open-loop baseline), so
// the trainer, the CLI and the ROS policy node drive any of them the same way.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "snake_rl/env/env.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;
class WorkerPool;

namespace rl
{
/// Named scalars an agent reports after its updates, with CleanRL's fixed names where they apply:
/// "losses/value_loss", "losses/policy_loss", "losses/entropy", "losses/approx_kl", "losses/clip_fraction",
/// "losses/q_loss", "losses/actor_loss", "charts/epsilon", "charts/param_noise_stddev", "charts/learning_rate".
using Metrics = std::map<std::string, double>;

/// The most parallel envs any agent accepts (a sanity bound on trainer.num_envs).
constexpr int kMaxParallelEnvs = 256;

/// One control step of n parallel envs, one column (or entry) per env, as the trainer hands it to
/// Agent::observeParallel. Storage is reused from step to step.
struct ParallelStep
{
  Eigen::MatrixXd obs;               // (obs_dim x n) what actParallel saw
  Eigen::MatrixXd actions;           // (act_dim x n) what it returned (discrete: 1 x n indices)
  Eigen::VectorXd rewards;           // (n)
  Eigen::MatrixXd next_obs;          // (obs_dim x n) the observation after the step (an ended episode's final one)
  std::vector<uint8_t> terminated;   // (n) 0/1
  std::vector<uint8_t> truncated;    // (n) 0/1
  std::vector<uint8_t> interrupted;  // (n) 1: the env failed in this step (see env::StepResult::interrupted);
                                     // the action was not applied and that column's reward and next_obs mean nothing

  int size() const { return static_cast<int>(obs.cols()); }
};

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

  // ---- parallel envs ----
  // The trainer always drives an agent through this API (n = 1 included): setParallelEnvs(n) once before the
  // first step, then per step actParallel on one observation column per env and observeParallel with what the
  // envs returned, and envEpisodeStart(i) when env i starts an episode. The defaults run act/observe column by
  // column (skipping interrupted columns) and episodeStart(), which is exact for agents whose act() records
  // nothing between act and observe (DQN, DDPG, random): their transitions are independent. PPO overrides
  // all of them and keeps one trajectory per env.

  /// The most envs this agent learns from at once (1: only a single env).
  virtual int maxParallelEnvs() const { return 1; }
  /// Throws ConfigError if n < 1 or n > maxParallelEnvs(), or when the agent cannot change it now.
  virtual void setParallelEnvs(int n);
  int parallelEnvs() const { return parallel_envs_; }
  /// Exploring actions for the envs' observations (obs_dim x n): one column each.
  virtual Eigen::MatrixXd actParallel(const Eigen::MatrixXd& obs);
  /// The transitions that followed the last actParallel.
  virtual void observeParallel(const ParallelStep& step);
  /// Env `env` (0-based) starts a training episode.
  virtual void envEpisodeStart(int env);
  /// Whether deterministic act(obs, false) calls for different evaluation episodes may interleave (false for
  /// an open-loop gait, whose action depends on a per-episode clock): the trainer then evaluates on several
  /// envs at once.
  virtual bool interleavedEvaluation() const { return true; }
  /// The trainer's thread pool (null: none), idle whenever the agent is called: the agent may split its own
  /// work over it, provided the results never depend on whether it does. Not owned; the trainer sets it
  /// again (or null) before the pool goes away. Default: unused.
  virtual void setWorkerPool(WorkerPool* pool) { (void)pool; }
  /// How many threads the agent's own work can keep busy (trainer.threads 0 sizes the pool by it too).
  virtual int usefulThreads() const { return 1; }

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

protected:
  int parallel_envs_ = 1;  // set by setParallelEnvs
};

using AgentPtr = std::unique_ptr<Agent>;

}  // namespace rl
}  // namespace snake_rl
