// DiscretizeAction wrapper.
#include "snake_rl/env/discretize_action.h"

#include <limits>
#include <string>

#include "snake_rl/common/serialization.h"

namespace snake_rl::env
{
namespace
{
const char* const kTag = "DiscretizeAction";

Space discreteSpace(const Space& inner, int bins)
{
  if (inner.isDiscrete())
    throw InvalidArgument("DiscretizeAction: the inner action space is already discrete");
  if (bins < 2)
    throw InvalidArgument("DiscretizeAction: bins must be >= 2, got " + std::to_string(bins));
  if (!inner.low.allFinite() || !inner.high.allFinite())
    throw InvalidArgument("DiscretizeAction: the inner action space has infinite bounds");
  long long n = 1;
  for (int d = 0; d < inner.dim(); ++d)
  {
    n *= bins;
    if (n > std::numeric_limits<int>::max())
      throw InvalidArgument("DiscretizeAction: " + std::to_string(bins) + "^" + std::to_string(inner.dim()) +
                            " actions do not fit an int");
  }
  return Space::discrete(static_cast<int>(n));
}
}  // namespace

DiscretizeAction::DiscretizeAction(EnvPtr inner, int bins)
  : Wrapper(std::move(inner)),
    bins_(bins),
    action_space_(discreteSpace(inner_->actionSpace(), bins)),
    low_(inner_->actionSpace().low),
    high_(inner_->actionSpace().high)
{
}

Eigen::VectorXd DiscretizeAction::toContinuous(int index) const
{
  if (index < 0 || index >= action_space_.n)
    throw InvalidArgument("DiscretizeAction::toContinuous: index " + std::to_string(index) + " is not in [0, " +
                          std::to_string(action_space_.n) + ")");
  const Eigen::Index dim = low_.size();
  Eigen::VectorXd a(dim);
  int rest = index;
  for (Eigen::Index d = dim - 1; d >= 0; --d)
  {
    const int k = rest % bins_;
    rest /= bins_;
    // The top bin is set to `high` itself: k (high - low) / (bins - 1) may round a hair off it.
    a[d] = k == bins_ - 1 ? high_[d] : low_[d] + k * (high_[d] - low_[d]) / (bins_ - 1);
  }
  return a;
}

StepResult DiscretizeAction::step(const Eigen::VectorXd& action)
{
  if (!action_space_.contains(action))  // builds the message only when there is something to report
    checkAction(action_space_, action, "DiscretizeAction(" + name() + ")::step");
  return inner_->step(toContinuous(static_cast<int>(action[0])));
}

void DiscretizeAction::saveState(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.write<int32_t>(bins_);
  inner_->saveState(out);
}

void DiscretizeAction::loadState(BinaryReader& in)
{
  in.expectTag(kTag);
  const auto bins = in.read<int32_t>();
  if (bins != bins_)
    in.fail("DiscretizeAction: saved with " + std::to_string(bins) + " bins, this wrapper has " +
            std::to_string(bins_));
  inner_->loadState(in);
}

}  // namespace snake_rl::env
