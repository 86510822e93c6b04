// The training loop as an explicit state machine (RLtools-style): it can be stepped one environment step at
// a time, paused between steps by its owner (the CLI loop or the ROS policy node), evaluated, checkpointed
// and resumed exactly. It owns the training env, a separately seeded evaluation env, and the agent.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "snake_rl/common/worker_pool.h"
#include "snake_rl/env/env.h"
#include "snake_rl/env/task.h"
#include "snake_rl/rl/agent.h"

namespace snake_rl::train
{
struct TrainerConfig
{
  uint64_t total_steps = 1000000;  // stop after this many training env steps, summed over the envs (0: no step
                                   // limit); with num_envs > 1 the last step may overshoot by num_envs - 1
  uint64_t total_episodes = 0;     // stop after this many training episodes (0: no episode limit)
  uint64_t eval_every = 50000;     // steps between deterministic evaluations (0: only at the end)
  int eval_episodes = 10;          // episodes per periodic evaluation
  uint64_t eval_max_episode_steps = 100000;  // an evaluation episode is cut (as truncated) after this many steps:
                                             // an env without a time limit cannot hang an evaluation
  uint64_t checkpoint_every = 0;             // steps between checkpoints in OUT/checkpoints (0: only final)
  int keep_checkpoints = 3;                  // periodic checkpoints kept (the newest); 0: all
  bool save_replay = true;                   // off-policy checkpoints include the replay buffer (exact resume)
  bool keep_best = true;            // OUT/checkpoints/best.ckpt: the policy of the best periodic evaluation so far
                                    // (without the replay buffer: for evaluate, rollout and deploy)
  double progress_interval = 0.25;  // seconds between progress-line refreshes (terminal only)
  int num_envs = 1;                 // training envs stepped together (the agent sees one column per env)
  int threads = 0;                  // threads stepping them, the evaluation episodes and the agent's own parallel
                                    // work (0: one per env, or as many as the agent can use if more, at most the
                                    // hardware threads); never changes the results, only the wall time

  template <class V>
  void visit(V& v)
  {
    v("total_steps", total_steps, "training env steps (0: no step limit)");
    v("total_episodes", total_episodes, "training episodes (0: no episode limit)");
    v("eval_every", eval_every, "steps between deterministic evaluations (0: only at the end)");
    v("eval_episodes", eval_episodes, "episodes per evaluation");
    v("eval_max_episode_steps", eval_max_episode_steps,
      "steps after which an evaluation episode is cut, as truncated (an env without a time limit)");
    v("checkpoint_every", checkpoint_every, "steps between checkpoints (0: only the final one)");
    v("keep_checkpoints", keep_checkpoints, "periodic checkpoints kept, the newest (0: all)");
    v("save_replay", save_replay, "include the replay buffer in off-policy checkpoints");
    v("keep_best", keep_best, "keep checkpoints/best.ckpt, the best periodic evaluation's policy");
    v("progress_interval", progress_interval, "seconds between progress-line refreshes");
    v("num_envs", num_envs, "training envs stepped together (env i's first reset uses seed + i)");
    v("threads", threads,
      "threads for env steps, evaluation and the agent (0: one per env or per agent task, up to the cores; no "
      "effect on results)");
  }
};

/// The threads a trainer with this config uses: `threads`, or max(num_envs, agent_threads) up to the hardware
/// threads, where agent_threads is the agent's Agent::usefulThreads().
int resolvedThreads(const TrainerConfig& config, int agent_threads = 1);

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
  uint64_t cut_episodes = 0;  // episodes cut at trainer.eval_max_episode_steps
  env::TaskMetrics task;      // the task's measures over every step of every episode (task empty: none)
  bool best = false;          // a periodic evaluation whose mean return beats every earlier one of the run
  bool interrupted = false;   // should_stop ended it early: the figures cover only the episodes finished by then
};

/// One training env's episode in flight.
struct EnvSlot
{
  bool need_reset = true;
  bool seeded = false;  // the first reset uses the run seed (+ env index), later resets continue its stream
  Eigen::VectorXd obs;
  double episode_return = 0.0;
  uint64_t episode_length = 0;
};

/// Counters and the in-flight episodes: the part of a run that is neither env nor agent.
struct TrainerState
{
  uint64_t step = 0;  // training transitions, summed over the envs
  uint64_t episode = 0;
  uint64_t evaluations = 0;
  uint64_t interrupted_episodes = 0;  // episodes dropped because their env failed (a simulator restart)
  std::vector<EnvSlot> envs;
  std::deque<double> recent_returns;  // last 100 training episode returns
  // The best periodic evaluation so far (mean return; -inf before the first), carried across a resume.
  double best_eval_return = -std::numeric_limits<double>::infinity();
  uint64_t best_eval_step = 0;
};

