// The ROS face of the learner (node snake_policy): reads the params once, owns the services, the ~status and
// ~episode publishers and the training timer; every handler converts messages and delegates to
// train::PolicyController. A trained policy runs on a robot in another node, snake_deploy (deploy_node.h).
// Params, services and topics are documented in docs/ROS_API.md.
//
// Threads: the global callback queue (the node's main loop) is the worker: training slices, start, resume,
// evaluate, save_checkpoint and load_checkpoint, one at a time under worker_mutex_. A queue of
// its own, served by two threads, holds get_status, pause, stop and the ~status timer, so they answer while the
// worker is busy: get_status from the controller's snapshot, pause and stop by a request that ends the worker's
// slice or evaluation at its next env step. A pause is then carried out on the control thread within kControlWait
// if the worker lets go by then (else the worker carries it out when its call ends, and the reply says so). A
// stop is always carried out by the worker, since its checkpoint save may wait for a sim (~save_state) as long
// as a step may: the reply is the stop's result if it is done within kStopResultWait, else that it is saving.
#pragma once

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <ros/spinner.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "snake_rl/EpisodeStats.h"
#include "snake_rl/Evaluate.h"
#include "snake_rl/GetStatus.h"
#include "snake_rl/LoadCheckpoint.h"
#include "snake_rl/SaveCheckpoint.h"
#include "snake_rl/StartTraining.h"
#include "snake_rl/TrainingStatus.h"
#include "snake_rl/ros/conversions.h"
#include "snake_rl/train/policy_controller.h"

namespace snake_rl::bridge
{
/// The node's params beyond the controller's options.
struct PolicyNodeConfig
{
  train::ControllerOptions controller;
  std::string checkpoint;   // resume from it at autostart
  std::string config_text;  // ~config_overrides: YAML overrides for the autostart run
  bool autostart = false;
  bool exit_when_done = false;        // shut the node down once the run is done (with required="true": the launch)
  double slice = 0.05;                // s of training per timer callback: the longest a service call waits
  double progress_every = 5.0;        // s between progress log lines while training; 0: none
  std::string sim_ns = "swimmer";     // the robot namespace of swimmer_sim's topics; with ~num_envs N > 1 (env ros)
                                      // the sims are <sim_ns>_0 .. <sim_ns>_<N-1>
  double sim_connect_timeout = 30.0;  // env ros: s to wait for each sim at start
  double sim_step_timeout = 5.0;      // env ros: s without a reply before a sim counts as lost
};

class PolicyNode
{
public:
  /// `pnh`: the node's private namespace (params, services, topics). `exit_requested` (main's: a signal came)
  /// ends a training slice, an evaluation or a wait for a sim at its next step, so the main loop gets to onExit.
  /// Throws ConfigError for a bad param.
  explicit PolicyNode(const ros::NodeHandle& pnh, std::function<bool()> exit_requested = {});
  ~PolicyNode();
  PolicyNode(const PolicyNode&) = delete;
  PolicyNode& operator=(const PolicyNode&) = delete;

  /// How long pause and stop wait for the worker to let go before they answer that it carries them out later.
  static constexpr std::chrono::milliseconds kControlWait{40};
  /// How long stop waits for the worker's stop (its checkpoint save) before it answers that the save is running.
  static constexpr std::chrono::milliseconds kStopResultWait{50};

  static PolicyNodeConfig readConfig(const ros::NodeHandle& pnh);
  static TrainingStatus toMessage(const train::PolicyStatus& status);

  const train::PolicyController& controller() const { return controller_; }
  /// The node is going (a signal or a ROS shutdown): saves a run in progress (train::PolicyController::interrupt).
  void onExit(const std::string& why);

private:
  bool startService(snake_rl::StartTraining::Request& req, snake_rl::StartTraining::Response& res);
  bool pauseService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool resumeService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool stopService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool saveCheckpointService(snake_rl::SaveCheckpoint::Request& req, snake_rl::SaveCheckpoint::Response& res);
  bool loadCheckpointService(snake_rl::LoadCheckpoint::Request& req, snake_rl::LoadCheckpoint::Response& res);
  bool evaluateService(snake_rl::Evaluate::Request& req, snake_rl::Evaluate::Response& res);
  bool getStatusService(snake_rl::GetStatus::Request& req, snake_rl::GetStatus::Response& res);

  void trainTimerCallback(const ros::SteadyTimerEvent& event);
  void statusTimerCallback(const ros::SteadyTimerEvent& event);
  void progressTimerCallback(const ros::SteadyTimerEvent& event);
  void onDone(const train::RunSummary& summary);
  /// The control thread: pause or stop, asked for already (controller_.requestPause/Stop), carried out now if the
  /// worker lets go within kControlWait.
  train::ControlResult carryOutRequest(const std::string& what);
  /// The control thread's pause or stop: `request` asks the controller, carryOutRequest does the rest.
  void answerControlRequest(const std::string& what, const std::function<train::ControlResult()>& request,
                            std_srvs::Trigger::Response& res);
  /// The worker: locks worker_mutex_ for `what` ("an evaluation", ...) and first carries out a request that no
  /// control thread is waiting to carry out.
  std::unique_lock<std::timed_mutex> lockForWork(const char* what);
  /// Under worker_mutex_: carries out a pending request, logs it, and posts its result (applied_*).
  void applyRequestLocked();
  /// The control thread, with worker_mutex_ in `lock` and a stop pending: lets the worker carry it out and
  /// answers with its result if that comes within kStopResultWait.
  train::ControlResult handStopToWorker(std::unique_lock<std::timed_mutex>& lock);
  /// Logs a lifecycle call's outcome (info on success, warn on refusal).
  void logResult(const std::string& what, const train::ControlResult& result) const;

  /// env ros: training env `index` as a RosSwimmerEnv on its sim, checked against the run's physics.
  env::EnvPtr makeRosEnv(const train::RunConfig& config, int index);
  /// Lets a blocked sim wait (connect, step, reset) run for `seconds` from now before it gives up.
  void allowSimWait(double seconds);

  ros::NodeHandle pnh_;
  PolicyNodeConfig config_;
  std::function<bool()> exit_requested_;
  // The worker's calls into controller_ hold it; the control thread takes it to carry out pause and stop.
  std::timed_mutex worker_mutex_;
  std::atomic<bool> control_waiting_{false};  // a control thread waits for worker_mutex_ to carry out a request
  std::atomic<const char*> busy_{"no call"};  // what the worker does, for the replies ("an evaluation", ...)
  // The results of applyRequestLocked, counted, for a stop's reply.
  std::mutex applied_mutex_;
  std::condition_variable applied_cv_;
  uint64_t applied_count_ = 0;
  train::ControlResult applied_result_;
  ros::CallbackQueue control_queue_;
  // env ros: a blocked sim wait gives up (SimUnavailable) after this steady-clock time, so a lost sim costs
  // one slice of the single-threaded spinner, not the node's responsiveness.
  std::atomic<int64_t> sim_wait_deadline_ns_{0};
  train::PolicyController controller_;
  ros::Publisher status_pub_;
  ros::Publisher episode_pub_;
  std::vector<ros::ServiceServer> services_;
  ros::SteadyTimer train_timer_;
  ros::SteadyTimer status_timer_;
  ros::SteadyTimer progress_timer_;

  // Last: started once everything it serves exists, stopped first.
  std::unique_ptr<ros::AsyncSpinner> control_spinner_;
};

}  // namespace snake_rl::bridge
