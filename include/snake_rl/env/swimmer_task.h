// The forward task, gym's Swimmer: swim along the world's +x as fast as possible. Observation, reward and
// termination exactly as gym computes them (the package's default task, bit for bit the same since before
// there were other tasks).
#pragma once

#include <Eigen/Core>

#include "snake_rl/env/task.h"

namespace snake_rl::env
{
/// Layout (n = number of actuated joints = links - 1):
///   qpos (n + 3) = x, y, yaw of the head frame in the world, then the joint angles (URDF order)
///   qvel (n + 3) = vx, vy in the world frame, yaw rate, then the joint rates
///   observation (2n + 4) = qpos[2:] then qvel (x, y excluded, as gym's default); with heading_observation
///   sincos (2n + 5) = cos(yaw), sin(yaw), the joint angles, then qvel
///   reward = forward_reward_weight * (x_after - x_before) / control_period - ctrl_cost_weight * |action|^2
class SwimmerTask : public Task
{
public:
  /// Uses frame_skip * timestep as the control period and the task fields of `params` (validated).
  SwimmerTask(int n_joints, const SwimmerParams& params);

  std::unique_ptr<Task> clone() const override { return std::make_unique<SwimmerTask>(*this); }
  std::string name() const override { return "forward"; }
  int observationSize() const override { return observationSizeFor(n_joints_, sincos_heading_); }
  static int observationSizeFor(int n_joints, bool sincos_heading) { return 2 * n_joints + (sincos_heading ? 5 : 4); }

  /// obs = qpos[2:] then qvel, or with sincos heading cos(qpos[2]), sin(qpos[2]), qpos[3:], qvel.
  void observe(const double* qpos, const double* qvel, double* obs) const override;
  double advance(const double* qpos_before, const double* qpos, const double* qvel,
                 const Eigen::VectorXd& action) override;

  /// forward_reward_weight * (x_after - x_before) / control_period; x = qpos[0], the head frame origin's x.
  double forwardReward(double x_before, double x_after) const;
  double reward(double x_before, double x_after, const Eigen::VectorXd& action) const
  {
    return forwardReward(x_before, x_after) - ctrlCost(action);
  }

private:
  double forward_reward_weight_;
  bool sincos_heading_;
};

}  // namespace snake_rl::env
