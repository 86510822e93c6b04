// PolicyNode: params, services, ~status / ~episode and the training timer around train::PolicyController.
#include "snake_rl/ros/policy_node.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "snake_rl/common/error.h"
#include "snake_rl/env/task.h"
#include "snake_rl/ros/conversions.h"
#include "snake_rl/ros/params.h"
#include "snake_rl/ros/ros_swimmer_env.h"
#include "snake_rl/ros/service_call.h"
#include "snake_rl/train/config.h"

namespace snake_rl::bridge
{
namespace
{
/// A count that may exceed XmlRpc's 32-bit int: an integer, or a whole number written as a double (1e7).
void readCount(const ros::NodeHandle& pnh, const std::string& name, uint64_t& value)
{
  if (!pnh.hasParam(name))
    return;
  int i = 0;
  double d = 0.0;
  if (pnh.getParam(name, i) && i >= 0)
    value = static_cast<uint64_t>(i);
  else if (pnh.getParam(name, d) && d >= 0.0 && std::floor(d) == d && d < 1.8e19)
    value = static_cast<uint64_t>(d);
  else
    throw ConfigError("~" + name + " must be a whole number >= 0");
}

/// $ROS_HOME/snake_rl/runs, else ~/.ros/snake_rl/runs (where roslaunch keeps its logs too).
std::string defaultRunDir()
{
  if (const char* ros_home = std::getenv("ROS_HOME"); ros_home && *ros_home)
    return std::string(ros_home) + "/snake_rl/runs";
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.ros/snake_rl/runs";
}
/// ", tracking_rmse_speed 0.03, ..." for a task with measures, else empty.
std::string taskMeasures(const env::TaskMetrics& t)
{
  std::ostringstream out;
  if (t.task == "velocity")
    out << ", tracking_rmse_speed " << t.trackingRmseSpeed() << " m/s, tracking_rmse_yaw_rate "
        << t.trackingRmseYawRate() << " rad/s";
  if (t.task == "goal")
    out << ", success_rate " << t.successRate() << ", mean_time_to_goal " << t.meanTimeToGoal() << " s";
  return out.str();
}

/// Reads the task fields a sim node has as private params (the others keep their defaults, as in the sim).
struct SimParamReader
{
  ros::NodeHandle pnh;
  std::string error;
  template <typename T>
  void operator()(const char* key, T& field, const char* /*doc*/)
  {
    if (pnh.hasParam(key) && !pnh.getParam(key, field))
      error += (error.empty() ? "" : ", ") + std::string(key) + " of the wrong type";
  }
};

}  // namespace

PolicyNodeConfig PolicyNode::readConfig(const ros::NodeHandle& pnh)
{
  PolicyNodeConfig c;
  train::ControllerOptions& o = c.controller;
  readParam(pnh, "algorithm", o.algorithm, "a string");
  readParam(pnh, "config", o.config_path, "a string (a YAML file path)");
  readParam(pnh, "env", o.env, "a string");
  readParam(pnh, "task", o.task, "a string (an env name or a URDF path)");
  readParam(pnh, "run_dir", o.run_dir_root, "a string");
  if (o.run_dir_root.empty())
    o.run_dir_root = defaultRunDir();
  readCount(pnh, "total_steps", o.total_steps);
  int seed = 0;
  readParam(pnh, "seed", seed, "an integer");
  if (seed < 0)
    throw ConfigError("~seed must be >= 0, got " + std::to_string(seed));
  o.seed = seed;
  // The node only trains; ~mode stays accepted for launch files that say so.
  std::string mode = "train";
  readParam(pnh, "mode", mode, "a string");
  if (mode != "train")
    throw ConfigError("~mode " + mode +
                      ": snake_policy trains; a trained policy is deployed by snake_deploy "
                      "(rosrun snake_rl snake_deploy _checkpoint:=FILE, or deploy.launch)");
  readParam(pnh, "checkpoint", c.checkpoint, "a string");
  readParam(pnh, "config_overrides", c.config_text, "a string (YAML)");
  readParam(pnh, "autostart", c.autostart, "a boolean");
  readParam(pnh, "exit_when_done", c.exit_when_done, "a boolean");
  readParam(pnh, "slice", c.slice, "a number");
  readParam(pnh, "progress_every", c.progress_every, "a number (s)");
  readParam(pnh, "sim_ns", c.sim_ns, "a string");
  readParam(pnh, "sim_connect_timeout", c.sim_connect_timeout, "a number (s)");
  readParam(pnh, "sim_step_timeout", c.sim_step_timeout, "a number (s)");
  // env ros drives as many sims as were launched: one unless ~num_envs says otherwise, whatever the config says.
  int num_envs = o.env == "ros" ? 1 : 0;
  readParam(pnh, "num_envs", num_envs, "an integer");
  if (num_envs < 0 || num_envs > 256)
    throw ConfigError("~num_envs must be in [0, 256] (0: the config's trainer.num_envs), got " +
                      std::to_string(num_envs));
  o.num_envs = num_envs;

  if (o.env != "inprocess" && o.env != "ros")
    throw ConfigError("~env must be inprocess or ros, got '" + o.env + "'");
  if (o.env == "ros" && o.num_envs == 0)
    throw ConfigError("~num_envs must be >= 1 with ~env ros (one per launched sim)");
  if (!(c.sim_connect_timeout > 0.0) || !(c.sim_step_timeout > 0.0))
    throw ConfigError("~sim_connect_timeout and ~sim_step_timeout must be positive");
  if (!(c.slice > 0.0 && c.slice <= 10.0))
    throw ConfigError("~slice must be in (0, 10] s");
  if (!(c.progress_every >= 0.0 && c.progress_every <= 3600.0))
    throw ConfigError("~progress_every must be in [0, 3600] s (0: no progress lines)");
  return c;
}

TrainingStatus PolicyNode::toMessage(const train::PolicyStatus& s)
{
  TrainingStatus m;
  m.run_id = s.run_id;
  m.state = s.state;
  m.algorithm = s.algorithm;
  m.step = s.step;
  m.total_steps = s.total_steps;
  m.episode = s.episode;
  m.last_return = s.last_return;
  m.mean_return_100 = s.mean_return_100;
  m.steps_per_second = s.steps_per_second;
  m.elapsed = s.elapsed;
  m.loss_names = s.loss_names;
  m.loss_values = s.loss_values;
  return m;
}

PolicyNode::PolicyNode(const ros::NodeHandle& pnh, std::function<bool()> exit_requested)
  : pnh_(pnh), config_(readConfig(pnh)), exit_requested_(std::move(exit_requested)), controller_(config_.controller)
{
  controller_.setAbortPredicate([this] { return exit_requested_ && exit_requested_(); });
  status_pub_ = pnh_.advertise<TrainingStatus>("status", 1, true);
  episode_pub_ = pnh_.advertise<EpisodeStats>("episode", 100);
  controller_.on_episode = [this](const train::EpisodeRecord& rec)
  {
    EpisodeStats m;
    m.episode = rec.episode;
    m.step = rec.step;
    m.episode_return = rec.episode_return;
    m.length = static_cast<uint32_t>(rec.length);
    episode_pub_.publish(m);
  };
  controller_.on_done = [this](const train::RunSummary& s) { onDone(s); };
  if (config_.controller.env == "ros")
    controller_.setEnvFactory([this](const train::RunConfig& c, int i) { return makeRosEnv(c, i); });

  // The worker's services on the global queue, the control services and the ~status timer on control_queue_.
  ros::NodeHandle control_nh(pnh_);
  control_nh.setCallbackQueue(&control_queue_);
  services_.push_back(pnh_.advertiseService("start", &PolicyNode::startService, this));
  services_.push_back(control_nh.advertiseService("pause", &PolicyNode::pauseService, this));
  services_.push_back(pnh_.advertiseService("resume", &PolicyNode::resumeService, this));
  services_.push_back(control_nh.advertiseService("stop", &PolicyNode::stopService, this));
  services_.push_back(pnh_.advertiseService("save_checkpoint", &PolicyNode::saveCheckpointService, this));
  services_.push_back(pnh_.advertiseService("load_checkpoint", &PolicyNode::loadCheckpointService, this));
  services_.push_back(pnh_.advertiseService("evaluate", &PolicyNode::evaluateService, this));
  services_.push_back(control_nh.advertiseService("get_status", &PolicyNode::getStatusService, this));

  // Back-to-back slices: each callback trains for at most `slice` seconds, then the spinner serves what queued.
  train_timer_ = pnh_.createSteadyTimer(ros::WallDuration(0.001), &PolicyNode::trainTimerCallback, this);
  status_timer_ = control_nh.createSteadyTimer(ros::WallDuration(1.0), &PolicyNode::statusTimerCallback, this);
  // Two threads: get_status answers while the other carries out a stop (its checkpoint save).
  control_spinner_ = std::make_unique<ros::AsyncSpinner>(2, &control_queue_);
  if (config_.progress_every > 0.0)
    progress_timer_ =
        pnh_.createSteadyTimer(ros::WallDuration(config_.progress_every), &PolicyNode::progressTimerCallback, this);

  ROS_INFO_STREAM("snake_policy: algorithm " << config_.controller.algorithm << ", env " << config_.controller.env
                                             << ", runs in " << config_.controller.run_dir_root);
  control_spinner_->start();
  if (config_.autostart)
  {
    const auto lock = lockForWork("the autostart");
    train::StartRequest r;
    r.algorithm = config_.checkpoint.empty() ? config_.controller.algorithm : "";
    r.config_text = config_.config_text;
    r.resume_checkpoint = config_.checkpoint;
    allowSimWait(config_.sim_connect_timeout + 1.0);
    const train::ControlResult result = controller_.start(r);
    logResult("autostart", result);
    if (!result.success)
      throw ConfigError("autostart failed: " + result.message);
  }
  status_pub_.publish(toMessage(controller_.status()));
}

PolicyNode::~PolicyNode()
{
  // Before any member it serves goes.
  control_spinner_->stop();
}

std::unique_lock<std::timed_mutex> PolicyNode::lockForWork(const char* what)
{
  std::unique_lock<std::timed_mutex> lock(worker_mutex_);
  if (!control_waiting_)
    applyRequestLocked();
  busy_ = what;
  return lock;
}

void PolicyNode::applyRequestLocked()
{
  const train::PolicyController::Request request = controller_.pendingRequest();
  if (request == train::PolicyController::Request::None)
    return;
  busy_ = request == train::PolicyController::Request::Stop ? "a stop (its checkpoint save)" : "a pause";
  // A stop saves the run: env ros talks to its sims then (~save_state).
  allowSimWait(config_.sim_step_timeout);
  const train::ControlResult result = controller_.applyPendingRequest();
  logResult(request == train::PolicyController::Request::Stop ? "stop" : "pause", result);
  {
    const std::lock_guard<std::mutex> applied(applied_mutex_);
    applied_result_ = result;
    ++applied_count_;
  }
  applied_cv_.notify_all();
}

train::ControlResult PolicyNode::handStopToWorker(std::unique_lock<std::timed_mutex>& lock)
{
  std::unique_lock<std::mutex> applied(applied_mutex_);
  const uint64_t before = applied_count_;
  // control_waiting_ is false: the worker's next timer tick (1 ms) takes the stop.
  lock.unlock();
  if (applied_cv_.wait_for(applied, kStopResultWait, [&] { return applied_count_ != before; }))
    return applied_result_;
  train::ControlResult result{true,
                              "stop requested: the run's checkpoint is being saved (get_status says stopping "
                              "until the run is idle)"};
  logResult("stop", result);
  return result;
}

train::ControlResult PolicyNode::carryOutRequest(const std::string& what)
{
  std::unique_lock<std::timed_mutex> lock(worker_mutex_, std::defer_lock);
  // A pause lets an evaluation finish: no use waiting for it.
  const bool locked = what == "pause" && controller_.state() == train::PolicyState::Evaluating
                          ? lock.try_lock()
                          : lock.try_lock_for(kControlWait);
  control_waiting_ = false;
  if (!locked)
  {
    // The worker is inside a call that does not end at an env step (a checkpoint save or load, a start, an agent
    // update): it carries the request out as that call returns.
    train::ControlResult result{true, what + " requested: " + busy_.load() +
                                          " in progress ends first (get_status says " +
                                          (what == "stop" ? "stopping" : "pausing") + " until then)"};
    logResult(what, result);
    return result;
  }
  const train::PolicyController::Request request = controller_.pendingRequest();
  if (request == train::PolicyController::Request::None)
  {
    // Carried out meanwhile by the worker (lockForWork) or by the other control thread.
    return {true, what + ": done, the run is " + controller_.status().state + " now"};
  }
  if (request == train::PolicyController::Request::Stop)
    return handStopToWorker(lock);
  // A pause: it sets the state only, no sim is asked.
  train::ControlResult result = controller_.applyPendingRequest();
  logResult("pause", result);
  return result;
}

void PolicyNode::logResult(const std::string& what, const train::ControlResult& result) const
{
  if (result.success)
    ROS_INFO_STREAM("snake_policy: " << what << ": " << result.message);
  else
    ROS_WARN_STREAM("snake_policy: " << what << " refused: " << result.message);
}

bool PolicyNode::startService(snake_rl::StartTraining::Request& req, snake_rl::StartTraining::Response& res)
{
  train::StartRequest r;
  r.algorithm = req.algorithm;
  r.config_text = req.config;
  r.total_steps = req.total_steps;
  r.seed = req.seed;
  r.resume_checkpoint = req.resume_checkpoint;
  const auto lock = lockForWork("a start");
  allowSimWait(config_.sim_connect_timeout + 1.0);
  const train::ControlResult result = controller_.start(r);
  logResult("start", result);
  res.success = result.success;
  res.message = result.message;
  if (result.success)
  {
    res.run_id = controller_.runId();
    res.run_dir = controller_.runDir();
  }
  return true;
}

bool PolicyNode::pauseService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  // The control thread: never waits longer than kControlWait for the worker.
  answerControlRequest(
      "pause", [this] { return controller_.requestPause(); }, res);
  return true;
}

