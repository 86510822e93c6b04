// CartPole-v0: gym's classic_control/cartpole.py step() transcribed in the same operation order, so the
// numbers agree with gym's to the last bit wherever libm's sin/cos do.
#include "snake_rl/env/cart_pole.h"

#include <cmath>
#include <limits>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/time_limit.h"

namespace snake_rl::env
{
namespace
{
const char* const kTag = "CartPole-v0";
}

CartPole::CartPole(uint64_t seed) : action_space_(Space::discrete(2)), rng_(seed)
{
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Vector4d high(kXThreshold * 2, inf, kThetaThresholdRadians * 2, inf);
  observation_space_ = Space::box(-high, high);
}

Eigen::VectorXd CartPole::reset(std::optional<uint64_t> seed)
{
  if (seed)
    rng_.seed(*seed);
  for (int i = 0; i < 4; ++i)
    state_[i] = uniform(rng_, -kResetBound, kResetBound);
  has_state_ = true;
  terminated_ = false;
  return state_;
}

StepResult CartPole::step(const Eigen::VectorXd& action)
{
  if (!action_space_.contains(action))  // builds the message only when there is something to report
    checkAction(action_space_, action, "CartPole-v0::step");
  if (!has_state_)
    throw InvalidArgument("CartPole-v0::step: called before reset()");
  if (terminated_)
    throw InvalidArgument(
        "CartPole-v0::step: the episode has terminated (|x| > 2.4 or |theta| > 12 deg); call reset() first");

  double x = state_[0];
  double x_dot = state_[1];
  double theta = state_[2];
  double theta_dot = state_[3];
  const double force = action[0] == 1.0 ? kForceMag : -kForceMag;
  const double costheta = std::cos(theta);
  const double sintheta = std::sin(theta);

  // Florian's corrected equations (https://coneural.org/florian/papers/05_cart_pole.pdf), as in gym.
  const double temp = (force + kPoleMassLength * (theta_dot * theta_dot) * sintheta) / kTotalMass;
  const double thetaacc = (kGravity * sintheta - costheta * temp) /
                          (kLength * (4.0 / 3.0 - kMassPole * (costheta * costheta) / kTotalMass));
  const double xacc = temp - kPoleMassLength * thetaacc * costheta / kTotalMass;

  // gym's kinematics_integrator == 'euler': positions move with the pre-step velocities.
  x = x + kTau * x_dot;
  x_dot = x_dot + kTau * xacc;
  theta = theta + kTau * theta_dot;
  theta_dot = theta_dot + kTau * thetaacc;
  state_ << x, x_dot, theta, theta_dot;

  terminated_ =
      x < -kXThreshold || x > kXThreshold || theta < -kThetaThresholdRadians || theta > kThetaThresholdRadians;

  StepResult result;
  result.observation = state_;
  result.reward = 1.0;  // also on the terminating step, like gym
  result.terminated = terminated_;
  result.truncated = false;
  return result;
}

void CartPole::setState(double x, double x_dot, double theta, double theta_dot)
{
  const Eigen::Vector4d s(x, x_dot, theta, theta_dot);
  if (!s.allFinite())
    throw InvalidArgument("CartPole-v0::setState: state must be finite");
  state_ = s;
  has_state_ = true;
  terminated_ = false;
}

void CartPole::saveState(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.writeMatrix(state_);
  out.write<uint8_t>(has_state_);
  out.write<uint8_t>(terminated_);
  out.writeRng(rng_);
}

void CartPole::loadState(BinaryReader& in)
{
  in.expectTag(kTag);
  // Read everything before assigning, so a truncated buffer leaves the env untouched.
  Eigen::Vector4d s;
  in.readMatrix(s);
  const bool has_state = in.read<uint8_t>() != 0;
  const bool terminated = in.read<uint8_t>() != 0;
  Rng rng;
  in.readRng(rng);
  state_ = s;
  has_state_ = has_state;
  terminated_ = terminated;
  rng_ = rng;
}

EnvPtr makeCartPoleV0(uint64_t seed)
{
  return std::make_unique<TimeLimit>(std::make_unique<CartPole>(seed), 200);
}

}  // namespace snake_rl::env
