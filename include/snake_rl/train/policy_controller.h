// The policy node's training lifecycle as a ROS-free state machine (idle, training, waiting_for_sim, paused,
// evaluating, done, error; deploying is the deploy node's one state). The node's services only
// convert messages and call these methods; its timer calls stepFor() so training advances in short slices.
// Every call that does not fit the state is refused with the reason and changes nothing.
//
// Threads: one thread (the owner's worker) makes the lifecycle calls. status(), requestPause(), requestStop() and
// pendingRequest() may be called from any other thread at any time and never wait for the worker: status() reads a
// snapshot the worker refreshes after every call, episode and training slice; a request makes the worker's
// current slice, evaluation or final evaluation end at its next env step (a pause lets an evaluation finish), and
// the worker carries it out with applyPendingRequest(). Unit-tested without a master
// (test/unit/controller/policy_controller_test.cpp).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "snake_rl/train/session.h"

namespace snake_rl::train
{
enum class PolicyState
{
  Idle,           // no run
  WaitingForSim,  // a training env is unavailable (the ROS env lost its sim): stepFor() keeps trying
  Training,       // stepFor() advances the run
  Paused,         // the run exists, stepFor() does nothing
  Evaluating,     // inside evaluate()
  Done,           // the budget is spent; the final evaluation and checkpoint are written
  Deploying,      // the deploy node's state: a loaded policy drives the robot (never the controller's)
  Error           // training threw; start, stop or load_checkpoint get out of it
};

/// "idle", "training", ... as in TrainingStatus.state.
std::string toString(PolicyState state);

/// What every lifecycle call answers (the services' `success` and `message`).
struct ControlResult
{
  bool success = false;
  std::string message;
};

/// What the node is configured with (its params), read once.
struct ControllerOptions
{
  std::string run_dir_root;       // runs go to run_dir_root/<run_id>
  std::string env = "inprocess";  // inprocess (the core env in this process) | ros (env_factory's, e.g. swimmer_sim)
  std::string task = "swimmer";   // the core env (an env name or a URDF path); with ros the evaluation env, and
                                  // the model the sims must run
  int num_envs = 0;               // training envs (trainer.num_envs); 0: the config's
  /// env "ros": builds training env i (the node connects RosSwimmerEnv to the i-th sim). Keeps this class ROS-free.
  std::function<env::EnvPtr(const RunConfig& config, int index)> env_factory;
  std::string algorithm = "ppo";  // used when a start request leaves it empty
  std::string config_path;        // YAML file; empty: config/<algorithm>_<task>.yaml if it exists
  uint64_t total_steps = 0;       // used when a start request gives 0; 0 too: the config's
  int64_t seed = 0;               // used when a start request gives a negative seed
};

/// One start request (StartTraining.srv without ROS types). Empty / zero / negative fields take the defaults.
struct StartRequest
{
  std::string algorithm;
  std::string config_text;  // YAML overrides, applied after the config file
  uint64_t total_steps = 0;
  int64_t seed = -1;
  std::string resume_checkpoint;  // continue this checkpoint's run in a new run directory
};

/// The status snapshot (TrainingStatus.msg without ROS types).
struct PolicyStatus
{
  std::string run_id;
  std::string run_dir;
  std::string state;  // toString(state()), or "pausing" / "stopping" while such a request waits for the worker
  std::string algorithm;
  uint64_t step = 0;
  uint64_t total_steps = 0;
  uint64_t episode = 0;
  double last_return = 0.0;
  double mean_return_100 = 0.0;
  double steps_per_second = 0.0;
  double elapsed = 0.0;
  std::vector<std::string> loss_names;
  std::vector<double> loss_values;
};

/// What the end of a run produced (logged by the node).
struct RunSummary
{
  std::string run_id;
  std::string run_dir;
  std::string checkpoint;  // checkpoints/final.ckpt
  EvalResult evaluation;
};

class PolicyController
{
public:
  explicit PolicyController(ControllerOptions options);
  ~PolicyController();

  /// idle, done or error -> training, in a new run directory.
  ControlResult start(const StartRequest& request);
  /// training -> paused.
  ControlResult pause();
  /// paused -> training.
  ControlResult resume();
  /// training, paused, done or error -> idle; a run that was not done saves checkpoints/stopped.ckpt first.
  ControlResult stop();
  /// training, paused or done: writes run_dir/checkpoints/<name>.ckpt (`name` a plain file name).
  ControlResult saveCheckpoint(const std::string& name, std::string* path = nullptr);
  /// The process is being stopped (`why`: "SIGINT", "SIGTERM", ...). A run in progress (training, paused, waiting
  /// for a sim) is saved as checkpoints/interrupted.ckpt, and result.yaml says `state: interrupted` with that
  /// checkpoint, so `~start` with `resume_checkpoint` (or `train --resume`) continues it. Anything else: no-op.
  ControlResult interrupt(const std::string& why, std::string* path = nullptr);
  /// training, paused, done or error: replaces the run's trainer by an existing checkpoint file's state (same
  /// algorithm and dims); a bad file leaves everything as it was. A done run whose loaded state has budget
  /// left becomes paused, an errored one paused.
  ControlResult loadCheckpoint(const std::string& path);
  /// training, paused or done: `episodes` (0: the config's eval_episodes) on the separate evaluation env;
  /// training is paused meanwhile and resumes after.
  ControlResult evaluate(int episodes, bool deterministic, EvalResult* result = nullptr);
  /// training or waiting_for_sim: up to `max_steps` trainer steps or `max_seconds` of wall time, whichever comes
  /// first. When the budget is spent it runs the final evaluation, writes checkpoints/final.ckpt and goes to done.
  /// Ending in done or error writes run_dir/result.yaml (`state: done` and the final evaluation, or `state:
  /// error` and why).
  /// A training env that is unavailable (EnvUnavailable: its episode is dropped) moves to waiting_for_sim, and the
  /// next call tries again; the first step that works moves back to training.
  ControlResult stepFor(uint64_t max_steps, double max_seconds);

