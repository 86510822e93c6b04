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

/// One control step of n envs, one column (or entry) per env: what Agent::act saw and returned, and what the
/// envs returned, as the trainer hands it to Agent::observe. Storage is reused from step to step.
struct ParallelStep
{
  Eigen::MatrixXd obs;               // (obs_dim x n) what act saw
  Eigen::MatrixXd actions;           // (act_dim x n) what it returned (discrete: 1 x n indices)
  Eigen::VectorXd rewards;           // (n)
  Eigen::MatrixXd next_obs;          // (obs_dim x n) the observation after the step (an ended episode's final one)
  std::vector<uint8_t> terminated;   // (n) 0/1
  std::vector<uint8_t> truncated;    // (n) 0/1
  std::vector<uint8_t> interrupted;  // (n) 1: the env failed in this step (see env::StepResult::interrupted);
                                     // the action was not applied and that column's reward and next_obs mean nothing

  int size() const { return static_cast<int>(obs.cols()); }
  /// Makes this a step of one env (a single-env loop, a test), reusing the storage when the shapes match.
  void setSingle(const Eigen::Ref<const Eigen::VectorXd>& obs, const Eigen::Ref<const Eigen::VectorXd>& action,
                 double reward, const Eigen::Ref<const Eigen::VectorXd>& next_obs, bool terminated, bool truncated);
  /// Throws ShapeError (naming `who`) unless every member has n columns or entries, obs and next_obs obs_dim
  /// rows and actions act_dim rows.
  void checkShape(int n, int obs_dim, int act_dim, const std::string& who) const;
};

/// A one-env step: ParallelStep::setSingle on a new step.
ParallelStep singleEnvStep(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
                           const Eigen::VectorXd& next_obs, bool terminated, bool truncated);

struct SaveOptions
{
  /// Off-policy agents: include the replay buffer (needed for an exact resume; large).
  bool include_replay = true;
};

/// Every caller (the trainer, the evaluation, the deploy policy, the ROS nodes, the tools) drives an agent
/// through this batch interface: one column per env, n = 1 included.
///
/// Training: setParallelEnvs(n) once before the first step; then per step act() on the n training envs'
/// observations and observe() with what the envs returned, and episodeStart(i) when env i starts an episode.
/// Evaluation and deployment: predict(), on any number of observations, which records nothing.
class Agent
{
public:
  virtual ~Agent() = default;

  /// "dqn", "ddpg", "ppo", ...; stored in checkpoints and checked on load.
  virtual std::string algorithm() const = 0;

  // ---- training ----

  /// The most envs this agent learns from at once (1: only a single env).
  virtual int maxParallelEnvs() const { return 1; }
  /// Throws ConfigError if n < 1 or n > maxParallelEnvs(), or when the agent cannot change it now.
  virtual void setParallelEnvs(int n);
  int parallelEnvs() const { return parallel_envs_; }
  /// Exploring actions for the training envs' observations (obs_dim x parallelEnvs()), one column each, in the
  /// env's action space (discrete: the index). The agent keeps what observe() needs (PPO: log-probs, values).
  virtual Eigen::MatrixXd act(const Eigen::MatrixXd& obs) = 0;
  /// The transitions that followed the last act(). The agent stores them and updates when due (every step
  /// after warm-up for off-policy agents, at the end of a rollout for PPO). `terminated` and `truncated`
  /// follow gym: only `terminated` stops bootstrapping. Interrupted columns carry no transition.
  virtual void observe(const ParallelStep& step) = 0;
  /// Training env `env` (0-based) starts an episode (reset OU noise, resample a per-trajectory std,
  /// re-perturb the parameter-noise actor, draw a gait candidate).
  virtual void episodeStart(int env) { (void)env; }

  // ---- evaluation and deployment ----

  /// Actions for any number of observations (obs_dim x m), one column each; nothing is kept for an update.
  /// Without `explore` they are deterministic (greedy / mean) and draw nothing; with it they are sampled or
  /// noised as in training (an exploring evaluation).
  virtual Eigen::MatrixXd predict(const Eigen::MatrixXd& obs, bool explore) = 0;
  /// Called before each evaluation episode (an open-loop gait restarts its clock).
  virtual void evaluationEpisodeStart() {}
  /// Whether predict() calls for different evaluation episodes may interleave (false for an open-loop gait,
  /// whose action depends on a per-episode clock): the trainer then evaluates on several envs at once.
  virtual bool interleavedEvaluation() const { return true; }

  // ---- resources, reports, state ----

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

/// The base of agents whose envs' transitions are independent samples and whose act() keeps nothing between
/// act and observe (DQN, DDPG, random, the open-loop gaits): each works one column at a time, in env order,
/// which is exactly what a single env would see.
class PerEnvAgent : public Agent
{
public:
  int maxParallelEnvs() const override { return kMaxParallelEnvs; }
  Eigen::MatrixXd act(const Eigen::MatrixXd& obs) final;
  /// Skips interrupted columns: nothing happened in that env, so there is no transition to learn from.
  void observe(const ParallelStep& step) final;
  Eigen::MatrixXd predict(const Eigen::MatrixXd& obs, bool explore) final;

protected:
  using Column = Eigen::Ref<const Eigen::VectorXd>;  // one env's observation or action
  using ColumnOut = Eigen::Ref<Eigen::VectorXd>;

  /// `action_rows`: the action's length (1 for a discrete index).
  explicit PerEnvAgent(int action_rows) : action_rows_(action_rows) {}

  /// The action for one observation, written to `action` (action_rows entries). `training`: a training env's
  /// step (act); otherwise an evaluation's (predict), exploring or not.
  virtual void actOne(const Column& obs, bool explore, bool training, ColumnOut action) = 0;
  /// One env's transition.
  virtual void observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs,
                          bool terminated, bool truncated) = 0;

private:
  Eigen::MatrixXd actColumns(const Eigen::MatrixXd& obs, bool explore, bool training);

  int action_rows_;
};

using AgentPtr = std::unique_ptr<Agent>;

}  // namespace rl
}  // namespace snake_rl
