// Node snake_deploy: a trained policy drives a robot from its checkpoint (docs/ROS_API.md).
#include <ros/ros.h>

#include <exception>

#include "snake_rl/ros/deploy_node.h"
#include "snake_rl/ros/exit_signals.h"

int main(int argc, char** argv)
{
  // Our own SIGINT/SIGTERM handling: the node sends a stop command before ROS goes (roscpp's handler would shut
  // ROS down first, and the robot would keep the last action).
  ros::init(argc, argv, "snake_deploy", ros::init_options::NoSigintHandler);
  snake_rl::bridge::installExitSignals();
  ros::NodeHandle pnh("~");
  try
  {
    snake_rl::bridge::DeployNode node(pnh);
    node.onExit(snake_rl::bridge::spinUntilExit());
    // Time for the stop command to leave: publish() only queues it for the connections' threads.
    ros::WallDuration(0.2).sleep();
    ros::shutdown();
  }
  catch (const std::exception& e)
  {
    // A bad param, a robot that does not answer, a checkpoint it cannot run: say why and exit non-zero.
    ROS_FATAL_STREAM("snake_deploy: " << e.what());
    return 1;
  }
  return 0;
}
