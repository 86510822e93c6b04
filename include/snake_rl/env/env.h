// The environment interface of the core (gym/Gymnasium semantics): spaces, reset(seed), step(action) with
// `terminated` and `truncated` kept apart, and state save/load so a trainer can resume bit-exactly.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "snake_rl/common/error.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace env
{
struct TaskMetrics;

/// An observation or action space: a box with per-dimension bounds, or `n` discrete choices.
struct Space
{
  enum class Kind
  {
    Box,
    Discrete
  };

  Kind kind = Kind::Box;
  Eigen::VectorXd low;   // (dim x 1), box only; -inf allowed
  Eigen::VectorXd high;  // (dim x 1), box only; +inf allowed
  int n = 0;             // discrete only: number of choices
  /// Box observations: the last `privileged` entries are for a critic only (SwimmerParams::privileged_fluid): an actor
  /// must not read them, since a deployed robot cannot measure them. 0 for every other space.
  int privileged = 0;

  static Space box(Eigen::VectorXd low, Eigen::VectorXd high);
  static Space discrete(int n);

  bool isDiscrete() const { return kind == Kind::Discrete; }
  /// Length of the vector that carries a value of this space: box dims, or 1 for discrete (the index).
  int dim() const { return isDiscrete() ? 1 : static_cast<int>(low.size()); }
  /// Whether `x` has the right size, is finite and (discrete) holds an integer index in [0, n).
  bool contains(const Eigen::VectorXd& x) const;
};

/// What one step returns. `terminated`: the MDP reached a terminal state (no bootstrap);
/// `truncated`: the episode was cut (time limit, divergence) and the value of `observation` still counts.
struct StepResult
{
  Eigen::VectorXd observation;
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  /// The env lost its backend mid-episode (a ROS simulator that died and came back): the action was not
  /// applied, `observation` is the env's new initial state, and the episode in flight is broken. The trainer
  /// drops it (not logged, not learned from past its last real transition) and starts the next one.
  bool interrupted = false;
};

class Env
{
public:
  virtual ~Env() = default;

  virtual std::string name() const = 0;
  virtual const Space& observationSpace() const = 0;
  virtual const Space& actionSpace() const = 0;

  /// Starts an episode. With a seed the environment's RNG is reseeded first (gym's reset(seed=...));
  /// without one it continues its current random stream.
  virtual Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) = 0;

  /// Advances one control step. A discrete action is a 1-vector holding the index. Throws InvalidArgument
  /// for actions of the wrong size, NaN or Inf, or out-of-range discrete indices; box actions outside the
  /// bounds are passed on as given (each env documents whether it clips).
  virtual StepResult step(const Eigen::VectorXd& action) = 0;

  /// Split-phase stepping, for an env whose step waits on another process (RosSwimmerEnv: a sim over ROS).
  /// beginStep(action) checks the action as step() does, sends it and returns true without waiting for the
  /// answer; endStep() then waits and returns exactly what step(action) would have. The trainer begins the step
  /// of every such env before it ends any, so their waits overlap on one thread. An env that returns false
  /// (the default: it has nothing to wait on) did nothing; call step() instead. After a beginStep that
  /// returned true, the next call on the env must be endStep().
  virtual bool beginStep(const Eigen::VectorXd& action)
  {
    (void)action;
    return false;
  }
  virtual StepResult endStep();

  /// The measures of the env's task since the last clearTaskMetrics (task.h), or nullptr for an env without
  /// one (CartPole, Pendulum, a ROS env, whose task runs in the sim).
  virtual const TaskMetrics* taskMetrics() const { return nullptr; }
  virtual void clearTaskMetrics() {}

  /// Everything needed to continue the current episode exactly: physical state, step counter, RNG.
  virtual void saveState(BinaryWriter& out) const = 0;
  virtual void loadState(BinaryReader& in) = 0;
};

using EnvPtr = std::unique_ptr<Env>;

/// Throws InvalidArgument naming `who` and the first offending index unless `space.contains(action)`.
void checkAction(const Space& space, const Eigen::VectorXd& action, const std::string& who);

}  // namespace env
}  // namespace snake_rl
