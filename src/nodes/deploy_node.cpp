// Node snake_deploy: a trained policy drives a robot from its checkpoint (docs/ROS_API.md).
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <atomic>
#include <csignal>
#include <exception>

#include "snake_rl/ros/deploy_node.h"

namespace
{
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

void onSignal(int signal)
{
  g_signal = signal;
}
}  // namespace

int main(int argc, char** argv)
{
  // Our own SIGINT/SIGTERM handling: the node sends a stop command before ROS goes (roscpp's handler would shut
  // ROS down first, and the robot would keep the last action).
  ros::init(argc, argv, "snake_deploy", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  ros::NodeHandle pnh("~");
  try
  {
    snake_rl::bridge::DeployNode node(pnh);
    ros::CallbackQueue* queue = ros::getGlobalCallbackQueue();
    while (ros::ok() && g_signal.load() == 0)
      queue->callAvailable(ros::WallDuration(0.05));
    const int signal = g_signal.load();
    node.onExit(signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "ROS shutdown");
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
