// SwimmerSim: params, topics, services and the realtime timer around sim::SwimmerSimCore.
#include "snake_rl/ros/swimmer_sim.h"

#include <ros/package.h>
#include <rosgraph_msgs/Clock.h>

#include <cmath>
#include <limits>

#include "snake_rl/common/error.h"
#include "snake_rl/ros/conversions.h"

namespace snake_rl::bridge
{
namespace
{
// Realtime: at most this many control periods are simulated in one timer callback to catch up; a longer
// stall (a debugger, a swapped-out process) is skipped rather than replayed at full speed.
constexpr uint64_t kMaxCatchUp = 10;

template <typename T>
const char* typeName();
template <>
const char* typeName<double>()
{
  return "a number";
}
template <>
const char* typeName<int>()
{
  return "an integer";
}
template <>
const char* typeName<bool>()
{
  return "a boolean";
}
template <>
const char* typeName<std::string>()
{
  return "a string";
}

/// Keeps `value` (the default) when the param is unset; a param of the wrong type is an error, not a silent
/// fallback to the default.
template <typename T>
void readParam(const ros::NodeHandle& pnh, const std::string& name, T& value)
{
  if (!pnh.hasParam(name))
    return;
  if (!pnh.getParam(name, value))
    throw ConfigError("~" + name + " must be " + typeName<T>());
}
/// Reads every task field that is set as a private param of the same name.
struct TaskParamReader
{
  const ros::NodeHandle& pnh;
  template <typename T>
  void operator()(const char* name, T& field, const char* /*doc*/)
  {
    readParam(pnh, name, field);
  }
};
}  // namespace

sim::SimConfig SwimmerSim::readConfig(const ros::NodeHandle& nh, const ros::NodeHandle& pnh)
{
  sim::SimConfig c;
  readParam(pnh, "model", c.model);
  if (!pnh.hasParam("model"))
  {
    const std::string share = ros::package::getPath("snake_rl");
    if (share.empty())
      throw ConfigError("~model is not set and the package snake_rl is not on ROS_PACKAGE_PATH to default it");
    c.model = share + "/urdf/swimmer3.urdf";
  }
  readParam(pnh, "timestep", c.swimmer.timestep);
  readParam(pnh, "integrator", c.swimmer.integrator);
  readParam(pnh, "frame_skip", c.swimmer.frame_skip);
  readParam(pnh, "viscosity", c.swimmer.viscosity);
  readParam(pnh, "density", c.swimmer.density);
  std::string mode = toString(c.mode);
  readParam(pnh, "mode", mode);
  c.mode = sim::parseSimMode(mode);
  readParam(pnh, "realtime_factor", c.realtime_factor);
  readParam(pnh, "command_timeout", c.command_timeout);
  readParam(pnh, "reset_noise_scale", c.swimmer.reset_noise_scale);
  int seed = 0;
  readParam(pnh, "seed", seed);
  if (seed < 0)
    throw ConfigError("~seed must be >= 0, got " + std::to_string(seed));
  c.swimmer.seed = static_cast<uint64_t>(seed);
  readParam(pnh, "max_episode_steps", c.swimmer.max_episode_steps);
  TaskParamReader task_params{pnh};
  env::visitTaskFields(c.swimmer, task_params);
  readParam(pnh, "publish_tf", c.publish_tf);
  bool use_sim_time = false;
  readParam(nh, "/use_sim_time", use_sim_time);
  c.publish_clock = use_sim_time;
  readParam(pnh, "publish_clock", c.publish_clock);
  readParam(pnh, "world_frame", c.world_frame);
  readParam(pnh, "frame_prefix", c.frame_prefix);
  validate(c);
  return c;
}

SwimmerSim::SwimmerSim(const ros::NodeHandle& nh, const ros::NodeHandle& pnh)
  : nh_(nh), pnh_(pnh), core_(readConfig(nh, pnh))
{
  const sim::SimConfig& c = core_.config();
  joint_names_ = core_.swimmer().jointNames();
  world_frame_ = c.world_frame;
  head_frame_ = core_.headFrame();
  const bool lockstep = c.mode == sim::SimMode::Lockstep;

  joint_states_pub_ = nh_.advertise<sensor_msgs::JointState>("joint_states", 100);
  odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 100);
  // Latched: a client that connects late learns the current state and stamp at once (the lockstep protocol).
  step_info_pub_ = nh_.advertise<snake_rl::StepInfo>("step_info", 100, true);
  if (c.publish_clock)
  {
    clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 1, true);
    double rate = 1.0 / clock_period_;
    if (pnh_.getParam("clock_rate", rate) && !(rate > 0.0))
      throw ConfigError("~clock_rate must be positive (Hz), got " + std::to_string(rate));
    clock_period_ = 1.0 / rate;
  }
  if (c.publish_tf)
    tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
  if (c.swimmer.medium == "ground")
  {
    // The plane the snake lies on, for RViz (a Marker display on this topic); latched, it never changes.
    ground_pub_ = nh_.advertise<visualization_msgs::Marker>("ground", 1, true);
    ground_pub_.publish(groundMarker(world_frame_));
  }

  // Lockstep must answer every command, so none may be dropped; realtime only cares about the latest.
  command_sub_ = nh_.subscribe("joint_commands", lockstep ? 100 : 1, &SwimmerSim::commandCallback, this,
                               ros::TransportHints().tcpNoDelay());
  // The lockstep protocol's own command: the answer echoes its seq. A realtime sim answers it with IGNORED.
  step_command_sub_ =
      nh_.subscribe("step_command", 100, &SwimmerSim::stepCommandCallback, this, ros::TransportHints().tcpNoDelay());
  services_.push_back(pnh_.advertiseService("step", &SwimmerSim::stepService, this));
  services_.push_back(pnh_.advertiseService("reset", &SwimmerSim::resetService, this));
  services_.push_back(pnh_.advertiseService("get_info", &SwimmerSim::getInfoService, this));
  services_.push_back(pnh_.advertiseService("set_fluid", &SwimmerSim::setFluidService, this));
  services_.push_back(pnh_.advertiseService("set_paused", &SwimmerSim::setPausedService, this));
  services_.push_back(pnh_.advertiseService("save_state", &SwimmerSim::saveStateService, this));
  services_.push_back(pnh_.advertiseService("load_state", &SwimmerSim::loadStateService, this));

  publishState(nullptr, "initial state", nullptr, nullptr, nullptr);
  if (!lockstep)
  {
    wall_period_ = core_.controlPeriod() / c.realtime_factor;
    restartSchedule();
    timer_ = nh_.createSteadyTimer(ros::WallDuration(wall_period_), &SwimmerSim::timerCallback, this);
  }
  ROS_INFO_STREAM("swimmer_sim: " << toString(c.mode) << ", model " << c.model << ", " << joint_names_.size()
                                  << " joints, control period " << core_.controlPeriod() << " s"
                                  << (lockstep ? "" : ", realtime factor " + std::to_string(c.realtime_factor)));
}

