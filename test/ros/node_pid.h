// The pid and host of a running ROS node, from the master and its own XML-RPC server (what `rosnode info`
// shows), so a rostest can crash it with SIGKILL as a real failure would (rosnode kill shuts it down cleanly
// instead), or check which address it serves on.
#pragma once

#include <ros/master.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <string>

namespace snake_rl_test
{
/// The host in `node`'s XML-RPC URI as the master has it (the ROS_IP or ROS_HOSTNAME it was started with, or
/// its host name); "" if the master does not know the node.
inline std::string nodeHost(const std::string& node)
{
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = node;
  if (!ros::master::execute("lookupNode", args, result, payload, false))
    return "";
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(static_cast<std::string>(payload), host, port))
    return "";
  return host;
}

/// The pid of `node` (e.g. "/swimmer/swimmer_sim"); -1 while no live node of that name answers.
inline int nodePid(const std::string& node)
{
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = node;
  if (!ros::master::execute("lookupNode", args, result, payload, false))
    return -1;
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(static_cast<std::string>(payload), host, port))
    return -1;
  XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
  XmlRpc::XmlRpcValue pid_args, pid_result;
  pid_args[0] = ros::this_node::getName();
  if (!client.execute("getPid", pid_args, pid_result) || pid_result.getType() != XmlRpc::XmlRpcValue::TypeArray ||
      static_cast<int>(pid_result[0]) != 1)
    return -1;
  return static_cast<int>(pid_result[2]);
}
}  // namespace snake_rl_test