bool PolicyNode::resumeService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  const auto lock = lockForWork("a resume");
  const train::ControlResult result = controller_.resume();
  logResult("resume", result);
  res.success = result.success;
  res.message = result.message;
  return true;
}

bool PolicyNode::stopService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res)
{
  // The control thread: the request aborts the worker's slice or evaluation, then the stop (its checkpoint save)
  // runs here if the worker let go within kControlWait.
  answerControlRequest(
      "stop", [this] { return controller_.requestStop(); }, res);
  return true;
}

void PolicyNode::answerControlRequest(const std::string& what, const std::function<train::ControlResult()>& request,
                                      std_srvs::Trigger::Response& res)
{
  // Before the request: a worker that sees it pending leaves it to this thread (trainTimerCallback, lockForWork).
  control_waiting_ = true;
  train::ControlResult result = request();
  if (result.success)
  {
    result = carryOutRequest(what);
  }
  else
  {
    control_waiting_ = false;
    logResult(what, result);
  }
  res.success = result.success;
  res.message = result.message;
}

bool PolicyNode::saveCheckpointService(snake_rl::SaveCheckpoint::Request& req, snake_rl::SaveCheckpoint::Response& res)
{
  std::string path;
  const auto lock = lockForWork("a checkpoint save");
  // env ros: saving or loading a run's state talks to its sims (~save_state, ~load_state); let those calls
  // wait for a sim as long as a step may.
  allowSimWait(config_.sim_step_timeout);
  const train::ControlResult result = controller_.saveCheckpoint(req.name, &path);
  logResult("save_checkpoint", result);
  res.success = result.success;
  res.message = result.message;
  res.path = path;
  return true;
}

