// The training loop as an explicit state machine (RLtools-style): it can be stepped one environment step at
// a time, paused between steps by its owner (the CLI loop or the ROS policy node), evaluated, checkpointed
// and resumed exactly. It owns the training env, a separately seeded evaluation env, and the agent.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "snake_rl/env/env.h"
#include "snake_rl/rl/agent.h"

namespace snake_rl::train
{
struct TrainerConfig
{
  uint64_t total_steps = 1000000;   // stop after this many training env steps (0: no step limit)
  uint64_t total_episodes = 0;      // stop after this many training episodes (0: no episode limit)
  uint64_t eval_every = 50000;      // steps between deterministic evaluations (0: only at the end)
  int eval_episodes = 10;           // episodes per periodic evaluation
  uint64_t checkpoint_every = 0;    // steps between checkpoints in OUT/checkpoints (0: only final)
  bool save_replay = true;          // off-policy checkpoints include the replay buffer (exact resume)
  double progress_interval = 0.25;  // seconds between progress-line refreshes (terminal only)

  template <class V>
  void visit(V& v)
  {
    v("total_steps", total_steps, "training env steps (0: no step limit)");
    v("total_episodes", total_episodes, "training episodes (0: no episode limit)");
    v("eval_every", eval_every, "steps between deterministic evaluations (0: only at the end)");
    v("eval_episodes", eval_episodes, "episodes per evaluation");
    v("checkpoint_every", checkpoint_every, "steps between checkpoints (0: only the final one)");
    v("save_replay", save_replay, "include the replay buffer in off-policy checkpoints");
    v("progress_interval", progress_interval, "seconds between progress-line refreshes");
  }
};

struct EpisodeRecord
{
  uint64_t episode = 0;  // 1-based index of the finished episode
  uint64_t step = 0;     // training step at which it ended
  double episode_return = 0.0;
  uint64_t length = 0;
  bool terminated = false;
  bool truncated = false;
};

struct EvalResult
{
  uint64_t step = 0;
  double mean_return = 0.0;
  double std_return = 0.0;
  std::vector<double> returns;
  std::vector<uint64_t> lengths;
};

/// Counters and the in-flight episode: the part of a run that is neither env nor agent.
struct TrainerState
{
  uint64_t step = 0;
  uint64_t episode = 0;
  uint64_t evaluations = 0;
  bool need_reset = true;
  bool seeded = false;  // the first reset uses the run seed, later resets continue the env's stream
  Eigen::VectorXd obs;
  double episode_return = 0.0;
  uint64_t episode_length = 0;
  std::deque<double> recent_returns;  // last 100 training episode returns
};

class Trainer
{
public:
  /// `seed` seeds the training env's first reset; evaluation episode k uses seed `eval_seed + k` at every
  /// evaluation (common random numbers, so evaluations are comparable and need no saved state).
  Trainer(env::EnvPtr env, env::EnvPtr eval_env, rl::AgentPtr agent, TrainerConfig config, uint64_t seed,
          uint64_t eval_seed);

  /// One training env step (resetting first when an episode ended). Returns false once the budget is spent.
  bool step();

  /// Steps until done() or until `should_stop` returns true (checked every step).
  void run(const std::function<bool()>& should_stop = {});

  bool done() const;

  /// Deterministic (or exploring) evaluation on the evaluation env; does not change the training state
  /// or the agent's random streams when deterministic.
  EvalResult evaluate(int episodes, bool deterministic = true);

  /// Called after each finished training episode / evaluation / checkpoint-due step.
  std::function<void(const EpisodeRecord&)> on_episode;
  std::function<void(const EvalResult&)> on_evaluation;
  std::function<void(uint64_t step)> on_checkpoint_due;

  const TrainerConfig& config() const { return config_; }
  TrainerConfig& mutableConfig() { return config_; }
  const TrainerState& state() const { return state_; }
  double meanRecentReturn() const;
  rl::Agent& agent() { return *agent_; }
  const rl::Agent& agent() const { return *agent_; }
  env::Env& env() { return *env_; }
  uint64_t seed() const { return seed_; }
  void setEvalSeed(uint64_t eval_seed) { eval_seed_ = eval_seed; }

  /// Trainer state + env state + agent state (the checkpoint payload's dynamic part).
  void save(BinaryWriter& out) const;
  /// Restores what save() wrote; on a throw the trainer may be partially loaded, so callers load into a
  /// freshly built trainer and swap (see checkpoint.h).
  void load(BinaryReader& in);

  /// Replaces the agent (after a checkpoint was loaded into a fresh one).
  void swapAgent(rl::AgentPtr agent) { agent_ = std::move(agent); }

private:
  void finishEpisode(bool terminated, bool truncated);

  env::EnvPtr env_;
  env::EnvPtr eval_env_;
  rl::AgentPtr agent_;
  TrainerConfig config_;
  uint64_t seed_;
  uint64_t eval_seed_;
  TrainerState state_;
};

}  // namespace snake_rl::train