void SwimmerSim::commandCallback(const std_msgs::Float64MultiArray::ConstPtr& msg)
{
  const sim::SimCounters before = core_.counters();
  // Efforts for motors, position targets (rad) for servos: ros_control's group controllers' conventions.
  const std::vector<double> action = core_.jointCommandToAction(msg->data);
  if (core_.config().mode == sim::SimMode::Realtime)
  {
    const sim::CommandCheck check = core_.holdCommand(action, ros::SteadyTime::now().toSec());
    report(before, check.valid ? "" : "rejected: " + check.error);
    if (!check.valid)
      publishRefusal(sim::StepStatus::Rejected, "rejected: " + check.error);
    return;
  }
  stepAndAnswer(action, 0);
}

void SwimmerSim::stepCommandCallback(const snake_rl::StepCommand::ConstPtr& msg)
{
  stepAndAnswer(msg->effort, msg->seq);
}

void SwimmerSim::stepAndAnswer(const std::vector<double>& effort, uint64_t seq)
{
  const sim::SimCounters before = core_.counters();
  const sim::StepOutcome outcome = core_.step(effort, 1, true);  // refused (Ignored) in realtime mode
  report(before, outcome.message);
  if (outcome.accepted())
    publishState(&outcome, outcome.message, nullptr, nullptr, nullptr, seq);
  else
    publishRefusal(outcome.status, outcome.message, seq);
}

