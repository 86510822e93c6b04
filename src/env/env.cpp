// Spaces and the shared action check of the Env interface.
#include "snake_rl/env/env.h"

#include <cmath>

namespace snake_rl::env
{
Space Space::box(Eigen::VectorXd low, Eigen::VectorXd high)
{
  if (low.size() != high.size())
    throw ShapeError("Space::box: low has " + std::to_string(low.size()) + " entries, high has " +
                     std::to_string(high.size()));
  for (Eigen::Index i = 0; i < low.size(); ++i)
    if (std::isnan(low[i]) || std::isnan(high[i]) || low[i] > high[i])
      throw InvalidArgument("Space::box: bad bounds at index " + std::to_string(i));
  Space s;
  s.kind = Kind::Box;
  s.low = std::move(low);
  s.high = std::move(high);
  return s;
}

Space Space::discrete(int n)
{
  if (n <= 0)
    throw InvalidArgument("Space::discrete: n must be positive, got " + std::to_string(n));
  Space s;
  s.kind = Kind::Discrete;
  s.n = n;
  return s;
}

bool Space::contains(const Eigen::VectorXd& x) const
{
  if (x.size() != dim() || !x.allFinite())
    return false;
  if (isDiscrete())
    return x[0] == std::floor(x[0]) && x[0] >= 0 && x[0] < n;
  return ((x.array() >= low.array()) && (x.array() <= high.array())).all();
}

StepResult Env::endStep()
{
  throw InvalidArgument(name() + ": endStep() without a beginStep() that returned true");
}

void checkAction(const Space& space, const Eigen::VectorXd& action, const std::string& who)
{
  if (action.size() != space.dim())
    throw InvalidArgument(who + ": action has " + std::to_string(action.size()) + " entries, expected " +
                          std::to_string(space.dim()));
  for (Eigen::Index i = 0; i < action.size(); ++i)
    if (!std::isfinite(action[i]))
      throw InvalidArgument(who + ": action[" + std::to_string(i) + "] is " + (std::isnan(action[i]) ? "NaN" : "Inf"));
  if (space.isDiscrete())
  {
    const double a = action[0];
    if (a != std::floor(a) || a < 0 || a >= space.n)
      throw InvalidArgument(who + ": discrete action " + std::to_string(a) + " is not an index in [0, " +
                            std::to_string(space.n) + ")");
  }
}

}  // namespace snake_rl::env