bool PolicyNode::loadCheckpointService(snake_rl::LoadCheckpoint::Request& req, snake_rl::LoadCheckpoint::Response& res)
{
  const auto lock = lockForWork("a checkpoint load");
  // env ros: saving or loading a run's state talks to its sims (~save_state, ~load_state); let those calls
  // wait for a sim as long as a step may.
  allowSimWait(config_.sim_step_timeout);
  const train::ControlResult result = controller_.loadCheckpoint(req.path);
  logResult("load_checkpoint", result);
  res.success = result.success;
  res.message = result.message;
  return true;
}

bool PolicyNode::evaluateService(snake_rl::Evaluate::Request& req, snake_rl::Evaluate::Response& res)
{
  train::EvalResult r;
  const auto lock = lockForWork("an evaluation");
  const train::ControlResult result =
      controller_.evaluate(req.episodes > 10000 ? -1 : static_cast<int>(req.episodes), req.deterministic, &r);
  logResult("evaluate", result);
  res.success = result.success;
  res.message = result.message;
  if (result.success)
  {
    res.mean_return = r.mean_return;
    res.std_return = r.std_return;
    res.returns = r.returns;
    res.lengths.assign(r.lengths.begin(), r.lengths.end());
    res.task = r.task.task;
    res.tracking_rmse_speed = r.task.trackingRmseSpeed();
    res.tracking_rmse_yaw_rate = r.task.trackingRmseYawRate();
    res.success_rate = r.task.successRate();
    res.mean_time_to_goal = r.task.meanTimeToGoal();
  }
  return true;
}

