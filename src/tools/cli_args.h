// Argument parsing shared by the command-line tools (train, evaluate).
#pragma once

#include <cstdint>
#include <string>

#include "snake_rl/common/error.h"

namespace snake_rl::tools
{
/// A non-negative integer flag value; throws InvalidArgument naming the flag.
inline uint64_t parseCount(const std::string& flag, const std::string& text)
{
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
    throw InvalidArgument(flag + " expects a non-negative integer, got '" + text + "'");
  try
  {
    return std::stoull(text);
  }
  catch (const std::exception&)
  {
    throw InvalidArgument(flag + ": '" + text + "' is out of range");
  }
}

}  // namespace snake_rl::tools
