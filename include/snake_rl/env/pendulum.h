// The inverted-pendulum swing-up (gym Pendulum): the DDPG benchmark of the thesis. The thesis used
// Pendulum-v0; we implement v1's step order (clip the speed, then move the angle with the clipped speed),
// which is what gym ships today. v0 moved the angle with the unclipped speed; the two differ only on steps
// where |thdot| would exceed 8. The 200-step limit lives in the TimeLimit wrapper (makePendulumV0()).
#pragma once

#include <Eigen/Core>

#include <cmath>  // M_PI

#include "snake_rl/common/random.h"
#include "snake_rl/env/env.h"

namespace snake_rl::env
{
/// gym's angle_normalize: ((th + pi) mod 2 pi) - pi with Python's floored modulo, in [-pi, pi).
double angleNormalize(double th);

/// State (th, thdot); th = 0 is upright. Action Box([-2], [2]): the torque, clipped to [-2, 2] before use
/// (actions outside the bounds are accepted and clipped, as in gym). Reward -(angleNormalize(th)^2 +
/// 0.1 thdot^2 + 0.001 u^2) of the pre-step state and the clipped torque. Observation (cos th, sin th, thdot)
/// in Box([-1, -1, -8], [1, 1, 8]). Never terminates.
class Pendulum : public Env
{
public:
  static constexpr double kGravity = 10.0;
  static constexpr double kMass = 1.0;
  static constexpr double kLength = 1.0;
  static constexpr double kDt = 0.05;
  static constexpr double kMaxSpeed = 8.0;
  static constexpr double kMaxTorque = 2.0;
  static constexpr double kResetTh = M_PI;    // init th ~ U(-pi, pi)
  static constexpr double kResetThdot = 1.0;  // init thdot ~ U(-1, 1)

  /// The RNG starts from `seed`; reset(seed) reseeds it.
  explicit Pendulum(uint64_t seed = 0);

  std::string name() const override { return "Pendulum-v1"; }
  const Space& observationSpace() const override { return observation_space_; }
  const Space& actionSpace() const override { return action_space_; }

  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  StepResult step(const Eigen::VectorXd& action) override;

  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

  /// Places the pendulum in a hand-picked state (tests, demos); the RNG is not touched. Throws
  /// InvalidArgument for non-finite values. `thdot` is taken as given, even beyond 8.
  void setState(double th, double thdot);
  /// (th, thdot)
  Eigen::Vector2d state() const { return state_; }
  /// (cos th, sin th, thdot) of the current state.
  Eigen::VectorXd observation() const;

private:
  Space observation_space_;
  Space action_space_;
  Rng rng_;
  Eigen::Vector2d state_ = Eigen::Vector2d::Zero();
  bool has_state_ = false;  // false until the first reset()/setState(): stepping then is a caller bug
};

/// Pendulum wrapped in TimeLimit(200): the thesis's Pendulum-v0 task (with v1's step order, see above).
EnvPtr makePendulumV0(uint64_t seed = 0);

}  // namespace snake_rl::env