class Trainer
{
public:
  /// `seed` seeds the first reset of training env i with `seed + i`; evaluation episode k uses seed
  /// `eval_seed + k` at every evaluation (common random numbers, so evaluations are comparable and need no
  /// saved state). `envs` holds config.num_envs training envs with equal spaces; `eval_envs` at least one
  /// evaluation env (several run evaluation episodes at once on the threads). Episode k's result must not
  /// depend on which evaluation env runs it: reset(seed) must fix the episode (true for every core env).
  Trainer(std::vector<env::EnvPtr> envs, std::vector<env::EnvPtr> eval_envs, rl::AgentPtr agent, TrainerConfig config,
          uint64_t seed, uint64_t eval_seed);
  /// One training env and one evaluation env.
  Trainer(env::EnvPtr env, env::EnvPtr eval_env, rl::AgentPtr agent, TrainerConfig config, uint64_t seed,
          uint64_t eval_seed);
  ~Trainer();

  /// One step of every training env (resetting first those whose episode ended). Returns false once the
  /// budget is spent. An env that throws EnvUnavailable while stepping drops its episode (counted in
  /// state().interrupted_episodes); one that throws it while resetting makes step() rethrow it before anything
  /// changed, so the owner can wait and call step() again.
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
  /// Looked at before every evaluation step: true ends the evaluation early (EvalResult::interrupted), so a
  /// signal need not wait for an evaluation of many episodes. An interrupted periodic evaluation is neither
  /// logged nor counted. Unset: evaluations always run to the end.
  std::function<bool()> should_stop;

  const TrainerConfig& config() const { return config_; }
  TrainerConfig& mutableConfig() { return config_; }
  const TrainerState& state() const { return state_; }
  double meanRecentReturn() const;
  /// The latest periodic evaluation of this trainer object (not checkpointed: empty after a resume until the
  /// next one), for progress displays.
  const std::optional<EvalResult>& lastEvaluation() const { return last_evaluation_; }
  rl::Agent& agent() { return *agent_; }
  const rl::Agent& agent() const { return *agent_; }
  env::Env& env() { return *envs_.front(); }
  int numEnvs() const { return static_cast<int>(envs_.size()); }
  uint64_t seed() const { return seed_; }
  void setEvalSeed(uint64_t eval_seed) { eval_seed_ = eval_seed; }

  /// Trainer state + env state + agent state (the checkpoint payload's dynamic part).
  /// `include_replay`: the agent's replay buffer too when config().save_replay (false: never, as for best.ckpt).
  void save(BinaryWriter& out, bool include_replay = true) const;
  /// Restores what save() wrote; on a throw the trainer may be partially loaded, so callers load into a
  /// freshly built trainer and swap (see checkpoint.h).
  /// `skip_env_states`: keep the training envs as they are and mark their episodes for a reset (evaluation on
  /// other envs than the run's).
  void load(BinaryReader& in, bool skip_env_states = false);
  /// Reads what save() wrote into `agent` alone, without a trainer: the counters and the training envs' states
  /// are read and dropped. `scratch_env`, an env of the run's kind, reads the states of format 2, which only
  /// the env can delimit; its own state is then undefined.
  static void loadAgentOnly(BinaryReader& in, rl::Agent& agent, env::Env& scratch_env);

  /// Replaces the agent (after a checkpoint was loaded into a fresh one).
  void swapAgent(rl::AgentPtr agent)
  {
    agent_ = std::move(agent);
    agent_->setWorkerPool(pool_.get());  // it may still hold the pool of the trainer it was loaded in
  }

private:
  void finishEpisode(EnvSlot& slot, bool terminated, bool truncated);
  /// Steps every training env once with batch_.actions: split-phase envs (Env::beginStep) overlapped, the rest
  /// on the pool; results_ gets the outcomes, EnvUnavailable as interrupted.
  void stepEnvs();
  void stepEnv(size_t i);
  /// results_[i] = an interrupted step (the env is unavailable: its episode is dropped).
  void markInterrupted(size_t i);
  void evaluateEpisode(size_t env, int episode, bool deterministic);

  std::vector<env::EnvPtr> envs_;
  std::vector<env::EnvPtr> eval_envs_;
  rl::AgentPtr agent_;
  TrainerConfig config_;
  uint64_t seed_;
  uint64_t eval_seed_;
  TrainerState state_;
  std::optional<EvalResult> last_evaluation_;
  std::unique_ptr<WorkerPool> pool_;

  // Per-step workspaces.
  rl::ParallelStep batch_;
  std::vector<env::StepResult> results_;
  std::vector<uint8_t> begun_;  // per env in stepEnvs: 0 steps locally, 1 begun (split-phase), 2 interrupted
  Eigen::VectorXd action_;      // one env's action, reused
};

}  // namespace snake_rl::train
