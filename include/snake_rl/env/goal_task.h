// The goal task: swim to 2-D target points in the world, one after another.
//
// A target is drawn at uniform(goal_distance_min, goal_distance_max) from the head frame origin, in a
// uniform direction, at reset and whenever the current one is reached: the head frame origin within
// goal_radius. The reward of a step, with d the distance from the head frame origin to the target:
//
//   r = goal_progress_weight (d_before - d_after) / control_period + goal_bonus [reached] - ctrl cost
//
// With goal_count > 0 the episode terminates once that many targets are reached. setCommand (an operator's
// goal, in the world frame) replaces the draws: the task then holds that target and, once it is reached,
// pays nothing more until a new one comes.
//
// Observation (2n + 6): observeBody's (2n + 3), then the target's bearing in the head frame as cos and sin,
// and its distance (m), capped at goal_observe_distance_max when that is > 0; with goal_phase_hz > 0, two more:
// cos and sin of 2 pi goal_phase_hz t, t the time since the episode started. That clock is an input that always
// moves, so a deterministic policy has no still posture to settle into. Metrics: targets given, targets reached,
// and the time each took.
#pragma once

#include "snake_rl/env/task.h"

namespace snake_rl::env
{
class GoalTask : public Task
{
public:
  GoalTask(int n_joints, const SwimmerParams& params);

  static int observationSizeFor(int n_joints, bool phase = false) { return 2 * n_joints + 6 + (phase ? 2 : 0); }

  std::unique_ptr<Task> clone() const override { return std::make_unique<GoalTask>(*this); }
  std::string name() const override { return "goal"; }
  int observationSize() const override { return observationSizeFor(n_joints_, params_.goal_phase_hz > 0); }
  void observe(const double* qpos, const double* qvel, double* obs) const override;
  void seed(uint64_t env_seed) override;
  void reset(const double* qpos, const double* qvel) override;
  double advance(const double* qpos_before, const double* qpos, const double* qvel,
                 const Eigen::VectorXd& action) override;
  bool terminated() const override { return terminated_; }

  int commandSize() const override { return 2; }
  /// A target (x, y) in the world frame; never clamped (returns false).
  bool setCommand(const Eigen::Vector2d& target) override;
  Eigen::Vector2d command() const override { return target_; }
  /// The current target was reached (an operator's target stays reached until the next one).
  bool reached() const { return reached_; }
  /// Distance (m) from the head frame origin at `qpos` to the target.
  double distance(const double* qpos) const;

  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

private:
  void drawTarget(const double* qpos);

  Rng rng_;
  Eigen::Vector2d target_ = Eigen::Vector2d::Zero();
  bool external_ = false;
  bool reached_ = false;
  bool terminated_ = false;
  double goal_time_ = 0.0;  // s since the current target was given
  int reached_in_episode_ = 0;
  double phase_time_ = 0.0;  // s since the episode started (the clock of goal_phase_hz)
};

}  // namespace snake_rl::env
