// The base of the env wrappers (gym.Wrapper): an Env that owns another and forwards to it by default, so a
// wrapper overrides only what it changes. Wrappers stack: TimeLimit(NormalizeObservation(Pendulum)).
#pragma once

#include "snake_rl/env/env.h"

namespace snake_rl::env
{
class Wrapper : public Env
{
public:
  /// Throws InvalidArgument if `inner` is null.
  explicit Wrapper(EnvPtr inner);

  /// The inner env's name: a wrapper changes how a task is presented, not which task it is.
  std::string name() const override { return inner_->name(); }
  const Space& observationSpace() const override { return inner_->observationSpace(); }
  const Space& actionSpace() const override { return inner_->actionSpace(); }
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override { return inner_->reset(seed); }
  StepResult step(const Eigen::VectorXd& action) override { return inner_->step(action); }
  const TaskMetrics* taskMetrics() const override { return inner_->taskMetrics(); }
  void clearTaskMetrics() override { inner_->clearTaskMetrics(); }
  void saveState(BinaryWriter& out) const override { inner_->saveState(out); }
  void loadState(BinaryReader& in) override { inner_->loadState(in); }

  Env& inner() { return *inner_; }
  const Env& inner() const { return *inner_; }
  /// The innermost env, below every wrapper (gym's env.unwrapped).
  Env& unwrapped();
  const Env& unwrapped() const;

protected:
  EnvPtr inner_;
};

}  // namespace snake_rl::env
