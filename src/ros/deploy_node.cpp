// DeployNode: a checkpoint's policy on a robot's topics (joint_states + odom in, joint_commands out).
#include "snake_rl/ros/deploy_node.h"

#include <std_msgs/Float64MultiArray.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>

#include "snake_rl/GetInfo.h"
#include "snake_rl/common/error.h"
#include "snake_rl/env/goal_task.h"
#include "snake_rl/env/servo.h"
#include "snake_rl/env/task.h"
#include "snake_rl/ros/params.h"
#include "snake_rl/ros/ros_swimmer_env.h"
#include "snake_rl/ros/service_call.h"
#include "snake_rl/train/policy_controller.h"

namespace snake_rl::bridge
{
DeployNodeConfig DeployNode::readConfig(const ros::NodeHandle& pnh)
{
  DeployNodeConfig c;
  readParam(pnh, "checkpoint", c.checkpoint, "a string (a checkpoint file)");
  readParam(pnh, "sim_ns", c.sim_ns, "a string");
  readParam(pnh, "sim_connect_timeout", c.sim_connect_timeout, "a number (s)");
  readParam(pnh, "sim_step_timeout", c.sim_step_timeout, "a number (s)");
  readParam(pnh, "cmd_timeout", c.cmd_timeout, "a number (s)");
  if (!std::filesystem::is_regular_file(c.checkpoint))
    throw ConfigError("~checkpoint must be an existing checkpoint file, got '" + c.checkpoint + "'");
  const auto positive = [](double s) { return std::isfinite(s) && s > 0.0; };
  if (!positive(c.sim_connect_timeout) || !positive(c.sim_step_timeout))
    throw ConfigError("~sim_connect_timeout and ~sim_step_timeout must be finite and > 0 s");
  if (!positive(c.cmd_timeout))
    throw ConfigError("~cmd_timeout must be finite and > 0 s, got " + std::to_string(c.cmd_timeout));
  return c;
}

DeployNode::DeployNode(const ros::NodeHandle& pnh) : pnh_(pnh), config_(readConfig(pnh))
{
  // The joints in command order come from the robot itself, so any URDF its sim was given works.
  const std::string get_info = "/" + config_.sim_ns + "/" + RosSwimmerEnvOptions().sim_node + "/get_info";
  if (!ros::service::waitForService(get_info, ros::Duration(config_.sim_connect_timeout)))
    throw ConfigError(get_info + " did not come up within " + std::to_string(config_.sim_connect_timeout) +
                      " s (~sim_connect_timeout)");
  snake_rl::GetInfo info;
  ros::NodeHandle nh;
  const CallResult called = callWithin(nh, get_info, info, config_.sim_step_timeout);
  if (called != CallResult::Answered)
    throw ConfigError(get_info + (called == CallResult::TimedOut
                                      ? " did not answer within " + std::to_string(config_.sim_step_timeout) +
                                            " s (~sim_step_timeout)"
                                      : std::string(" failed")));
  joint_names_ = info.response.joint_names;
  if (joint_names_.empty() || info.response.action_dim != joint_names_.size())
    throw ConfigError(get_info + " describes " + std::to_string(joint_names_.size()) + " joints and " +
                      std::to_string(info.response.action_dim) + " actions");
  // The checkpoint's own task, with its params, rebuilds the observation the policy was trained on; the sim's own
  // ~task does not matter here.
  policy_ = std::make_unique<train::Policy>(config_.checkpoint, static_cast<int>(joint_names_.size()));
  const env::SwimmerParams& trained = policy_->swimmerParams();
  // Servos take position targets (rad) on joint_commands, motors normalized efforts: the robot must drive its
  // joints as the policy was trained to, or every command would mean something else.
  servo_ = trained.actuation == "position";
  if (info.response.medium != trained.medium)
    throw ConfigError("the sim's medium is " + info.response.medium + ", the checkpoint's policy learned in " +
                      trained.medium + " (env_options.medium): launch the sim with ~medium " + trained.medium);
  if (info.response.actuation != trained.actuation)
    throw ConfigError("the sim's actuation is " + info.response.actuation +
                      ", the checkpoint's policy was trained with " + trained.actuation +
                      " (env_options.actuation): launch the sim with ~actuation " + trained.actuation);
  if (servo_)
  {
    if (info.response.lower_limits.size() != joint_names_.size() ||
        info.response.upper_limits.size() != joint_names_.size())
      throw ConfigError(get_info + " gave no joint limits for the servos' targets");
    servo_lower_ = info.response.lower_limits;
    servo_upper_ = info.response.upper_limits;
  }
  tracker_ = std::make_unique<StateTracker>(joint_names_);
  world_frame_ = info.response.world_frame;

  // The operator's commands, in the node's namespace (remappable): cmd_vel for a velocity policy, goal and
  // RViz's 2D Nav Goal for a goal policy. A policy of the forward task needs none and swims at once.
  env::Task& task = policy_->task();
  if (task.name() == "velocity")
  {
    cmd_vel_sub_ = nh.subscribe("cmd_vel", 10, &DeployNode::cmdVelCallback, this);
    task.setCommand(Eigen::Vector2d::Zero());  // held, not drawn; the snake waits for a cmd_vel
    ROS_INFO_STREAM("snake_deploy: velocity policy: send geometry_msgs/Twist on "
                    << cmd_vel_sub_.getTopic() << " (linear.x m/s, angular.z rad/s; "
                    << "stopped after ~cmd_timeout " << config_.cmd_timeout << " s without one)");
  }
  if (task.name() == "goal")
  {
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);
    goal_sub_ = nh.subscribe("goal", 10, &DeployNode::goalCallback, this);
    nav_goal_sub_ = nh.subscribe("/move_base_simple/goal", 10, &DeployNode::goalCallback, this);
    active_goal_pub_ = pnh_.advertise<geometry_msgs::PoseStamped>("active_goal", 1, true);
    ROS_INFO_STREAM("snake_deploy: goal policy: send geometry_msgs/PoseStamped on "
                    << goal_sub_.getTopic() << " or click RViz's 2D Nav Goal (/move_base_simple/goal)");
  }
  stopped_ = task.commandSize() > 0;

