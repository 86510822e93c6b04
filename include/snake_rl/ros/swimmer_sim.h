// The ROS face of the swimmer simulator (node swimmer_sim): reads the params once, owns the publishers,
// the command subscriber, the services and the realtime timer; every callback converts messages and
// delegates to sim::SwimmerSimCore. The topics, services and params are documented in docs/ROS_API.md.
#pragma once

#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/SetBool.h>
#include <tf2_ros/transform_broadcaster.h>

#include <memory>
#include <string>
#include <vector>

#include "snake_rl/GetInfo.h"
#include "snake_rl/LoadState.h"
#include "snake_rl/Reset.h"
#include "snake_rl/SaveState.h"
#include "snake_rl/SetFluid.h"
#include "snake_rl/Step.h"
#include "snake_rl/StepCommand.h"
#include "snake_rl/StepInfo.h"
#include "snake_rl/sim/swimmer_sim_core.h"

namespace snake_rl::bridge
{
class SwimmerSim
{
public:
  /// `nh`: the robot namespace (topics), `pnh`: the node's private namespace (params, services). Throws
  /// ConfigError for a bad param and ModelError for a bad URDF; the node turns them into ROS_FATAL + exit 1.
  SwimmerSim(const ros::NodeHandle& nh, const ros::NodeHandle& pnh);

  /// Reads the private params with their defaults; ConfigError names a param of the wrong type or value.
  static sim::SimConfig readConfig(const ros::NodeHandle& nh, const ros::NodeHandle& pnh);

  const sim::SwimmerSimCore& core() const { return core_; }

private:
  /// At most one warning per second per kind, saying how many were held back.
  struct Throttle
  {
    double last = -1e300;
    uint64_t suppressed = 0;
  };

  void commandCallback(const std_msgs::Float64MultiArray::ConstPtr& msg);
  /// step_command: one lockstep step, answered with a StepInfo that echoes its seq.
  void stepCommandCallback(const snake_rl::StepCommand::ConstPtr& msg);
  /// Lockstep: one step with `effort`, then its StepInfo (the new state, or a refusal), echoing `seq`.
  void stepAndAnswer(const std::vector<double>& effort, uint64_t seq);
  void timerCallback(const ros::SteadyTimerEvent& event);

  bool stepService(snake_rl::Step::Request& req, snake_rl::Step::Response& res);
  bool resetService(snake_rl::Reset::Request& req, snake_rl::Reset::Response& res);
  bool getInfoService(snake_rl::GetInfo::Request& req, snake_rl::GetInfo::Response& res);
  bool setFluidService(snake_rl::SetFluid::Request& req, snake_rl::SetFluid::Response& res);
  bool setPausedService(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res);
  bool saveStateService(snake_rl::SaveState::Request& req, snake_rl::SaveState::Response& res);
  bool loadStateService(snake_rl::LoadState::Request& req, snake_rl::LoadState::Response& res);

  /// Publishes the current state (joint_states, odom, tf, /clock) and its StepInfo; returns the messages so a
  /// service reply carries exactly what was published. `outcome` is null for a reset; `seq` is echoed.
  void publishState(const sim::StepOutcome* outcome, const std::string& message, sensor_msgs::JointState* joint_state,
                    nav_msgs::Odometry* odom, std::vector<double>* observation, uint64_t seq = 0);
  /// The StepInfo answering a command that changed nothing (status Rejected or Ignored), echoing `seq`.
  void publishRefusal(sim::StepStatus status, const std::string& message, uint64_t seq = 0);
  /// Logs what the counters say happened since `before`: a rejected or clamped command, a divergence, an ignored
  /// command; `message` is the core's explanation.
  void report(const sim::SimCounters& before, const std::string& message);
  /// ROS_WARN (or ROS_INFO), throttled by wall time.
  void logThrottled(Throttle& throttle, const std::string& text, bool warning = true);
  void restartSchedule();

  ros::NodeHandle nh_;
  ros::NodeHandle pnh_;
  sim::SwimmerSimCore core_;
  std::vector<std::string> joint_names_;
  std::string world_frame_;
  std::string head_frame_;

  ros::Publisher joint_states_pub_;
  ros::Publisher odom_pub_;
  ros::Publisher step_info_pub_;
  ros::Publisher clock_pub_;
  ros::Publisher ground_pub_;  // medium ground: the plane as a latched Marker
  // lockstep: /clock goes out at most every clock_period_ s of wall time (and at every reset), always with the
  // latest time: a /clock per step would cost every node that follows it a message per step.
  double clock_period_ = 0.01;
  double last_clock_wall_ = -1e300;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  ros::Subscriber command_sub_;
  ros::Subscriber step_command_sub_;
  std::vector<ros::ServiceServer> services_;

  // realtime: the timer fires every control period of wall time / realtime_factor; the schedule counts the
  // periods due since `schedule_origin_` so late callbacks catch up instead of slowing the sim down.
  ros::SteadyTimer timer_;
  double wall_period_ = 0.0;
  double schedule_origin_ = 0.0;
  uint64_t periods_done_ = 0;
  bool timed_out_ = true;  // the held command has expired: zero effort (logged once per expiry)

  Throttle rejected_throttle_;
  Throttle clamped_throttle_;
  Throttle ignored_throttle_;
  Throttle other_throttle_;
};

}  // namespace snake_rl::bridge
