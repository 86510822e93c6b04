// CartPole-v0 exactly as gym implements it (Barto, Sutton and Anderson's cart-pole with explicit Euler):
// the DQN benchmark of the thesis. The 200-step limit lives in the TimeLimit wrapper, as in gym's
// registration; makeCartPoleV0() builds the registered task.
#pragma once

#include <Eigen/Core>

#include <cmath>  // M_PI

#include "snake_rl/common/random.h"
#include "snake_rl/env/env.h"

namespace snake_rl::env
{
/// State (x, x_dot, theta, theta_dot); theta = 0 is upright, positive theta leans towards +x.
/// Actions: Discrete(2), 0 pushes the cart with -force_mag, 1 with +force_mag.
/// Reward 1 on every step, the terminating one included. Terminates when |x| > 2.4 or |theta| > 12 deg after
/// the step; stepping a terminated episode without reset() throws InvalidArgument (gym only warns).
/// Observation space: gym's bounds (x +-4.8, theta +-24 deg) with +-inf for the velocities where gym
/// writes float32's max.
class CartPole : public Env
{
public:
  static constexpr double kGravity = 9.8;
  static constexpr double kMassCart = 1.0;
  static constexpr double kMassPole = 0.1;
  static constexpr double kTotalMass = kMassPole + kMassCart;
  static constexpr double kLength = 0.5;  // half the pole's length
  static constexpr double kPoleMassLength = kMassPole * kLength;
  static constexpr double kForceMag = 10.0;
  static constexpr double kTau = 0.02;  // seconds per step
  static constexpr double kXThreshold = 2.4;
  static constexpr double kThetaThresholdRadians = 12 * 2 * M_PI / 360;  // gym's expression, 0.20944 rad
  static constexpr double kResetBound = 0.05;                            // init uniform(-0.05, 0.05) per state

  /// The RNG starts from `seed`; reset(seed) reseeds it.
  explicit CartPole(uint64_t seed = 0);

  std::string name() const override { return "CartPole-v0"; }
  const Space& observationSpace() const override { return observation_space_; }
  const Space& actionSpace() const override { return action_space_; }

  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  StepResult step(const Eigen::VectorXd& action) override;

  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

  /// Places the system in a hand-picked state (tests, demos) and starts a fresh, non-terminated episode
  /// from it; the RNG is not touched. Throws InvalidArgument for non-finite values.
  void setState(double x, double x_dot, double theta, double theta_dot);
  /// (x, x_dot, theta, theta_dot)
  Eigen::Vector4d state() const { return state_; }
  bool terminated() const { return terminated_; }

private:
  Space observation_space_;
  Space action_space_;
  Rng rng_;
  Eigen::Vector4d state_ = Eigen::Vector4d::Zero();
  bool has_state_ = false;  // false until the first reset()/setState(): stepping then is a caller bug
  bool terminated_ = false;
};

/// CartPole wrapped in TimeLimit(200): gym's registered CartPole-v0.
EnvPtr makeCartPoleV0(uint64_t seed = 0);

}  // namespace snake_rl::env
