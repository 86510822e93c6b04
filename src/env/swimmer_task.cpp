// gym Swimmer's observation and reward on raw generalized coordinates.
#include "snake_rl/env/swimmer_task.h"

#include <cmath>

namespace snake_rl::env
{
SwimmerTask::SwimmerTask(int n_joints, const SwimmerParams& params)
  : Task(n_joints, params),
    forward_reward_weight_(params.forward_reward_weight),
    sincos_heading_(params.heading_observation == "sincos")
{
}

void SwimmerTask::observe(const double* qpos, const double* qvel, double* obs) const
{
  int k = 0;
  if (sincos_heading_)
  {
    obs[k++] = std::cos(qpos[2]);
    obs[k++] = std::sin(qpos[2]);
  }
  else
  {
    obs[k++] = qpos[2];
  }
  for (int i = 3; i < nq(); ++i)
    obs[k++] = qpos[i];
  for (int i = 0; i < nv(); ++i)
    obs[k++] = qvel[i];
}

double SwimmerTask::advance(const double* qpos_before, const double* qpos, const double* /*qvel*/,
                            const Eigen::VectorXd& action)
{
  return reward(qpos_before[0], qpos[0], action);
}

double SwimmerTask::forwardReward(double x_before, double x_after) const
{
  // Same operation order as gym: velocity first, then the weight.
  const double x_velocity = (x_after - x_before) / control_period_;
  return forward_reward_weight_ * x_velocity;
}

}  // namespace snake_rl::env
