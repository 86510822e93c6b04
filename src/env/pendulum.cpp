// Pendulum: gym's classic_control/pendulum.py (v1) step() transcribed in the same operation order.
#include "snake_rl/env/pendulum.h"

#include <algorithm>
#include <cmath>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/time_limit.h"

namespace snake_rl::env
{
namespace
{
const char* const kTag = "Pendulum-v1";
}

double angleNormalize(double th)
{
  // Python's float %: fmod, then shifted into the divisor's sign, so the result lies in [0, 2 pi).
  const double two_pi = 2 * M_PI;
  double mod = std::fmod(th + M_PI, two_pi);
  if (mod != 0.0)
  {
    if (mod < 0.0)
      mod += two_pi;
  }
  else
  {
    mod = 0.0;  // Python returns +0.0 for a positive divisor
  }
  return mod - M_PI;
}

Pendulum::Pendulum(uint64_t seed)
  : observation_space_(Space::box(Eigen::Vector3d(-1.0, -1.0, -kMaxSpeed), Eigen::Vector3d(1.0, 1.0, kMaxSpeed))),
    action_space_(Space::box(Eigen::VectorXd::Constant(1, -kMaxTorque), Eigen::VectorXd::Constant(1, kMaxTorque))),
    rng_(seed)
{
}

Eigen::VectorXd Pendulum::reset(std::optional<uint64_t> seed)
{
  if (seed)
    rng_.seed(*seed);
  state_[0] = uniform(rng_, -kResetTh, kResetTh);
  state_[1] = uniform(rng_, -kResetThdot, kResetThdot);
  has_state_ = true;
  return observation();
}

StepResult Pendulum::step(const Eigen::VectorXd& action)
{
  if (!action_space_.contains(action))  // builds the message only when there is something to report
    checkAction(action_space_, action, "Pendulum-v1::step");
  if (!has_state_)
    throw InvalidArgument("Pendulum-v1::step: called before reset()");

  const double th = state_[0];
  const double thdot = state_[1];
  const double g = kGravity;
  const double m = kMass;
  const double l = kLength;
  const double dt = kDt;

  const double u = std::clamp(action[0], -kMaxTorque, kMaxTorque);
  const double th_norm = angleNormalize(th);
  const double costs = th_norm * th_norm + 0.1 * (thdot * thdot) + 0.001 * (u * u);

  double newthdot = thdot + (3 * g / (2 * l) * std::sin(th) + 3.0 / (m * (l * l)) * u) * dt;
  newthdot = std::clamp(newthdot, -kMaxSpeed, kMaxSpeed);
  const double newth = th + newthdot * dt;
  state_ << newth, newthdot;

  StepResult result;
  result.observation = observation();
  result.reward = -costs;
  result.terminated = false;
  result.truncated = false;
  return result;
}

Eigen::VectorXd Pendulum::observation() const
{
  return Eigen::Vector3d(std::cos(state_[0]), std::sin(state_[0]), state_[1]);
}

void Pendulum::setState(double th, double thdot)
{
  if (!std::isfinite(th) || !std::isfinite(thdot))
    throw InvalidArgument("Pendulum-v1::setState: state must be finite");
  state_ << th, thdot;
  has_state_ = true;
}

void Pendulum::saveState(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.writeMatrix(state_);
  out.write<uint8_t>(has_state_);
  out.writeRng(rng_);
}

void Pendulum::loadState(BinaryReader& in)
{
  in.expectTag(kTag);
  Eigen::Vector2d s;
  in.readMatrix(s);
  const bool has_state = in.read<uint8_t>() != 0;
  Rng rng;
  in.readRng(rng);
  state_ = s;
  has_state_ = has_state;
  rng_ = rng;
}

EnvPtr makePendulumV0(uint64_t seed)
{
  return std::make_unique<TimeLimit>(std::make_unique<Pendulum>(seed), 200);
}

}  // namespace snake_rl::env
