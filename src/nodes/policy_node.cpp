// Node snake_policy: trains a policy behind services and topics (docs/ROS_API.md).
#include <ros/ros.h>

#include <exception>

#include "snake_rl/ros/exit_signals.h"
#include "snake_rl/ros/policy_node.h"

int main(int argc, char** argv)
{
  // Our own SIGINT/SIGTERM handling: a run in progress is saved before the node goes (roscpp's handler would
  // shut ROS down first, and the sims with it).
  ros::init(argc, argv, "snake_policy", ros::init_options::NoSigintHandler);
  snake_rl::bridge::installExitSignals();
  ros::NodeHandle pnh("~");
  try
  {
    snake_rl::bridge::PolicyNode node(pnh, [] { return snake_rl::bridge::exitRequested(); });
    node.onExit(snake_rl::bridge::spinUntilExit());
    ros::shutdown();
  }
  catch (const std::exception& e)
  {
    // A bad param or a failed autostart: say why and exit non-zero (roslaunch shows it).
    ROS_FATAL_STREAM("snake_policy: " << e.what());
    return 1;
  }
  return 0;
}