  start_ = std::chrono::steady_clock::now();
  status_pub_ = pnh_.advertise<TrainingStatus>("status", 1, true);
  get_status_ = pnh_.advertiseService("get_status", &DeployNode::getStatusService, this);
  status_timer_ = pnh_.createSteadyTimer(ros::WallDuration(1.0), &DeployNode::statusTimerCallback, this);

  ros::NodeHandle robot(config_.sim_ns);
  command_pub_ = robot.advertise<std_msgs::Float64MultiArray>("joint_commands", 1);
  joint_state_sub_ =
      robot.subscribe("joint_states", 10, &DeployNode::jointStateCallback, this, ros::TransportHints().tcpNoDelay());
  odom_sub_ = robot.subscribe("odom", 10, &DeployNode::odomCallback, this, ros::TransportHints().tcpNoDelay());
  // Optional: our sim's step_info says which state starts an episode (a real robot need not publish it).
  step_info_sub_ =
      robot.subscribe("step_info", 10, &DeployNode::stepInfoCallback, this, ros::TransportHints().tcpNoDelay());
  ROS_INFO_STREAM("snake_deploy: deploying " << policy_->spec().algorithm << " (" << task.name() << " task) from "
                                             << config_.checkpoint << " on /" << config_.sim_ns << " ("
                                             << joint_names_.size() << " joints, "
                                             << (servo_ ? "servo targets in rad" : "normalized efforts") << ")");
  status_pub_.publish(status());
}

