// Node snake_policy: trains (and later deploys) a policy behind services and topics (docs/ROS_API.md).
#include <ros/ros.h>

#include <exception>

#include "snake_rl/ros/policy_node.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "snake_policy");
  ros::NodeHandle pnh("~");
  try
  {
    snake_rl::ros::PolicyNode node(pnh);
    ros::spin();
  }
  catch (const std::exception& e)
  {
    // A bad param or a failed autostart: say why and exit non-zero (roslaunch shows it).
    ROS_FATAL_STREAM("snake_policy: " << e.what());
    return 1;
  }
  return 0;
}