bool PolicyNode::getStatusService(snake_rl::GetStatus::Request&, snake_rl::GetStatus::Response& res)
{
  res.status = toMessage(controller_.status());
  return true;
}

void PolicyNode::trainTimerCallback(const ros::SteadyTimerEvent&)
{
  if (controller_.pendingRequest() != train::PolicyController::Request::None)
  {
    // A control thread carries it out, or gave up waiting and left it to the worker.
    if (!control_waiting_)
    {
      const std::lock_guard<std::timed_mutex> lock(worker_mutex_);
      applyRequestLocked();
    }
    return;
  }
  if (controller_.state() != train::PolicyState::Training && controller_.state() != train::PolicyState::WaitingForSim)
    return;
  const auto lock = lockForWork("a training slice");
  const train::PolicyState before = controller_.state();  // a request carried out by lockForWork may have changed it
  if (before != train::PolicyState::Training && before != train::PolicyState::WaitingForSim)
    return;
  // A lost sim may hold a step or reset about this long before the env gives up and the spinner runs again.
  allowSimWait(std::max(config_.slice, 0.25));
  const train::ControlResult result = controller_.stepFor(1000000, config_.slice);
  if (!result.success)
    ROS_ERROR_STREAM("snake_policy: " << result.message);
  const train::PolicyState after = controller_.state();
  if (after == train::PolicyState::WaitingForSim && before != train::PolicyState::WaitingForSim)
    ROS_WARN_STREAM("snake_policy: " << result.message << "; the episode in flight is dropped, retrying");
  else if (before == train::PolicyState::WaitingForSim && after == train::PolicyState::Training)
    ROS_INFO_STREAM("snake_policy: the simulator is back, training resumes at step " << controller_.status().step);
}

