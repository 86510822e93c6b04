// The deploy loop (node snake_deploy): a train::Policy loaded from a checkpoint drives a robot. Each state the robot
// publishes (joint_states and odom of one stamp) becomes the policy's observation, and its action goes out on
// joint_commands: normalized efforts for torque motors (JointGroupEffortController's convention), targets in rad
// for position servos (JointGroupPositionController's). A velocity policy follows cmd_vel, a goal policy goal and
// RViz's 2D Nav Goal. Params, services and topics are documented in docs/ROS_API.md.
//
// Threads: every callback runs on the global queue, one at a time; all of them are short (one policy step at most).
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <Eigen/Core>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "snake_rl/GetStatus.h"
#include "snake_rl/StepInfo.h"
#include "snake_rl/TrainingStatus.h"
#include "snake_rl/ros/conversions.h"
#include "snake_rl/train/policy.h"

namespace snake_rl::bridge
{
struct DeployNodeConfig
{
  std::string checkpoint;             // the policy to run (required)
  std::string sim_ns = "swimmer";     // the robot namespace: joint_states, odom, step_info, joint_commands
  double sim_connect_timeout = 30.0;  // s to wait for the robot's get_info service at start
  double sim_step_timeout = 5.0;      // s for get_info to answer
  double cmd_timeout = 0.5;           // velocity task: wall s after the last cmd_vel before the snake stops
};

class DeployNode
{
public:
  /// `pnh`: the node's private namespace. Loads ~checkpoint and asks the robot's get_info for its joints, medium
  /// and actuation. Throws ConfigError for a bad param, a robot that does not answer in time, or one the checkpoint
  /// was not trained for (another joint count, medium or actuation).
  explicit DeployNode(const ros::NodeHandle& pnh);
  DeployNode(const DeployNode&) = delete;
  DeployNode& operator=(const DeployNode&) = delete;

  static DeployNodeConfig readConfig(const ros::NodeHandle& pnh);

  /// The node is going: publishes one stop command (zero effort; servos hold the last pose seen), so a robot
  /// is not left running on the last action.
  void onExit(const std::string& why);
  uint64_t commandsSent() const { return commands_sent_; }

private:
  bool getStatusService(snake_rl::GetStatus::Request& req, snake_rl::GetStatus::Response& res);
  void statusTimerCallback(const ros::SteadyTimerEvent& event);
  TrainingStatus status() const;
  void jointStateCallback(const sensor_msgs::JointState::ConstPtr& msg);
  void odomCallback(const nav_msgs::Odometry::ConstPtr& msg);
  void stepInfoCallback(const StepInfo::ConstPtr& msg);
  /// Velocity task: the operator's (linear.x, angular.z), clamped to the trained range.
  void cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg);
  /// Goal task: a target pose in any frame tf knows, taken as a 2-D point in the robot's world frame.
  void goalCallback(const geometry_msgs::PoseStamped::ConstPtr& msg);
  /// Whether the policy drives now; false: stopped (no command yet, a stale one, a goal reached).
  bool commandActive();
  /// Once a joint_states and an odom with the same new stamp are in, act on their state.
  void actIfPaired();
  /// The command that stops the robot at joint positions `q` (n): zeros for motors, `q` for servos.
  std::vector<double> stopCommand(const Eigen::VectorXd& q) const;

  ros::NodeHandle pnh_;
  DeployNodeConfig config_;
  std::unique_ptr<train::Policy> policy_;
  bool servo_ = false;               // the policy drives position servos (env_options.actuation position)
  std::vector<double> servo_lower_;  // (n) rad, the robot's joint limits (GetInfo): the servos' ranges
  std::vector<double> servo_upper_;
  std::vector<std::string> joint_names_;
  std::string world_frame_;  // the robot's odom frame: goals are resolved into it
  ros::ServiceServer get_status_;
  ros::Publisher status_pub_;
  ros::SteadyTimer status_timer_;
  ros::Subscriber joint_state_sub_;
  ros::Subscriber odom_sub_;
  ros::Subscriber step_info_sub_;
  ros::Publisher command_pub_;
  sensor_msgs::JointState::ConstPtr last_joint_state_;
  nav_msgs::Odometry::ConstPtr last_odom_;
  StepInfo::ConstPtr last_step_info_;  // null until the robot publishes one (a real robot may not)
  ros::Time last_acted_;
  Eigen::VectorXd last_joints_;  // the joint positions of the last state acted on (empty before)
  std::unique_ptr<StateTracker> tracker_;
  uint64_t commands_sent_ = 0;
  std::chrono::steady_clock::time_point start_;
  // command tasks: what the operator asked for
  ros::Subscriber cmd_vel_sub_;
  ros::Subscriber goal_sub_;
  ros::Subscriber nav_goal_sub_;
  ros::Publisher active_goal_pub_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  bool has_command_ = false;
  std::chrono::steady_clock::time_point last_command_;
  bool warned_clamp_ = false;
  bool stopped_ = true;  // a stop command was sent last (logged on each change)
};

}  // namespace snake_rl::bridge
