// Velocity tracking: low-passed head speed and yaw rate against a command drawn at random times.
#include "snake_rl/env/velocity_task.h"

#include <algorithm>
#include <cmath>

#include "snake_rl/common/serialization.h"

namespace snake_rl::env
{
namespace
{
constexpr const char* kStateTag = "snake_rl.env.VelocityTask/3";
}  // namespace

VelocityTask::VelocityTask(int n_joints, const SwimmerParams& params)
  : Task(n_joints, params),
    alpha_(1.0 - std::exp(-control_period_ / params.velocity_filter_tau)),
    rng_(taskSeed(params.seed))
{
}

void VelocityTask::observe(const double* qpos, const double* qvel, double* obs) const
{
  observeBody(n_joints_, qpos, qvel, obs);
  const int k = 2 * n_joints_ + 3;
  obs[k] = command_[0];
  obs[k + 1] = command_[1];
  obs[k + 2] = speed_;
  obs[k + 3] = yaw_rate_;
}

void VelocityTask::seed(uint64_t env_seed)
{
  rng_.seed(taskSeed(env_seed));
}

void VelocityTask::drawCommand()
{
  const SwimmerParams& p = params_;
  if (uniform01(rng_) < p.cmd_zero_probability)
    command_.setZero();
  else
  {
    command_[0] = uniform(rng_, p.cmd_speed_min, p.cmd_speed_max);
    command_[1] = uniform(rng_, p.cmd_yaw_rate_min, p.cmd_yaw_rate_max);
  }
  until_resample_ = uniform(rng_, p.cmd_resample_min, p.cmd_resample_max);
  since_change_ = 0.0;
}

void VelocityTask::updateMeasures()
{
  const Eigen::Vector2d v = stage2_.head<2>();
  const Eigen::Vector2d h = stage2_.segment<2>(2);
  const double norm = h.norm();
  speed_ = norm > 0 ? v.dot(h) / norm : 0.0;
  yaw_rate_ = stage2_[4];
}

void VelocityTask::reset(const double* qpos, const double* /*qvel*/)
{
  stage1_.setZero();
  stage1_[2] = std::cos(qpos[2]);
  stage1_[3] = std::sin(qpos[2]);
  stage2_ = stage1_;
  updateMeasures();
  since_change_ = 0.0;
  if (!external_)
    drawCommand();
}

double VelocityTask::advance(const double* /*qpos_before*/, const double* qpos, const double* qvel,
                             const Eigen::VectorXd& action)
{
  Eigen::Matrix<double, kFilterSize, 1> x;
  x << qvel[0], qvel[1], std::cos(qpos[2]), std::sin(qpos[2]), qvel[2];
  stage1_ += alpha_ * (x - stage1_);
  stage2_ += alpha_ * (stage1_ - stage2_);
  updateMeasures();
  const double e_speed = speed_ - command_[0];
  const double e_yaw = yaw_rate_ - command_[1];
  const double zs = e_speed / params_.tracking_sigma_speed;
  const double zy = e_yaw / params_.tracking_sigma_yaw_rate;
  const double reward = params_.tracking_weight_speed * std::exp(-zs * zs) +
                        params_.tracking_weight_yaw_rate * std::exp(-zy * zy) - ctrlCost(action);
  ++metrics_.tracking_steps;
  metrics_.speed_sq_error += e_speed * e_speed;
  metrics_.yaw_sq_error += e_yaw * e_yaw;
  since_change_ += control_period_;
  // Half a period of slack, as for the resampling below.
  if (since_change_ >= params_.tracking_settle_time - 0.5 * control_period_)
  {
    ++metrics_.settled_steps;
    metrics_.settled_speed_sq_error += e_speed * e_speed;
    metrics_.settled_yaw_sq_error += e_yaw * e_yaw;
  }
  metrics_.speed_sum += speed_;
  metrics_.yaw_rate_sum += yaw_rate_;
  if (!external_)
  {
    until_resample_ -= control_period_;
    // Half a period of slack: a hold time that is a whole number of periods ends on its last step.
    if (until_resample_ <= 0.5 * control_period_)
      drawCommand();
  }
  return reward;
}

bool VelocityTask::setCommand(const Eigen::Vector2d& command)
{
  if (!command.allFinite())
    throw InvalidArgument("velocity task: the command must be finite");
  const SwimmerParams& p = params_;
  const Eigen::Vector2d clamped(std::clamp(command[0], p.cmd_speed_min, p.cmd_speed_max),
                                std::clamp(command[1], p.cmd_yaw_rate_min, p.cmd_yaw_rate_max));
  if (clamped != command_)
    since_change_ = 0.0;
  command_ = clamped;
  external_ = true;
  return clamped != command;
}

void VelocityTask::saveState(BinaryWriter& out) const
{
  out.writeTag(kStateTag);
  out.write<double>(command_[0]);
  out.write<double>(command_[1]);
  out.write<uint8_t>(external_ ? 1 : 0);
  out.writeMatrix(stage1_);
  out.writeMatrix(stage2_);
  out.write<double>(until_resample_);
  out.write<double>(since_change_);
  out.writeRng(rng_);
}

void VelocityTask::loadState(BinaryReader& in)
{
  in.expectTag(kStateTag);
  Eigen::Vector2d command;
  command[0] = in.read<double>();
  command[1] = in.read<double>();
  const bool external = in.read<uint8_t>() != 0;
  Eigen::Matrix<double, kFilterSize, 1> stage1, stage2;
  in.readMatrix(stage1);
  in.readMatrix(stage2);
  const double until = in.read<double>();
  const double since = in.read<double>();
  Rng rng;
  in.readRng(rng);
  command_ = command;
  external_ = external;
  stage1_ = stage1;
  stage2_ = stage2;
  updateMeasures();
  until_resample_ = until;
  since_change_ = since;
  rng_ = rng;
}

}  // namespace snake_rl::env
