// What a node's main shares: SIGINT and SIGTERM recorded instead of roscpp's handler (ros::init with
// ros::init_options::NoSigintHandler), so the node can finish its work (save a run, send a stop) before ROS goes.
#pragma once

#include <string>

namespace snake_rl::bridge
{
/// Installs handlers for SIGINT and SIGTERM that record the signal.
void installExitSignals();
/// Whether a signal came (safe from any thread).
bool exitRequested();
/// Serves the global callback queue until a signal comes or ROS shuts down; returns why: "SIGINT", "SIGTERM" or
/// "ROS shutdown".
std::string spinUntilExit();

}  // namespace snake_rl::bridge
