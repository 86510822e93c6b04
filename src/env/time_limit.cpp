// TimeLimit wrapper.
#include "snake_rl/env/time_limit.h"

#include <string>

#include "snake_rl/common/serialization.h"

namespace snake_rl::env
{
namespace
{
const char* const kTag = "TimeLimit";
}

TimeLimit::TimeLimit(EnvPtr inner, int max_steps) : Wrapper(std::move(inner)), max_steps_(max_steps)
{
  if (max_steps <= 0)
    throw InvalidArgument("TimeLimit: max_steps must be positive, got " + std::to_string(max_steps));
}

Eigen::VectorXd TimeLimit::reset(std::optional<uint64_t> seed)
{
  Eigen::VectorXd obs = inner_->reset(seed);
  elapsed_steps_ = 0;
  started_ = true;
  return obs;
}

StepResult TimeLimit::step(const Eigen::VectorXd& action)
{
  if (!started_)
    throw InvalidArgument("TimeLimit(" + name() + ")::step: called before reset()");
  if (elapsed_steps_ >= max_steps_)
    throw InvalidArgument("TimeLimit(" + name() + ")::step: the episode was truncated at step " +
                          std::to_string(max_steps_) + "; call reset() first");
  StepResult result = inner_->step(action);
  ++elapsed_steps_;
  if (elapsed_steps_ >= max_steps_)
    result.truncated = true;
  return result;
}

void TimeLimit::saveState(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.write<int32_t>(max_steps_);
  out.write<int32_t>(elapsed_steps_);
  out.write<uint8_t>(started_);
  inner_->saveState(out);
}

void TimeLimit::loadState(BinaryReader& in)
{
  in.expectTag(kTag);
  const auto max_steps = in.read<int32_t>();
  if (max_steps != max_steps_)
    in.fail("TimeLimit: saved with max_steps " + std::to_string(max_steps) + ", this wrapper has " +
            std::to_string(max_steps_));
  const auto elapsed = in.read<int32_t>();
  const bool started = in.read<uint8_t>() != 0;
  if (elapsed < 0 || elapsed > max_steps_)
    in.fail("TimeLimit: elapsed steps " + std::to_string(elapsed) + " out of range");
  // The inner env loads first: if its data is bad, the counter stays as it was too.
  inner_->loadState(in);
  elapsed_steps_ = elapsed;
  started_ = started;
}

}  // namespace snake_rl::env
