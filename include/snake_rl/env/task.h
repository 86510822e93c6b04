// What a swimming robot is asked to do: the observation it sees, the reward it earns and when its episode
// ends, computed from the generalized coordinates alone. Three tasks share this interface:
//
//   forward   (SwimmerTask, swimmer_task.h)  gym's Swimmer: swim along +x as fast as possible
//   velocity  (VelocityTask, velocity_task.h) track a commanded forward speed and yaw rate
//   goal      (GoalTask, goal_task.h)         swim to 2-D target points in the world
//
// The in-process Swimmer env, the ROS sim node and the policy node's deploy loop all hold one of these and
// feed it the same vectors (mjData's qpos/qvel, or the same rebuilt from joint_states and odom), so the
// numbers agree wherever the task runs. A task that draws commands or targets owns its own RNG, seeded from
// the env's seed, and saves it with the rest of its state.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/env/env.h"
#include "snake_rl/env/swimmer_params.h"

namespace snake_rl::env
{
/// Measures a task keeps while it runs: sums, so the measures of several envs add up. Cleared by the trainer
/// before an evaluation; not part of the saved state.
struct TaskMetrics
{
  std::string task;                     // the task's name; empty for an env without a task (CartPole, Pendulum)
  uint64_t tracking_steps = 0;          // velocity: control steps measured
  double speed_sq_error = 0.0;          // velocity: sum of (measured speed - commanded speed)^2, (m/s)^2
  double yaw_sq_error = 0.0;            // velocity: sum of (measured yaw rate - commanded yaw rate)^2, (rad/s)^2
  uint64_t settled_steps = 0;           // velocity: steps at least tracking_settle_time after a command change
  double settled_speed_sq_error = 0.0;  // velocity: the squared errors of those steps
  double settled_yaw_sq_error = 0.0;
  double speed_sum = 0.0;         // velocity: sum of the measured speeds, m/s
  double yaw_rate_sum = 0.0;      // velocity: sum of the measured yaw rates, rad/s
  uint64_t goals_given = 0;       // goal: targets handed out
  uint64_t goals_reached = 0;     // goal: targets reached
  double time_to_goal_sum = 0.0;  // goal: s from a target's start to its reaching, summed over the reached ones

  /// Adds another env's measures of the same task (the task name is taken if this one has none).
  void add(const TaskMetrics& other);
  double trackingRmseSpeed() const;    // NaN without steps
  double trackingRmseYawRate() const;  // NaN without steps
  double settledRmseSpeed() const;     // NaN without settled steps
  double settledRmseYawRate() const;   // NaN without settled steps
  double meanSpeed() const;            // NaN without steps
  double meanYawRate() const;          // NaN without steps
  double successRate() const;          // NaN without targets
  double meanTimeToGoal() const;       // NaN without a reached target
};

/// The names `SwimmerParams::task` accepts.
const std::vector<std::string>& taskNames();

class Task
{
public:
  /// Validates `params` (InvalidArgument naming the field); n_joints >= 1.
  Task(int n_joints, const SwimmerParams& params);
  virtual ~Task() = default;

  virtual std::unique_ptr<Task> clone() const = 0;
  virtual std::string name() const = 0;

  int numJoints() const { return n_joints_; }
  int nq() const { return n_joints_ + 3; }
  int nv() const { return n_joints_ + 3; }
  double controlPeriod() const { return control_period_; }
  int maxEpisodeSteps() const { return max_episode_steps_; }

  virtual int observationSize() const = 0;
  /// Box of +-inf (observationSize).
  Space observationSpace() const;
  /// Box [-ctrl_limit, ctrl_limit]^n. Actions outside are passed on; MuJoCo clamps ctrl.
  Space actionSpace() const;

  /// The observation of state (qpos, qvel) and the task's own state. Raw pointers: qpos (nq), qvel (nv),
  /// obs (observationSize); allocates nothing.
  virtual void observe(const double* qpos, const double* qvel, double* obs) const = 0;
  /// The same with size checks (ShapeError).
  Eigen::VectorXd observation(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) const;

