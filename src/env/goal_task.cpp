// Goal reaching: progress toward a target in the world, a bonus on arrival, then the next target.
#include "snake_rl/env/goal_task.h"

#include <algorithm>
#include <cmath>

#include "snake_rl/common/serialization.h"

namespace snake_rl::env
{
namespace
{
constexpr const char* kStateTag = "snake_rl.env.GoalTask/1";
}  // namespace

GoalTask::GoalTask(int n_joints, const SwimmerParams& params) : Task(n_joints, params), rng_(taskSeed(params.seed)) {}

double GoalTask::distance(const double* qpos) const
{
  return std::hypot(target_[0] - qpos[0], target_[1] - qpos[1]);
}

void GoalTask::observe(const double* qpos, const double* qvel, double* obs) const
{
  observeBody(n_joints_, qpos, qvel, obs);
  const int k = 2 * n_joints_ + 3;
  const double dx = target_[0] - qpos[0];
  const double dy = target_[1] - qpos[1];
  const double d = std::hypot(dx, dy);
  // The target in the head frame, as a bearing (cos, sin) and a distance.
  const double c = std::cos(qpos[2]);
  const double s = std::sin(qpos[2]);
  const double hx = c * dx + s * dy;
  const double hy = -s * dx + c * dy;
  obs[k] = d > 0 ? hx / d : 1.0;
  obs[k + 1] = d > 0 ? hy / d : 0.0;
  // Saturated beyond the cap, so a target farther than any seen in training looks like the farthest one.
  const double cap = params_.goal_observe_distance_max;
  obs[k + 2] = cap > 0 ? std::min(d, cap) : d;
  if (params_.goal_phase_hz > 0)
  {
    const double phase = 2.0 * M_PI * std::fmod(params_.goal_phase_hz * phase_time_, 1.0);
    obs[k + 3] = std::cos(phase);
    obs[k + 4] = std::sin(phase);
  }
}

void GoalTask::seed(uint64_t env_seed)
{
  rng_.seed(taskSeed(env_seed));
}

void GoalTask::drawTarget(const double* qpos)
{
  const double d = uniform(rng_, params_.goal_distance_min, params_.goal_distance_max);
  const double angle = uniform(rng_, -M_PI, M_PI);
  target_ = Eigen::Vector2d(qpos[0] + d * std::cos(angle), qpos[1] + d * std::sin(angle));
  goal_time_ = 0.0;
  reached_ = false;
  ++metrics_.goals_given;
}

void GoalTask::reset(const double* qpos, const double* /*qvel*/)
{
  terminated_ = false;
  reached_in_episode_ = 0;
  phase_time_ = 0.0;
  if (external_)
  {
    goal_time_ = 0.0;
    return;
  }
  drawTarget(qpos);
}

double GoalTask::advance(const double* qpos_before, const double* qpos, const double* /*qvel*/,
                         const Eigen::VectorXd& action)
{
  double reward = -ctrlCost(action);
  phase_time_ += control_period_;
  if (reached_ || terminated_)
    return reward;  // an operator's target, reached: nothing more to earn until the next one
  const double d_before = distance(qpos_before);
  const double d_after = distance(qpos);
  reward += params_.goal_progress_weight * (d_before - d_after) / control_period_;
  goal_time_ += control_period_;
  if (d_after > params_.goal_radius)
    return reward;
  reward += params_.goal_bonus;
  ++metrics_.goals_reached;
  metrics_.time_to_goal_sum += goal_time_;
  ++reached_in_episode_;
  reached_ = true;
  if (params_.goal_count > 0 && reached_in_episode_ >= params_.goal_count)
    terminated_ = true;
  else if (!external_)
    drawTarget(qpos);
  return reward;
}

bool GoalTask::setCommand(const Eigen::Vector2d& target)
{
  if (!target.allFinite())
    throw InvalidArgument("goal task: the target must be finite");
  target_ = target;
  external_ = true;
  reached_ = false;
  terminated_ = false;
  goal_time_ = 0.0;
  ++metrics_.goals_given;
  return false;
}

void GoalTask::saveState(BinaryWriter& out) const
{
  out.writeTag(kStateTag);
  out.write<double>(target_[0]);
  out.write<double>(target_[1]);
  out.write<uint8_t>(external_ ? 1 : 0);
  out.write<uint8_t>(reached_ ? 1 : 0);
  out.write<uint8_t>(terminated_ ? 1 : 0);
  out.write<double>(goal_time_);
  out.write<int32_t>(reached_in_episode_);
  out.writeRng(rng_);
  if (params_.goal_phase_hz > 0)  // a field only with the clock on: checkpoints without it keep their layout
    out.write<double>(phase_time_);
}

void GoalTask::loadState(BinaryReader& in)
{
  in.expectTag(kStateTag);
  Eigen::Vector2d target;
  target[0] = in.read<double>();
  target[1] = in.read<double>();
  const bool external = in.read<uint8_t>() != 0;
  const bool reached = in.read<uint8_t>() != 0;
  const bool terminated = in.read<uint8_t>() != 0;
  const double goal_time = in.read<double>();
  const auto reached_in_episode = in.read<int32_t>();
  Rng rng;
  in.readRng(rng);
  const double phase_time = params_.goal_phase_hz > 0 ? in.read<double>() : 0.0;
  if (!std::isfinite(phase_time) || phase_time < 0)
    throw SerializationError("goal task state: the clock's time must be finite and >= 0");
  target_ = target;
  external_ = external;
  reached_ = reached;
  terminated_ = terminated;
  goal_time_ = goal_time;
  reached_in_episode_ = reached_in_episode;
  rng_ = rng;
  phase_time_ = phase_time;
}

}  // namespace snake_rl::env
