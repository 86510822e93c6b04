// SIGINT / SIGTERM for the nodes' mains.
#include "snake_rl/ros/exit_signals.h"

#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <atomic>
#include <csignal>

namespace snake_rl::bridge
{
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

void installExitSignals()
{
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
}

bool exitRequested()
{
  return g_signal.load() != 0;
}

std::string spinUntilExit()
{
  ros::CallbackQueue* queue = ros::getGlobalCallbackQueue();
  while (ros::ok() && g_signal.load() == 0)
    queue->callAvailable(ros::WallDuration(0.05));
  const int signal = g_signal.load();
  return signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "ROS shutdown";
}

}  // namespace snake_rl::bridge
