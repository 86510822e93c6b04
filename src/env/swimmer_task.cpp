// gym Swimmer's observation and reward on raw generalized coordinates.
#include "snake_rl/env/swimmer_task.h"

#include <limits>

namespace snake_rl::env
{
SwimmerTask::SwimmerTask(int n_joints, const SwimmerParams& params)
  : n_joints_(n_joints),
    control_period_(params.timestep * params.frame_skip),
    forward_reward_weight_(params.forward_reward_weight),
    ctrl_cost_weight_(params.ctrl_cost_weight),
    ctrl_limit_(params.ctrl_limit),
    max_episode_steps_(params.max_episode_steps)
{
  validate(params);
  if (n_joints < 1)
    throw InvalidArgument("SwimmerTask: needs at least one joint, got " + std::to_string(n_joints));
}

Space SwimmerTask::observationSpace() const
{
  const double inf = std::numeric_limits<double>::infinity();
  return Space::box(Eigen::VectorXd::Constant(observationSize(), -inf),
                    Eigen::VectorXd::Constant(observationSize(), inf));
}

Space SwimmerTask::actionSpace() const
{
  return Space::box(Eigen::VectorXd::Constant(n_joints_, -ctrl_limit_),
                    Eigen::VectorXd::Constant(n_joints_, ctrl_limit_));
}

void SwimmerTask::observe(const double* qpos, const double* qvel, double* obs) const
{
  const int n_pos = nq() - 2;
  for (int i = 0; i < n_pos; ++i)
    obs[i] = qpos[i + 2];
  for (int i = 0; i < nv(); ++i)
    obs[n_pos + i] = qvel[i];
}

Eigen::VectorXd SwimmerTask::observation(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) const
{
  if (qpos.size() != nq() || qvel.size() != nv())
    throw ShapeError("SwimmerTask::observation: qpos has " + std::to_string(qpos.size()) + " entries and qvel " +
                     std::to_string(qvel.size()) + ", expected " + std::to_string(nq()) + " each");
  Eigen::VectorXd obs(observationSize());
  observe(qpos.data(), qvel.data(), obs.data());
  return obs;
}

double SwimmerTask::forwardReward(double x_before, double x_after) const
{
  // Same operation order as gym: velocity first, then the weight.
  const double x_velocity = (x_after - x_before) / control_period_;
  return forward_reward_weight_ * x_velocity;
}

double SwimmerTask::ctrlCost(const Eigen::VectorXd& action) const
{
  double sum = 0.0;
  for (Eigen::Index i = 0; i < action.size(); ++i)
    sum += action[i] * action[i];
  return ctrl_cost_weight_ * sum;
}

}  // namespace snake_rl::env
