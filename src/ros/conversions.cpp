// Messages <-> core types for the swimmer: joint_states, odom, tf and the generalized coordinates.
#include "snake_rl/ros/conversions.h"

#include <cmath>

#include "snake_rl/common/error.h"

namespace snake_rl::bridge
{
geometry_msgs::Quaternion yawToQuaternion(double yaw)
{
  geometry_msgs::Quaternion q;
  q.w = std::cos(0.5 * yaw);
  q.x = 0.0;
  q.y = 0.0;
  q.z = std::sin(0.5 * yaw);
  return q;
}

double yawFromQuaternion(const geometry_msgs::Quaternion& q, double hint)
{
  // For a rotation about z only; the general yaw formula reduces to this when x = y = 0.
  const double yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
  return yaw + 2.0 * M_PI * std::round((hint - yaw) / (2.0 * M_PI));
}

sensor_msgs::JointState toJointState(const sim::SimState& state, const std::vector<std::string>& joint_names)
{
  sensor_msgs::JointState msg;
  msg.header.stamp = toRosTime(state.stamp_ns);
  msg.name = joint_names;
  msg.position = toStdVector(state.joint_position);
  msg.velocity = toStdVector(state.joint_velocity);
  msg.effort = toStdVector(state.joint_effort);
  return msg;
}

nav_msgs::Odometry toOdometry(const sim::SimState& state, const std::string& world_frame, const std::string& head_frame)
{
  nav_msgs::Odometry msg;
  msg.header.stamp = toRosTime(state.stamp_ns);
  msg.header.frame_id = world_frame;
  msg.child_frame_id = head_frame;
  msg.pose.pose.position.x = state.base_pose[0];
  msg.pose.pose.position.y = state.base_pose[1];
  msg.pose.pose.position.z = state.base_height;
  msg.pose.pose.orientation = yawToQuaternion(state.base_pose[2]);
  msg.twist.twist.linear.x = state.base_velocity[0];
  msg.twist.twist.linear.y = state.base_velocity[1];
  msg.twist.twist.linear.z = state.base_vertical_velocity;
  msg.twist.twist.angular.z = state.base_velocity[2];
  return msg;
}

geometry_msgs::TransformStamped toTransform(const sim::SimState& state, const std::string& world_frame,
                                            const std::string& head_frame)
{
  geometry_msgs::TransformStamped msg;
  msg.header.stamp = toRosTime(state.stamp_ns);
  msg.header.frame_id = world_frame;
  msg.child_frame_id = head_frame;
  msg.transform.translation.x = state.base_pose[0];
  msg.transform.translation.y = state.base_pose[1];
  msg.transform.translation.z = state.base_height;
  msg.transform.rotation = yawToQuaternion(state.base_pose[2]);
  return msg;
}

visualization_msgs::Marker groundMarker(const std::string& world_frame)
{
  visualization_msgs::Marker msg;
  msg.header.frame_id = world_frame;  // stamp 0: the latest transform, as for anything fixed in the world
  msg.ns = "ground";
  msg.id = 0;
  msg.type = visualization_msgs::Marker::CUBE;
  msg.action = visualization_msgs::Marker::ADD;
  constexpr double kThickness = 0.01;  // m, below z = 0 so the capsules rest on its top
  msg.pose.position.z = -0.5 * kThickness;
  msg.pose.orientation.w = 1.0;
  msg.scale.x = 40.0;
  msg.scale.y = 40.0;
  msg.scale.z = kThickness;
  msg.color.r = 0.55F;
  msg.color.g = 0.5F;
  msg.color.b = 0.4F;
  msg.color.a = 1.0F;
  msg.frame_locked = false;
  return msg;
}

GeneralizedCoordinates fromMessages(const sensor_msgs::JointState& joint_state, const nav_msgs::Odometry& odom,
                                    const std::vector<std::string>& joint_names, double yaw_hint)
{
  const size_t n = joint_names.size();
  // Index of each URDF joint in the message.
  std::vector<size_t> index(n);
  for (size_t i = 0; i < n; ++i)
  {
    if (joint_state.name.empty())
    {
      index[i] = i;
      continue;
    }
    size_t j = 0;
    while (j < joint_state.name.size() && joint_state.name[j] != joint_names[i])
      ++j;
    if (j == joint_state.name.size())
      throw InvalidArgument("joint_states has no joint '" + joint_names[i] + "'");
    index[i] = j;
  }
  const size_t needed = joint_state.name.empty() ? n : joint_state.name.size();
  if (joint_state.position.size() != needed || joint_state.velocity.size() != needed)
    throw InvalidArgument("joint_states has " + std::to_string(joint_state.position.size()) + " positions and " +
                          std::to_string(joint_state.velocity.size()) + " velocities, expected " +
                          std::to_string(needed));

  GeneralizedCoordinates q;
  q.qpos.resize(static_cast<Eigen::Index>(n + 3));
  q.qvel.resize(static_cast<Eigen::Index>(n + 3));
  q.qpos[0] = odom.pose.pose.position.x;
  q.qpos[1] = odom.pose.pose.position.y;
  q.qpos[2] = yawFromQuaternion(odom.pose.pose.orientation, yaw_hint);
  q.qvel[0] = odom.twist.twist.linear.x;
  q.qvel[1] = odom.twist.twist.linear.y;
  q.qvel[2] = odom.twist.twist.angular.z;
  for (size_t i = 0; i < n; ++i)
  {
    q.qpos[static_cast<Eigen::Index>(i + 3)] = joint_state.position[index[i]];
    q.qvel[static_cast<Eigen::Index>(i + 3)] = joint_state.velocity[index[i]];
  }
  return q;
}

}  // namespace snake_rl::bridge