void SwimmerSim::timerCallback(const ros::SteadyTimerEvent& /*event*/)
{
  const double now = ros::SteadyTime::now().toSec();
  const auto due = static_cast<uint64_t>(std::floor((now - schedule_origin_) / wall_period_));
  uint64_t done = 0;
  for (; periods_done_ < due && done < kMaxCatchUp; ++periods_done_, ++done)
  {
    const sim::SimCounters before = core_.counters();
    bool timed_out = false;
    const sim::StepOutcome outcome = core_.stepHeld(now, &timed_out);
    if (timed_out && !timed_out_)
      ROS_INFO_STREAM("swimmer_sim: no command for " << core_.config().command_timeout << " s, applying zero effort");
    timed_out_ = timed_out;
    report(before, outcome.message);
    if (outcome.accepted())
      publishState(&outcome, outcome.message, nullptr, nullptr, nullptr);
  }
  if (periods_done_ < due)
  {
    logThrottled(other_throttle_, "swimmer_sim: realtime fell " + std::to_string(due - periods_done_) +
                                      " control periods behind; skipping them");
    periods_done_ = due;
  }
}

bool SwimmerSim::stepService(snake_rl::Step::Request& req, snake_rl::Step::Response& res)
{
  const sim::SimCounters before = core_.counters();
  const sim::StepOutcome outcome = core_.step(req.command, req.steps, false);
  report(before, outcome.message);
  res.success = outcome.accepted();
  res.message = outcome.message;
  if (outcome.accepted())
  {
    publishState(&outcome, outcome.message, &res.joint_state, &res.odom, &res.observation);
  }
  else
  {
    // Nothing changed: answer the current state, unpublished.
    const sim::SimState s = core_.state();
    res.joint_state = toJointState(s, joint_names_);
    res.odom = toOdometry(s, world_frame_, head_frame_);
    res.observation = toStdVector(s.observation);
  }
  res.reward = outcome.reward;
  res.terminated = outcome.terminated;
  res.truncated = outcome.truncated;
  res.sim_time = core_.simTime();
  res.episode = core_.episode();
  res.episode_step = static_cast<uint32_t>(core_.swimmer().stepCount());
  res.steps_taken = static_cast<uint32_t>(outcome.steps_taken);
  return true;
}

bool SwimmerSim::resetService(snake_rl::Reset::Request& req, snake_rl::Reset::Response& res)
{
  std::optional<uint64_t> seed;
  if (req.seed >= 0)
    seed = static_cast<uint64_t>(req.seed);
  core_.reset(seed);
  res.success = true;
  res.message = "episode " + std::to_string(core_.episode()) +
                (seed ? " (seed " + std::to_string(*seed) + ")" : " (RNG stream continued)");
  res.episode = core_.episode();
  publishState(nullptr, "reset: " + res.message, &res.joint_state, &res.odom, &res.observation);
  return true;
}

