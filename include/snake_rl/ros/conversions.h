// Conversions between ROS messages and the core's types: the sim node's state -> joint_states, odom and tf,
// and back: joint_states + odom -> the swimmer's generalized coordinates (qpos, qvel), from which a ROS-side
// env computes exactly the observation and reward of SwimmerTask.
#pragma once

#include <Eigen/Core>

#include <geometry_msgs/Quaternion.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/JointState.h>
#include <visualization_msgs/Marker.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "snake_rl/sim/swimmer_sim_core.h"

namespace snake_rl::bridge
{
inline ros::Time toRosTime(uint64_t stamp_ns)
{
  ros::Time t;
  t.fromNSec(stamp_ns);
  return t;
}

inline std::vector<double> toStdVector(const Eigen::VectorXd& v)
{
  return std::vector<double>(v.data(), v.data() + v.size());
}

inline Eigen::VectorXd toEigen(const std::vector<double>& v)
{
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

/// Rotation by `yaw` about z.
geometry_msgs::Quaternion yawToQuaternion(double yaw);

/// The yaw of a rotation about z, on the 2 pi branch nearest to `hint`. A quaternion forgets whole turns,
/// while the swimmer's base hinge (and so its observation) is unwrapped: pass the previous yaw as the hint
/// (|yaw change| < pi per control period is 78 rad/s) or 0 right after a reset (the initial yaw is +-0.1).
double yawFromQuaternion(const geometry_msgs::Quaternion& q, double hint = 0.0);

/// Actuated joints in URDF order: position (rad), velocity (rad/s), applied effort (N m).
sensor_msgs::JointState toJointState(const sim::SimState& state, const std::vector<std::string>& joint_names);

/// The head link's frame in `world_frame`: pose from x, y, yaw; twist in the WORLD frame (not the child
/// frame that REP 105 suggests), because the swimmer's qvel[0..2] are world-frame velocities of the head frame
/// origin and the observation needs them exactly. Covariances are zero: the simulation knows the state.
nav_msgs::Odometry toOdometry(const sim::SimState& state, const std::string& world_frame,
                              const std::string& head_frame);

/// tf world_frame -> head_frame, the same pose as toOdometry.
geometry_msgs::TransformStamped toTransform(const sim::SimState& state, const std::string& world_frame,
                                            const std::string& head_frame);

/// The swimmer's generalized coordinates, SwimmerTask's layout: qpos = x, y, yaw, joints; qvel = vx, vy
/// (world frame), yaw rate, joint rates.
struct GeneralizedCoordinates
{
  Eigen::VectorXd qpos;  // (nu + 3)
  Eigen::VectorXd qvel;  // (nu + 3)
};

/// Rebuilds qpos and qvel from one joint_states + odom pair. Joints are matched by name when the message
/// names them (any order), else taken in URDF order. Throws InvalidArgument for a missing joint or a
/// position/velocity array of the wrong size. Only the yaw is not bit-exact (a few ulp through the quaternion).
/// The ground plane (medium ground) as RViz draws it: a thin 40 m x 40 m slab whose top is z = 0 in `world_frame`.
visualization_msgs::Marker groundMarker(const std::string& world_frame);

GeneralizedCoordinates fromMessages(const sensor_msgs::JointState& joint_state, const nav_msgs::Odometry& odom,
                                    const std::vector<std::string>& joint_names, double yaw_hint = 0.0);

/// Rebuilds the coordinates of one robot's successive states (the deploy node). The base yaw is unwrapped with
/// the previous state's yaw as the hint, which follows a robot that turns continuously; a state that starts
/// an episode (the sim's step_info says episode_step 0) takes the hint 0 instead, because the sim's episode
/// starts near yaw 0 again however far the last one turned.
class StateTracker
{
public:
  explicit StateTracker(std::vector<std::string> joint_names) : joint_names_(std::move(joint_names)) {}
  /// Throws like fromMessages (and then keeps its yaw).
  GeneralizedCoordinates update(const sensor_msgs::JointState& joint_state, const nav_msgs::Odometry& odom,
                                bool episode_start)
  {
    GeneralizedCoordinates q = fromMessages(joint_state, odom, joint_names_, episode_start ? 0.0 : yaw_);
    yaw_ = q.qpos[2];
    return q;
  }
  double yaw() const { return yaw_; }

private:
  std::vector<std::string> joint_names_;
  double yaw_ = 0.0;
};

}  // namespace snake_rl::bridge
