// Reading a node's private params: an unset param keeps the default, a param of the wrong type is an error.
#pragma once

#include <ros/node_handle.h>

#include <string>

#include "snake_rl/common/error.h"

namespace snake_rl::bridge
{
/// Keeps `value` (the default) when the param is unset; a param of the wrong type is an error, not a silent
/// fallback to the default. Throws ConfigError naming ~name and `type_name`.
template <typename T>
void readParam(const ros::NodeHandle& pnh, const std::string& name, T& value, const char* type_name)
{
  if (!pnh.hasParam(name))
    return;
  if (!pnh.getParam(name, value))
    throw ConfigError("~" + name + " must be " + type_name);
}

}  // namespace snake_rl::bridge
