// The swimming task (gym's Swimmer): observation, reward and termination computed from the generalized
// coordinates alone. The in-process Swimmer env feeds it mjData's qpos/qvel; the ROS env feeds it the same
// vectors rebuilt from joint_states and odom, so both give the same numbers for the same states.
#pragma once

#include <Eigen/Core>

#include "snake_rl/env/env.h"
#include "snake_rl/env/swimmer_params.h"

namespace snake_rl::env
{
/// Layout (n = number of actuated joints = links - 1):
///   qpos (n + 3) = x, y, yaw of the head frame in the world, then the joint angles (URDF order)
///   qvel (n + 3) = vx, vy in the world frame, yaw rate, then the joint rates
///   observation (2n + 4) = qpos[2:] then qvel (x, y excluded, as gym's default)
class SwimmerTask
{
public:
  /// Uses frame_skip * timestep as the control period and the task fields of `params` (validated).
  SwimmerTask(int n_joints, const SwimmerParams& params);

  int numJoints() const { return n_joints_; }
  int nq() const { return n_joints_ + 3; }
  int nv() const { return n_joints_ + 3; }
  int observationSize() const { return 2 * n_joints_ + 4; }
  double controlPeriod() const { return control_period_; }
  int maxEpisodeSteps() const { return max_episode_steps_; }

  /// Box of +-inf, (2n + 4).
  Space observationSpace() const;
  /// Box [-ctrl_limit, ctrl_limit]^n. Actions outside are passed on; MuJoCo clamps ctrl.
  Space actionSpace() const;

  /// obs = qpos[2:] then qvel. Raw pointers: qpos (nq), qvel (nv), obs (observationSize), no allocation.
  void observe(const double* qpos, const double* qvel, double* obs) const;
  Eigen::VectorXd observation(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) const;

  /// forward_reward_weight * (x_after - x_before) / control_period; x = qpos[0], the head frame origin's x.
  double forwardReward(double x_before, double x_after) const;
  /// ctrl_cost_weight * sum(action^2) of the action as given (not clamped), as gym computes it.
  double ctrlCost(const Eigen::VectorXd& action) const;
  double reward(double x_before, double x_after, const Eigen::VectorXd& action) const
  {
    return forwardReward(x_before, x_after) - ctrlCost(action);
  }

  /// The swimmer has no terminal states.
  bool terminated() const { return false; }
  /// True once `steps` (steps taken in the episode) reaches max_episode_steps (never if that is 0).
  bool truncated(int steps) const { return max_episode_steps_ > 0 && steps >= max_episode_steps_; }

private:
  int n_joints_;
  double control_period_;
  double forward_reward_weight_;
  double ctrl_cost_weight_;
  double ctrl_limit_;
  int max_episode_steps_;
};

}  // namespace snake_rl::env
