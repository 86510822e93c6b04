// The velocity task: track a commanded forward speed and yaw rate, in the head's frame.
//
// An undulating body's head zig-zags and swings with every stroke: its instantaneous velocity along its own
// axis can be three times the speed the body travels at, and its yaw rate swings by a radian per second while
// the body goes straight. So the task measures low-passed values. L is a second-order low-pass, two
// cascaded exponential filters with a = 1 - exp(-control_period / velocity_filter_tau) each (a lag of about
// 2 tau; a stroke of period T is damped by 1 + (2 pi tau / T)^2):
//
//   v = L(world velocity of the head frame origin)      (2-D: the zig-zag averages out)
//   h = L((cos yaw, sin yaw))                           the mean heading
//   speed    = v . h / |h|                              the net velocity along the mean heading
//   yaw_rate = L(yaw rate of the head)
//
// The filters start at rest (v = 0, h = the heading at reset, yaw_rate = 0). The reward of a step, with e the
// measured minus the commanded value:
//
//   r = w_v exp(-(e_speed / sigma_v)^2) + w_w exp(-(e_yaw_rate / sigma_w)^2) - ctrl_cost_weight |action|^2
//
// Commands: at reset and then after uniform(cmd_resample_min, cmd_resample_max) seconds the task draws
// (0, 0) with probability cmd_zero_probability, else speed ~ U[cmd_speed_min, cmd_speed_max] and yaw rate ~
// U[cmd_yaw_rate_min, cmd_yaw_rate_max]. setCommand (an operator's cmd_vel) replaces the draws. Both ranges
// may be a single value, which makes an evaluation at one command (evaluate --set ...).
//
// Observation (2n + 7): observeBody's (2n + 3), then commanded speed, commanded yaw rate, measured speed,
// measured yaw rate. Metrics: every step's e_speed^2 and e_yaw_rate^2; the same over the settled steps, those
// at least tracking_settle_time after the last command change (the filters' lag and the body's acceleration
// excluded); and the measures' sums.
#pragma once

#include "snake_rl/env/task.h"

namespace snake_rl::env
{
class VelocityTask : public Task
{
public:
  VelocityTask(int n_joints, const SwimmerParams& params);

  static int observationSizeFor(int n_joints) { return 2 * n_joints + 7; }

  std::unique_ptr<Task> clone() const override { return std::make_unique<VelocityTask>(*this); }
  std::string name() const override { return "velocity"; }
  int observationSize() const override { return observationSizeFor(n_joints_); }
  void observe(const double* qpos, const double* qvel, double* obs) const override;
  void seed(uint64_t env_seed) override;
  void reset(const double* qpos, const double* qvel) override;
  double advance(const double* qpos_before, const double* qpos, const double* qvel,
                 const Eigen::VectorXd& action) override;

  int commandSize() const override { return 2; }
  /// (speed m/s, yaw rate rad/s), clamped to the trained ranges; true if clamped.
  bool setCommand(const Eigen::Vector2d& command) override;
  Eigen::Vector2d command() const override { return command_; }
  /// The low-passed (speed, yaw rate) the reward compares with the command.
  Eigen::Vector2d measured() const { return Eigen::Vector2d(speed_, yaw_rate_); }

  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

private:
  void drawCommand();

  /// The filter states: stage 1 and stage 2 of the velocity (2), the heading (2) and the yaw rate (1).
  static constexpr int kFilterSize = 5;
  void updateMeasures();

  double alpha_;
  Rng rng_;
  Eigen::Vector2d command_ = Eigen::Vector2d::Zero();
  bool external_ = false;  // setCommand was called: no more draws
  Eigen::Matrix<double, kFilterSize, 1> stage1_ = Eigen::Matrix<double, kFilterSize, 1>::Zero();
  Eigen::Matrix<double, kFilterSize, 1> stage2_ = Eigen::Matrix<double, kFilterSize, 1>::Zero();
  double speed_ = 0.0;           // from stage2_
  double yaw_rate_ = 0.0;        // from stage2_
  double until_resample_ = 0.0;  // s
  double since_change_ = 0.0;    // s since the command last changed (or the episode started)
};

}  // namespace snake_rl::env
