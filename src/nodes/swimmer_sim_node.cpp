// Node swimmer_sim: the MuJoCo swimmer behind topics, tf and services (docs/ROS_API.md).
#include <ros/ros.h>

#include <exception>

#include "snake_rl/ros/swimmer_sim.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "swimmer_sim");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  try
  {
    snake_rl::bridge::SwimmerSim sim(nh, pnh);
    ros::spin();
  }
  catch (const std::exception& e)
  {
    // A bad param or URDF: say why and exit non-zero (roslaunch shows it; respawn retries).
    ROS_FATAL_STREAM("swimmer_sim: " << e.what());
    return 1;
  }
  return 0;
}
