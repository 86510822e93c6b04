// TimeLimit (gym.wrappers.TimeLimit): cuts episodes after a fixed number of steps with truncated = true,
// so the learner still bootstraps from the last observation. CartPole-v0 and Pendulum get their 200 here.
#pragma once

#include "snake_rl/env/wrapper.h"

namespace snake_rl::env
{
/// Counts steps from reset(); the step that brings the count to `max_steps` returns truncated = true
/// (terminated is the inner env's, and both may be true at once). Stepping after that without reset()
/// throws InvalidArgument, as does stepping before the first reset().
class TimeLimit : public Wrapper
{
public:
  /// Throws InvalidArgument unless max_steps > 0.
  TimeLimit(EnvPtr inner, int max_steps);

  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  StepResult step(const Eigen::VectorXd& action) override;
  /// Writes its counter, then the inner env's state.
  void saveState(BinaryWriter& out) const override;
  /// Throws SerializationError if the data was saved with a different max_steps.
  void loadState(BinaryReader& in) override;

  int maxSteps() const { return max_steps_; }
  /// Steps taken since the last reset().
  int elapsedSteps() const { return elapsed_steps_; }

private:
  int max_steps_;
  int elapsed_steps_ = 0;
  bool started_ = false;  // reset() was called
};

}  // namespace snake_rl::env
