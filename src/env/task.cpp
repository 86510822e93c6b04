// The task interface's shared parts: spaces, control cost, metrics, the factory and the body observation.
#include "snake_rl/env/task.h"

#include <cmath>
#include <limits>
#include <utility>

#include "snake_rl/env/goal_task.h"
#include "snake_rl/env/swimmer_task.h"
#include "snake_rl/env/velocity_task.h"

namespace snake_rl::env
{
namespace
{
double nan()
{
  return std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

void TaskMetrics::add(const TaskMetrics& o)
{
  if (task.empty())
    task = o.task;
  tracking_steps += o.tracking_steps;
  speed_sq_error += o.speed_sq_error;
  yaw_sq_error += o.yaw_sq_error;
  settled_steps += o.settled_steps;
  settled_speed_sq_error += o.settled_speed_sq_error;
  settled_yaw_sq_error += o.settled_yaw_sq_error;
  speed_sum += o.speed_sum;
  yaw_rate_sum += o.yaw_rate_sum;
  goals_given += o.goals_given;
  goals_reached += o.goals_reached;
  time_to_goal_sum += o.time_to_goal_sum;
}

double TaskMetrics::trackingRmseSpeed() const
{
  return tracking_steps ? std::sqrt(speed_sq_error / static_cast<double>(tracking_steps)) : nan();
}

double TaskMetrics::trackingRmseYawRate() const
{
  return tracking_steps ? std::sqrt(yaw_sq_error / static_cast<double>(tracking_steps)) : nan();
}

double TaskMetrics::settledRmseSpeed() const
{
  return settled_steps ? std::sqrt(settled_speed_sq_error / static_cast<double>(settled_steps)) : nan();
}

double TaskMetrics::settledRmseYawRate() const
{
  return settled_steps ? std::sqrt(settled_yaw_sq_error / static_cast<double>(settled_steps)) : nan();
}

double TaskMetrics::meanSpeed() const
{
  return tracking_steps ? speed_sum / static_cast<double>(tracking_steps) : nan();
}

double TaskMetrics::meanYawRate() const
{
  return tracking_steps ? yaw_rate_sum / static_cast<double>(tracking_steps) : nan();
}

double TaskMetrics::successRate() const
{
  return goals_given ? static_cast<double>(goals_reached) / static_cast<double>(goals_given) : nan();
}

double TaskMetrics::meanTimeToGoal() const
{
  return goals_reached ? time_to_goal_sum / static_cast<double>(goals_reached) : nan();
}

const std::vector<std::string>& taskNames()
{
  static const std::vector<std::string> kNames{"forward", "velocity", "goal"};
  return kNames;
}

Task::Task(int n_joints, const SwimmerParams& params)
  : n_joints_(n_joints),
    control_period_(params.timestep * params.frame_skip),
    ctrl_cost_weight_(params.ctrl_cost_weight),
    ctrl_limit_(params.ctrl_limit),
    max_episode_steps_(params.max_episode_steps),
    params_(params)
{
  validate(params);
  if (n_joints < 1)
    throw InvalidArgument("Task: needs at least one joint, got " + std::to_string(n_joints));
}

Space Task::observationSpace() const
{
  const double inf = std::numeric_limits<double>::infinity();
  return Space::box(Eigen::VectorXd::Constant(observationSize(), -inf),
                    Eigen::VectorXd::Constant(observationSize(), inf));
}

Space Task::actionSpace() const
{
  return Space::box(Eigen::VectorXd::Constant(n_joints_, -ctrl_limit_),
                    Eigen::VectorXd::Constant(n_joints_, ctrl_limit_));
}

Eigen::VectorXd Task::observation(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) const
{
  if (qpos.size() != nq() || qvel.size() != nv())
    throw ShapeError(name() + " task: qpos has " + std::to_string(qpos.size()) + " entries and qvel " +
                     std::to_string(qvel.size()) + ", expected " + std::to_string(nq()) + " each");
  Eigen::VectorXd obs(observationSize());
  observe(qpos.data(), qvel.data(), obs.data());
  return obs;
}

double Task::ctrlCost(const Eigen::VectorXd& action) const
{
  double sum = 0.0;
  for (Eigen::Index i = 0; i < action.size(); ++i)
    sum += action[i] * action[i];
  return ctrl_cost_weight_ * sum;
}

void Task::clearMetrics()
{
  metrics_ = TaskMetrics();
  metrics_.task = name();
}

TaskPtr makeTask(int n_joints, const SwimmerParams& params)
{
  TaskPtr task;
  if (params.task == "forward")
    task = std::make_unique<SwimmerTask>(n_joints, params);
  else if (params.task == "velocity")
    task = std::make_unique<VelocityTask>(n_joints, params);
  else if (params.task == "goal")
    task = std::make_unique<GoalTask>(n_joints, params);
  else
    throw InvalidArgument("SwimmerParams.task must be forward, velocity or goal, got '" + params.task + "'");
  task->clearMetrics();
  return task;
}

Space withPrivilegedFluid(const Space& task_space)
{
  const Eigen::Index n = task_space.low.size();
  Eigen::VectorXd low(n + kPrivilegedFluidSize);
  Eigen::VectorXd high(n + kPrivilegedFluidSize);
  low << task_space.low, Eigen::VectorXd::Constant(kPrivilegedFluidSize, -kPrivilegedFluidClip);
  high << task_space.high, Eigen::VectorXd::Constant(kPrivilegedFluidSize, kPrivilegedFluidClip);
  Space s = Space::box(std::move(low), std::move(high));
  s.privileged = kPrivilegedFluidSize;
  return s;
}

int taskObservationSize(const std::string& task, int n_joints, const std::string& heading_observation, bool goal_phase)
{
  if (task == "forward")
    return SwimmerTask::observationSizeFor(n_joints, heading_observation == "sincos");
  if (task == "velocity")
    return VelocityTask::observationSizeFor(n_joints);
  if (task == "goal")
    return GoalTask::observationSizeFor(n_joints, goal_phase);
  throw InvalidArgument("unknown task '" + task + "' (known: forward, velocity, goal)");
}

uint64_t taskSeed(uint64_t env_seed)
{
  // splitmix64 of the seed with a fixed offset: well mixed, and never the env's own seed.
  uint64_t z = env_seed + 0x9e3779b97f4a7c15ULL * 7ULL;
  z = (z ^ (z >> 30U)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27U)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31U);
}

Eigen::Vector2d headVelocity(const double* qpos, const double* qvel)
{
  const double c = std::cos(qpos[2]);
  const double s = std::sin(qpos[2]);
  return Eigen::Vector2d(c * qvel[0] + s * qvel[1], -s * qvel[0] + c * qvel[1]);
}

void observeBody(int n, const double* qpos, const double* qvel, double* obs)
{
  for (int i = 0; i < n; ++i)
    obs[i] = qpos[3 + i];
  const Eigen::Vector2d v = headVelocity(qpos, qvel);
  obs[n] = v[0];
  obs[n + 1] = v[1];
  obs[n + 2] = qvel[2];
  for (int i = 0; i < n; ++i)
    obs[n + 3 + i] = qvel[3 + i];
}

}  // namespace snake_rl::env