void PolicyNode::allowSimWait(double seconds)
{
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  sim_wait_deadline_ns_.store(
      std::chrono::duration_cast<std::chrono::nanoseconds>(deadline.time_since_epoch()).count());
}

env::EnvPtr PolicyNode::makeRosEnv(const train::RunConfig& config, int index)
{
  const int n = config.trainer.num_envs;
  const std::string ns = n == 1 ? config_.sim_ns : config_.sim_ns + "_" + std::to_string(index);
  RosSwimmerEnvOptions o;
  o.connect_timeout = config_.sim_connect_timeout;
  o.step_timeout = config_.sim_step_timeout;
  o.should_abort = [this]
  {
    const auto now = std::chrono::steady_clock::now().time_since_epoch();
    return ros::isShuttingDown() || (exit_requested_ && exit_requested_()) ||
           std::chrono::duration_cast<std::chrono::nanoseconds>(now).count() > sim_wait_deadline_ns_.load();
  };
  o.on_wait_for_sim = [ns](bool waiting)
  {
    if (waiting)
      ROS_WARN_STREAM_THROTTLE(5.0, "snake_policy: waiting for the simulator " << ns);
  };
  auto env = std::make_unique<RosSwimmerEnv>(ns, o);
  // Training runs on the sim's physics, evaluation on the run's in-process copy: they must be the same.
  const SimDescription& d = env->description();
  const env::SwimmerParams& p = config.env_options.swimmer;
  const int max_steps =
      config.env_options.max_episode_steps < 0 ? p.max_episode_steps : config.env_options.max_episode_steps;
  // The ground has no fluid: its sim reports viscosity and density 0 whatever the config's nominal values.
  const bool ground = p.medium == "ground";
  const double viscosity = ground ? 0.0 : p.viscosity;
  const double density = ground ? 0.0 : p.density;
  if (d.timestep != p.timestep || d.frame_skip != p.frame_skip || d.viscosity != viscosity || d.density != density ||
      d.max_episode_steps != max_steps)
  {
    std::ostringstream m;
    m << "the sim " << ns << " runs timestep " << d.timestep << ", frame_skip " << d.frame_skip << ", viscosity "
      << d.viscosity << ", density " << d.density << ", max_episode_steps " << d.max_episode_steps
      << "; the run's config says " << p.timestep << ", " << p.frame_skip << ", " << viscosity << ", " << density
      << ", " << max_steps << " (env_options): launch the sim with the run's physics";
    throw ConfigError(m.str());
  }
  // The task too: its name from the sim, its fields from the sim's params (unset: the defaults, as the sim has them).
  if (d.task != p.task)
    throw ConfigError("the sim " + ns + " runs the " + d.task + " task; the run's config says " + p.task +
                      " (env_options.task): launch the sim with the run's task");
  env::SwimmerParams sim_params;
  SimParamReader reader{ros::NodeHandle(ns + "/" + o.sim_node), {}};
  env::visitTaskFields(sim_params, reader);
  std::map<std::string, std::string> sim_text = env::taskFieldText(sim_params);
  const std::map<std::string, std::string> run_text = env::taskFieldText(p);
  std::string differences = reader.error;
  for (const auto& [key, value] : run_text)
    if (sim_text[key] != value)
      differences += (differences.empty() ? "" : ", ") + key + " " + sim_text[key] + " (the run: " + value + ")";
  if (!differences.empty())
    throw ConfigError("the sim " + ns + " runs its task with " + differences +
                      " (env_options): launch the sim with the run's task params");
  return env;
}