bool SwimmerSim::getInfoService(snake_rl::GetInfo::Request& /*req*/, snake_rl::GetInfo::Response& res)
{
  const sim::SimConfig& c = core_.config();
  const sim::SimCounters& n = core_.counters();
  res.joint_names = joint_names_;
  res.lower_limits = toStdVector(core_.swimmer().jointLower());
  res.upper_limits = toStdVector(core_.swimmer().jointUpper());
  res.action_dim = static_cast<uint32_t>(core_.actionDim());
  res.observation_dim = static_cast<uint32_t>(core_.observationDim());
  res.control_period = core_.controlPeriod();
  res.model = c.model;
  res.mode = toString(c.mode);
  res.timestep = c.swimmer.timestep;
  res.frame_skip = static_cast<uint32_t>(c.swimmer.frame_skip);
  res.max_episode_steps = static_cast<uint32_t>(c.swimmer.max_episode_steps);
  const bool ground = c.swimmer.medium == "ground";  // no fluid at all
  res.medium = c.swimmer.medium;
  res.actuation = c.swimmer.actuation;
  res.viscosity = ground ? 0.0 : c.swimmer.viscosity;
  res.density = ground ? 0.0 : c.swimmer.density;
  res.task = core_.swimmer().task().name();
  res.world_frame = world_frame_;
  res.head_frame = head_frame_;
  res.paused = core_.paused();
  res.episode = core_.episode();
  res.sim_time = core_.simTime();
  res.steps = n.steps;
  res.rejected_commands = n.rejected;
  res.clamped_commands = n.clamped;
  res.ignored_commands = n.ignored;
  res.divergences = n.divergences;
  return true;
}

bool SwimmerSim::setFluidService(snake_rl::SetFluid::Request& req, snake_rl::SetFluid::Response& res)
{
  try
  {
    core_.setFluid(req.viscosity, req.density);
    res.success = true;
    res.message = "viscosity " + std::to_string(req.viscosity) + ", density " + std::to_string(req.density);
  }
  catch (const InvalidArgument& e)
  {
    res.success = false;
    res.message = e.what();
  }
  return true;
}

bool SwimmerSim::setPausedService(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res)
{
  const bool was_paused = core_.paused();
  core_.setPaused(req.data);
  if (core_.config().mode == sim::SimMode::Realtime && was_paused != req.data)
  {
    if (req.data)
    {
      timer_.stop();
    }
    else
    {
      // Resume from now on: the paused wall time is not owed to the simulation.
      restartSchedule();
      timer_.start();
    }
  }
  res.success = true;
  res.message = std::string(req.data ? "paused" : "running") + (was_paused == req.data ? " (unchanged)" : "");
  return true;
}

bool SwimmerSim::saveStateService(snake_rl::SaveState::Request& /*req*/, snake_rl::SaveState::Response& res)
{
  const std::string bytes = core_.saveState();
  res.state.assign(bytes.begin(), bytes.end());
  res.success = true;
  res.message = std::to_string(bytes.size()) + " bytes";
  res.episode = core_.episode();
  res.episode_step = static_cast<uint32_t>(core_.swimmer().stepCount());
  return true;
}

bool SwimmerSim::loadStateService(snake_rl::LoadState::Request& req, snake_rl::LoadState::Response& res)
{
  try
  {
    core_.loadState(std::string(req.state.begin(), req.state.end()));
  }
  catch (const Error& e)
  {
    res.success = false;
    res.message = e.what();
    return true;
  }
  res.success = true;
  res.episode = core_.episode();
  res.episode_step = static_cast<uint32_t>(core_.swimmer().stepCount());
  res.message =
      "state loaded as episode " + std::to_string(res.episode) + " at step " + std::to_string(res.episode_step);
  sensor_msgs::JointState js;
  publishState(nullptr, "load_state: " + res.message, &js, nullptr, &res.observation);
  res.stamp = js.header.stamp;
  return true;
}