TrainingStatus DeployNode::status() const
{
  TrainingStatus s;
  s.state = toString(train::PolicyState::Deploying);
  s.run_id = config_.checkpoint;
  s.algorithm = policy_->spec().algorithm;
  s.step = commands_sent_;
  s.elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  s.steps_per_second = s.elapsed > 0.0 ? static_cast<double>(commands_sent_) / s.elapsed : 0.0;
  return s;
}

bool DeployNode::getStatusService(snake_rl::GetStatus::Request& /*req*/, snake_rl::GetStatus::Response& res)
{
  res.status = status();
  return true;
}

void DeployNode::statusTimerCallback(const ros::SteadyTimerEvent& /*event*/)
{
  status_pub_.publish(status());
}

void DeployNode::jointStateCallback(const sensor_msgs::JointState::ConstPtr& msg)
{
  last_joint_state_ = msg;
  actIfPaired();
}

void DeployNode::odomCallback(const nav_msgs::Odometry::ConstPtr& msg)
{
  last_odom_ = msg;
  actIfPaired();
}

void DeployNode::stepInfoCallback(const StepInfo::ConstPtr& msg)
{
  last_step_info_ = msg;
  actIfPaired();
}

std::vector<double> DeployNode::stopCommand(const Eigen::VectorXd& q) const
{
  if (!servo_)
    return std::vector<double>(joint_names_.size(), 0.0);  // zero effort
  return toStdVector(q);                                   // servos hold the pose
}

void DeployNode::actIfPaired()
{
  // joint_states and odom of one state carry the same stamp; act once per state. Once the robot has shown a
  // step_info, wait for the state's own too: it says whether the state starts an episode (the yaw hint).
  if (!last_joint_state_ || !last_odom_ || last_joint_state_->header.stamp != last_odom_->header.stamp ||
      last_odom_->header.stamp == last_acted_)
    return;
  if (last_step_info_ && last_step_info_->header.stamp != last_odom_->header.stamp)
    return;
  last_acted_ = last_odom_->header.stamp;
  try
  {
    const bool episode_start = last_step_info_ && last_step_info_->episode_step == 0;
    const GeneralizedCoordinates q = tracker_->update(*last_joint_state_, *last_odom_, episode_start);
    last_joints_ = q.qpos.tail(static_cast<Eigen::Index>(joint_names_.size()));
    const bool active = commandActive();
    const Eigen::VectorXd& action = policy_->step(q.qpos, q.qvel, episode_start, active);
    if (stopped_ == active)
    {
      stopped_ = !active;
      ROS_INFO_STREAM("snake_deploy: " << (active ? "following the command" : "stopped"));
    }
    std_msgs::Float64MultiArray cmd;
    if (!active)
      cmd.data = stopCommand(last_joints_);
    else if (!servo_)
      cmd.data = toStdVector(action);  // JointGroupEffortController: normalized efforts
    else
    {
      // JointGroupPositionController: the targets the actions ask for, in rad, as the trained servos took them.
      cmd.data.resize(servo_lower_.size());
      for (size_t i = 0; i < cmd.data.size(); ++i)
        cmd.data[i] = env::servoTarget(servo_lower_[i], servo_upper_[i], action[static_cast<Eigen::Index>(i)]);
    }
    command_pub_.publish(cmd);
    ++commands_sent_;
  }
  catch (const std::exception& e)
  {
    ROS_WARN_STREAM_THROTTLE(1.0, "snake_deploy: " << e.what());
  }
}

void DeployNode::onExit(const std::string& why)
{
  // Servos hold the last pose seen; before any state there is no pose to hold, and nothing was sent.
  if (!servo_ || last_joints_.size() > 0)
  {
    std_msgs::Float64MultiArray cmd;
    cmd.data = stopCommand(last_joints_);
    command_pub_.publish(cmd);
  }
  ROS_INFO_STREAM("snake_deploy: " << why << ": stop command sent, " << commands_sent_ << " commands in all");
}