  /// Sets ControllerOptions::env_factory after construction (the node's factory refers to the node).
  void setEnvFactory(std::function<env::EnvPtr(const RunConfig&, int)> factory)
  {
    options_.env_factory = std::move(factory);
  }

  /// Any thread: the snapshot of the worker's last refresh, with `elapsed` as of now. Never waits for the worker.
  PolicyStatus status() const;

  /// What a request asks for; None: nothing pending.
  enum class Request
  {
    None,
    Pause,
    Stop
  };
  /// Any thread: asks the worker to pause (training or waiting for a sim; an evaluation in progress finishes
  /// first) or to stop (anything in progress is aborted at its next env step: a training slice, an evaluation,
  /// the final evaluation). A stop replaces a pending pause. Refused (and nothing pending) when the state does not
  /// allow it, with the reason; success says that the request is pending.
  ControlResult requestPause();
  ControlResult requestStop();
  /// Any thread: the request still waiting for the worker.
  Request pendingRequest() const { return request_.load(); }
  /// The worker: carries out the pending request (pause() or stop()) and clears it; without one, success and an
  /// empty message. A pause that no longer fits (the run ended meanwhile) is dropped, and the result says why.
  /// A stop's request stays pending until the stop is done, so status() says `stopping` through its save.
  ControlResult applyPendingRequest();
  /// A predicate checked with the requests (the node's: a signal arrived): when it is true, the slice or
  /// evaluation in progress ends at its next env step, as for a stop, and the owner decides what follows.
  void setAbortPredicate(std::function<bool()> abort) { abort_ = std::move(abort); }
  /// formatProgress of the run over the time spent training (pauses and evaluations left out); "" without
  /// a run.
  std::string progressLine() const;
  PolicyState state() const { return state_.load(); }
  const std::string& runDir() const { return run_dir_; }
  const std::string& runId() const { return run_id_; }
  /// The last finished run's summary (valid in done).
  const RunSummary& summary() const { return summary_; }

  /// One call per finished training episode, and one when a run reaches done.
  std::function<void(const EpisodeRecord&)> on_episode;
  std::function<void(const RunSummary&)> on_done;

private:
  using Clock = std::chrono::steady_clock;

  ControlResult refuse(const std::string& what) const;
  /// Rebuilds the status snapshot from the run (the worker, after every call, episode and slice).
  void refreshStatus();
  /// Calls refreshStatus() when a lifecycle call returns, however it returns.
  struct RefreshOnExit
  {
    PolicyController& controller;
    ~RefreshOnExit()
    {
      try
      {
        controller.refreshStatus();
      }
      catch (...)
      {
        // Out of memory for a few strings: the snapshot stays one call old.
      }
    }
  };
  /// A request or the abort predicate says the work in progress should end now; `evaluation`: a pause lets
  /// evaluations finish.
  bool interruptNow(bool evaluation) const;
  /// Points the trainer's should_stop at interruptNow (a load replaces the trainer).
  void hookTrainer();
  bool hasRun() const { return session_ != nullptr; }
  std::string makeRunId(const std::string& algorithm, uint64_t seed) const;
  /// run_dir/result.yaml when a run ends in done or error (`error`: why), for scripts (run_main.sh).
  void writeResult(const std::string& error) const;

  ControllerOptions options_;
  std::atomic<PolicyState> state_{PolicyState::Idle};
  std::atomic<Request> request_{Request::None};
  std::function<bool()> abort_;
  mutable std::mutex status_mutex_;
  PolicyStatus status_;             // the snapshot (status_mutex_)
  bool status_has_run_ = false;     // (status_mutex_)
  Clock::time_point status_start_;  // run_start_ as of the snapshot (status_mutex_)
  std::unique_ptr<Session> session_;
  std::string run_id_;
  std::string run_dir_;
  std::string algorithm_;
  std::string error_;
  RunSummary summary_;
  double last_return_ = 0.0;
  Clock::time_point run_start_;
  double training_seconds_ = 0.0;  // wall time spent inside stepFor (for steps/s)
  uint64_t trained_steps_ = 0;     // steps taken inside stepFor
};

}  // namespace snake_rl::train