  /// Reseeds the task's RNG from the env's seed (the forward task has none).
  virtual void seed(uint64_t env_seed) { (void)env_seed; }
  /// A new episode starts at (qpos, qvel): the task draws its first command or target.
  virtual void reset(const double* qpos, const double* qvel)
  {
    (void)qpos;
    (void)qvel;
  }
  /// One control step went from qpos_before to (qpos, qvel) under `action`: updates the task's state (filters,
  /// command timers, targets, metrics) and returns the step's reward.
  virtual double advance(const double* qpos_before, const double* qpos, const double* qvel,
                         const Eigen::VectorXd& action) = 0;
  /// The MDP reached a terminal state (the goal task after its last target; never otherwise).
  virtual bool terminated() const { return false; }
  /// True once `steps` (steps taken in the episode) reaches max_episode_steps (never if that is 0).
  bool truncated(int steps) const { return max_episode_steps_ > 0 && steps >= max_episode_steps_; }

  /// ctrl_cost_weight * sum(action^2) of the action as given (not clamped), as gym computes it.
  double ctrlCost(const Eigen::VectorXd& action) const;

  // ---- commands from outside (a ROS operator): the velocity task's (speed, yaw rate), the goal task's target ----
  /// 0 for a task that takes no command (forward), else 2.
  virtual int commandSize() const { return 0; }
  /// Follows `command` from now on instead of drawing commands itself; InvalidArgument for a wrong size or a
  /// non-finite value. The velocity task clamps to its trained range and returns true if it had to.
  virtual bool setCommand(const Eigen::Vector2d& command)
  {
    (void)command;
    throw InvalidArgument(name() + " task takes no command");
  }
  /// The command or target in force ((0, 0) for the forward task).
  virtual Eigen::Vector2d command() const { return Eigen::Vector2d::Zero(); }

  /// Everything that continues the episode exactly: command, filters, timers, targets, RNG.
  virtual void saveState(BinaryWriter& out) const { (void)out; }
  virtual void loadState(BinaryReader& in) { (void)in; }

  const TaskMetrics& metrics() const { return metrics_; }
  void clearMetrics();

protected:
  int n_joints_;
  double control_period_;
  double ctrl_cost_weight_;
  double ctrl_limit_;
  int max_episode_steps_;
  SwimmerParams params_;
  TaskMetrics metrics_;
};

using TaskPtr = std::unique_ptr<Task>;

/// The task `params.task` names, for a robot with n_joints actuated joints. InvalidArgument for an unknown name.
TaskPtr makeTask(int n_joints, const SwimmerParams& params);

/// A task's observation space with the privileged fluid's entries appended (SwimmerParams::privileged_fluid):
/// bounded by their clip and marked as the space's privileged tail. The in-process swimmer and the ROS env build
/// their spaces with it.
Space withPrivilegedFluid(const Space& task_space);

/// The observation size of task `task` on a robot with n_joints joints, without building the task
/// (InvalidArgument for an unknown name). `heading_observation` is the forward task's, `goal_phase` whether the
/// goal task observes its clock (goal_phase_hz > 0; SwimmerParams).
int taskObservationSize(const std::string& task, int n_joints, const std::string& heading_observation = "raw",
                        bool goal_phase = false);

/// The seed of a task's RNG for an env seed: a separate stream, so drawing commands leaves the reset noise
/// (the env's own RNG) exactly as the forward task has it.
uint64_t taskSeed(uint64_t env_seed);

/// The rotation-invariant body observation of the command tasks, (2n + 3): joint angles, the head's velocity
/// in its own frame (forward, lateral), its yaw rate, joint rates. Writes obs[0 .. 2n + 3).
void observeBody(int n_joints, const double* qpos, const double* qvel, double* obs);
/// The head frame origin's velocity in the head frame: (forward, lateral), m/s.
Eigen::Vector2d headVelocity(const double* qpos, const double* qvel);

}  // namespace snake_rl::env