bool DeployNode::commandActive()
{
  const env::Task& task = policy_->task();
  if (task.name() == "velocity")
    return has_command_ && std::chrono::duration<double>(std::chrono::steady_clock::now() - last_command_).count() <=
                               config_.cmd_timeout;
  if (task.name() == "goal")
  {
    const auto* goal = dynamic_cast<const env::GoalTask*>(&task);
    return has_command_ && goal && !goal->reached();
  }
  return true;
}

void DeployNode::cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg)
{
  const Eigen::Vector2d command(msg->linear.x, msg->angular.z);
  if (!command.allFinite())
  {
    ROS_WARN_STREAM_THROTTLE(1.0, "snake_deploy: cmd_vel ignored: linear.x " << msg->linear.x << ", angular.z "
                                                                             << msg->angular.z << " (not finite)");
    return;
  }
  const bool clamped = policy_->task().setCommand(command);
  if (clamped && !warned_clamp_)
  {
    const Eigen::Vector2d c = policy_->task().command();
    ROS_WARN_STREAM("snake_deploy: cmd_vel (" << command[0] << " m/s, " << command[1]
                                              << " rad/s) lies outside the trained range; clamped to (" << c[0] << ", "
                                              << c[1] << "). Said once; later commands are clamped too.");
    warned_clamp_ = true;
  }
  has_command_ = true;
  last_command_ = std::chrono::steady_clock::now();
}

void DeployNode::goalCallback(const geometry_msgs::PoseStamped::ConstPtr& msg)
{
  geometry_msgs::PoseStamped goal = *msg;
  // Only the position counts; an orientation left all zero (a hand-typed goal) is republished as the identity,
  // which RViz can draw.
  auto& o = goal.pose.orientation;
  if (o.x * o.x + o.y * o.y + o.z * o.z + o.w * o.w < 1e-12)
    o.w = 1.0;
  const std::string frame = goal.header.frame_id.empty() ? world_frame_ : goal.header.frame_id;
  if (frame != world_frame_)
  {
    try
    {
      // The latest transform: a clicked goal is a place, not a moment.
      const geometry_msgs::TransformStamped t =
          tf_buffer_->lookupTransform(world_frame_, frame, ros::Time(0), ros::Duration(0.2));
      const auto& r = t.transform.rotation;
      const Eigen::Quaterniond q = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized();
      const Eigen::Vector3d p =
          q * Eigen::Vector3d(goal.pose.position.x, goal.pose.position.y, goal.pose.position.z) +
          Eigen::Vector3d(t.transform.translation.x, t.transform.translation.y, t.transform.translation.z);
      goal.pose.position.x = p.x();
      goal.pose.position.y = p.y();
      goal.pose.position.z = p.z();
      const Eigen::Quaterniond w = q * Eigen::Quaterniond(o.w, o.x, o.y, o.z);
      goal.pose.orientation.w = w.w();
      goal.pose.orientation.x = w.x();
      goal.pose.orientation.y = w.y();
      goal.pose.orientation.z = w.z();
    }
    catch (const tf2::TransformException& e)
    {
      ROS_WARN_STREAM("snake_deploy: goal ignored: no transform from " << frame << " to " << world_frame_ << ": "
                                                                       << e.what());
      return;
    }
  }
  const Eigen::Vector2d target(goal.pose.position.x, goal.pose.position.y);
  if (!target.allFinite())
  {
    ROS_WARN("snake_deploy: goal ignored: its position is not finite");
    return;
  }
  policy_->task().setCommand(target);
  has_command_ = true;
  goal.header.frame_id = world_frame_;
  goal.header.stamp = ros::Time::now();
  active_goal_pub_.publish(goal);
  ROS_INFO_STREAM("snake_deploy: new goal (" << target[0] << ", " << target[1] << ") in " << world_frame_);
}

}  // namespace snake_rl::bridge
