// Node snake_policy: trains a policy behind services and topics (docs/ROS_API.md).
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <atomic>
#include <csignal>
#include <exception>

#include "snake_rl/ros/policy_node.h"

namespace
{
// Read by the node's threads too (a signal ends an evaluation in progress): a lock-free atomic, which a signal
// handler may store to.
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

void onSignal(int signal)
{
  g_signal = signal;
}
}  // namespace

int main(int argc, char** argv)
{
  // Our own SIGINT/SIGTERM handling: a run in progress is saved before the node goes (roscpp's handler would
  // shut ROS down first, and the sims with it).
  ros::init(argc, argv, "snake_policy", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  ros::NodeHandle pnh("~");
  try
  {
    snake_rl::bridge::PolicyNode node(pnh, [] { return g_signal.load() != 0; });
    ros::CallbackQueue* queue = ros::getGlobalCallbackQueue();
    while (ros::ok() && g_signal.load() == 0)
      queue->callAvailable(ros::WallDuration(0.05));
    const int signal = g_signal.load();
    node.onExit(signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "ROS shutdown");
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