void SwimmerSim::publishState(const sim::StepOutcome* outcome, const std::string& message,
                              sensor_msgs::JointState* joint_state, nav_msgs::Odometry* odom,
                              std::vector<double>* observation, uint64_t seq)
{
  const sim::SimState s = core_.state();
  sensor_msgs::JointState js = toJointState(s, joint_names_);
  nav_msgs::Odometry od = toOdometry(s, world_frame_, head_frame_);
  joint_states_pub_.publish(js);
  odom_pub_.publish(od);
  if (tf_broadcaster_)
    tf_broadcaster_->sendTransform(toTransform(s, world_frame_, head_frame_));
  const double wall = ros::SteadyTime::now().toSec();
  if (clock_pub_ &&
      (outcome == nullptr || core_.config().mode != sim::SimMode::Lockstep || wall - last_clock_wall_ >= clock_period_))
  {
    last_clock_wall_ = wall;
    rosgraph_msgs::Clock clock;
    clock.clock = js.header.stamp;
    clock_pub_.publish(clock);
  }

  // Last, so a client that waits for step_info finds the other two already on their way.
  snake_rl::StepInfo info;
  info.header.stamp = js.header.stamp;
  info.seq = seq;
  info.status = snake_rl::StepInfo::STEPPED;
  info.accepted = true;
  info.message = message;
  info.episode = s.episode;
  info.episode_step = static_cast<uint32_t>(s.episode_step);
  info.observation = toStdVector(s.observation);
  if (outcome)
  {
    info.reward = outcome->reward;
    info.terminated = outcome->terminated;
    info.truncated = outcome->truncated;
    info.diverged = outcome->diverged;
    info.reset = outcome->reset;
    if (outcome->terminated || outcome->truncated)
      info.final_observation = toStdVector(outcome->final_observation);
  }
  else
  {
    info.reset = true;
  }
  step_info_pub_.publish(info);

  if (joint_state)
    *joint_state = std::move(js);
  if (odom)
    *odom = std::move(od);
  if (observation)
    *observation = std::move(info.observation);
}

void SwimmerSim::publishRefusal(sim::StepStatus status, const std::string& message, uint64_t seq)
{
  static_assert(static_cast<uint8_t>(sim::StepStatus::Rejected) == snake_rl::StepInfo::REJECTED &&
                    static_cast<uint8_t>(sim::StepStatus::Ignored) == snake_rl::StepInfo::IGNORED &&
                    static_cast<uint8_t>(sim::StepStatus::Stepped) == snake_rl::StepInfo::STEPPED,
                "StepStatus mirrors StepInfo's status constants");
  const sim::SimState s = core_.state();
  snake_rl::StepInfo info;
  info.header.stamp = toRosTime(s.stamp_ns);
  info.seq = seq;
  info.status = static_cast<uint8_t>(status);
  info.accepted = false;
  info.message = message;
  info.episode = s.episode;
  info.episode_step = static_cast<uint32_t>(s.episode_step);
  info.observation = toStdVector(s.observation);
  step_info_pub_.publish(info);
}

void SwimmerSim::report(const sim::SimCounters& before, const std::string& message)
{
  const sim::SimCounters& now = core_.counters();
  if (now.rejected != before.rejected)
    logThrottled(rejected_throttle_,
                 "swimmer_sim: command " + message + " (" + std::to_string(now.rejected) + " rejected so far)");
  else if (now.clamped != before.clamped)
    logThrottled(clamped_throttle_, "swimmer_sim: command efforts outside [-1, 1] clamped (" +
                                        std::to_string(now.clamped) + " clamped commands so far)");
  if (now.divergences != before.divergences)
    ROS_WARN_STREAM("swimmer_sim: the physics diverged; episode truncated (" << now.divergences
                                                                             << " divergences so far)");
  if (now.ignored != before.ignored)
    logThrottled(ignored_throttle_, "swimmer_sim: command " + message, false);
}

void SwimmerSim::logThrottled(Throttle& throttle, const std::string& text, bool warning)
{
  // Wall time, not ros::Time: with use_sim_time the clock is ours and may stand still between commands.
  const double now = ros::WallTime::now().toSec();
  if (now - throttle.last < 1.0)
  {
    ++throttle.suppressed;
    return;
  }
  const std::string line = throttle.suppressed > 0
                               ? text + " [" + std::to_string(throttle.suppressed) + " similar messages suppressed]"
                               : text;
  if (warning)
    ROS_WARN_STREAM(line);
  else
    ROS_INFO_STREAM(line);
  throttle.last = now;
  throttle.suppressed = 0;
}

void SwimmerSim::restartSchedule()
{
  schedule_origin_ = ros::SteadyTime::now().toSec();
  periods_done_ = 0;
}

}  // namespace snake_rl::bridge
