// The position servos' action mapping (env_options.actuation: position), in one place for the env and for
// the deploy node: an action in [-1, 1] asks for an angle over the joint's range.
#pragma once

#include <algorithm>

namespace snake_rl::env
{
/// rad: the joint range's middle + clamp(a, -1, 1) * half its width.
inline double servoTarget(double lower, double upper, double a)
{
  return 0.5 * (lower + upper) + std::clamp(a, -1.0, 1.0) * 0.5 * (upper - lower);
}

/// The inverse, unclamped: an angle beyond the range gives an action beyond [-1, 1].
inline double servoAction(double lower, double upper, double target)
{
  return (target - 0.5 * (lower + upper)) / (0.5 * (upper - lower));
}

}  // namespace snake_rl::env