void PolicyNode::statusTimerCallback(const ros::SteadyTimerEvent&)
{
  status_pub_.publish(toMessage(controller_.status()));
}

void PolicyNode::progressTimerCallback(const ros::SteadyTimerEvent&)
{
  // The CLI's progress line, through rosconsole so roslaunch's screen output shows it.
  const auto lock = lockForWork("a progress line");
  if (controller_.state() == train::PolicyState::Training)
    ROS_INFO_STREAM("snake_policy: " << controller_.progressLine());
}

void PolicyNode::onExit(const std::string& why)
{
  const std::lock_guard<std::timed_mutex> lock(worker_mutex_);
  // env ros: the sims may be going too; a sim that no longer answers is saved as lost (its episode restarts).
  allowSimWait(2.0);
  std::string path;
  const train::ControlResult r = controller_.interrupt(why, &path);
  if (!path.empty())
    ROS_WARN_STREAM("snake_policy: " << why << ": run saved as " << path
                                     << "; continue it with ~start resume_checkpoint:=" << path);
  else if (!r.success)
    ROS_ERROR_STREAM("snake_policy: " << why << ": " << r.message);
}

void PolicyNode::onDone(const train::RunSummary& s)
{
  ROS_INFO_STREAM("snake_policy: run " << s.run_id << " done; final evaluation over " << s.evaluation.returns.size()
                                       << " episodes: mean " << s.evaluation.mean_return << ", std "
                                       << s.evaluation.std_return << taskMeasures(s.evaluation.task));
  ROS_INFO_STREAM("snake_policy: run dir " << s.run_dir);
  ROS_INFO_STREAM("snake_policy: checkpoint " << s.checkpoint);
  ROS_INFO_STREAM("snake_policy: " << controller_.progressLine());
  status_pub_.publish(toMessage(controller_.status()));
  if (config_.exit_when_done)
  {
    ROS_INFO("snake_policy: exit_when_done: shutting down");
    ros::shutdown();
  }
}

}  // namespace snake_rl::bridge
