// Observation history (env_options.history: k): the policy sees the last k observations and actions besides the
// current observation, so it can tell how the body answers its commands (the water, the motors, a delay) and
// adapt within an episode. A feed-forward policy on a stacked input: nothing recurrent to gradient-check, and
// exact resume is the stack's saved state.
#pragma once

#include <Eigen/Core>

#include <deque>

#include "snake_rl/env/wrapper.h"

namespace snake_rl::env
{
/// The stack [o_t, o_{t-1}, ..., o_{t-k}, a_{t-1}, ..., a_{t-k}], newest first: (k + 1) obs_dim + k act_dim
/// entries. At an episode's start the past observations are its first one and the past actions zeros. ROS-free:
/// the HistoryObservation wrapper and the deploy loop's train::Policy (which rebuilds observations itself) share it.
class ObservationHistory
{
public:
  /// Throws InvalidArgument unless 1 <= k <= kMaxLength and the dims are positive.
  ObservationHistory(int k, int obs_dim, int act_dim);
  static constexpr int kMaxLength = 64;

  int length() const { return k_; }
  int size() const { return (k_ + 1) * obs_dim_ + k_ * act_dim_; }
  /// An episode starts with `obs`.
  void reset(const Eigen::VectorXd& obs);
  /// `action` was applied and `obs` came back.
  void push(const Eigen::VectorXd& action, const Eigen::VectorXd& obs);
  Eigen::VectorXd stacked() const;

  void save(BinaryWriter& out) const;
  /// Reads everything before it changes anything (SerializationError for another shape).
  void load(BinaryReader& in);

private:
  int k_;
  int obs_dim_;
  int act_dim_;
  std::deque<Eigen::VectorXd> observations_;  // k + 1, newest first
  std::deque<Eigen::VectorXd> actions_;       // k, newest first
};

/// Presents an env with a Box action space through ObservationHistory. Its observation space stacks the inner
/// observation bounds k + 1 times and the action bounds k times. An inner privileged tail (Space::privileged,
/// the critic's) is not stacked: the current one follows the stack, and stays the space's privileged tail.
/// Forwards split-phase steps (beginStep/endStep), so a ROS env keeps its overlapping steps.
class HistoryObservation : public Wrapper
{
public:
  /// Throws InvalidArgument for a discrete action space or a bad k.
  HistoryObservation(EnvPtr inner, int k);

  const Space& observationSpace() const override { return observation_space_; }
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  StepResult step(const Eigen::VectorXd& action) override;
  bool beginStep(const Eigen::VectorXd& action) override;
  StepResult endStep() override;
  /// The stack, then the inner state.
  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

private:
  StepResult stack(StepResult result, const Eigen::VectorXd& action);
  /// The stack, then the privileged tail of `inner_observation` if the inner space has one.
  Eigen::VectorXd withTail(const Eigen::VectorXd& inner_observation) const;

  int privileged_;  // the inner observation's privileged tail
  ObservationHistory history_;
  Space observation_space_;
  Eigen::VectorXd begun_action_;  // between beginStep and endStep
};

}  // namespace snake_rl::env
