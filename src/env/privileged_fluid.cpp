// The swimmer's observation with the episode's fluid appended for the critic.
#include "snake_rl/env/privileged_fluid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "snake_rl/common/error.h"
#include "snake_rl/env/swimmer.h"

namespace snake_rl::env
{
namespace
{
const Swimmer* innermostSwimmer(const Env& env)
{
  const Env* e = &env;
  if (const auto* w = dynamic_cast<const Wrapper*>(e))
    e = &w->unwrapped();
  return dynamic_cast<const Swimmer*>(e);
}
}  // namespace

PrivilegedFluid::PrivilegedFluid(EnvPtr inner) : Wrapper(std::move(inner))
{
  swimmer_ = innermostSwimmer(*inner_);
  if (swimmer_ == nullptr)
    throw InvalidArgument("privileged fluid: " + inner_->name() +
                          " is not an in-process swimmer (a ROS env's fluid lives in its sim node)");
  if (swimmer_->params().medium != "fluid")
    throw InvalidArgument("privileged fluid: the robot is on the " + swimmer_->params().medium +
                          ", which has no fluid to observe");
  if (!(swimmer_->params().viscosity > 0.0 && swimmer_->params().density > 0.0))
    throw InvalidArgument(
        "privileged fluid: the nominal viscosity and density must be positive (the features are "
        "their log factors)");
  nominal_viscosity_ = swimmer_->params().viscosity;
  nominal_density_ = swimmer_->params().density;
  const Space& in = inner_->observationSpace();
  if (in.isDiscrete() || in.privileged != 0)
    throw InvalidArgument("privileged fluid: the inner observation space must be a box without a privileged tail");
  const Eigen::Index n = in.low.size();
  Eigen::VectorXd low(n + kSize);
  Eigen::VectorXd high(n + kSize);
  low << in.low, Eigen::VectorXd::Constant(kSize, -std::numeric_limits<double>::infinity());
  high << in.high, Eigen::VectorXd::Constant(kSize, std::numeric_limits<double>::infinity());
  observation_space_ = Space::box(std::move(low), std::move(high));
  observation_space_.privileged = kSize;
}

Eigen::Vector2d PrivilegedFluid::fluidFeatures() const
{
  const mjModel* m = swimmer_->model();
  // A fluid set to 0 at run time (setFluid allows it) gives the clip, not -inf.
  const auto feature = [](double value, double nominal)
  { return std::clamp(std::log(value / nominal), -kLogClip, kLogClip); };
  return {feature(m->opt.viscosity, nominal_viscosity_), feature(m->opt.density, nominal_density_)};
}

Eigen::VectorXd PrivilegedFluid::appended(const Eigen::VectorXd& observation) const
{
  Eigen::VectorXd out(observation.size() + kSize);
  out << observation, fluidFeatures();
  return out;
}

Eigen::VectorXd PrivilegedFluid::reset(std::optional<uint64_t> seed)
{
  return appended(inner_->reset(seed));
}

StepResult PrivilegedFluid::step(const Eigen::VectorXd& action)
{
  StepResult r = inner_->step(action);
  r.observation = appended(r.observation);
  return r;
}

bool PrivilegedFluid::beginStep(const Eigen::VectorXd& action)
{
  return inner_->beginStep(action);
}

StepResult PrivilegedFluid::endStep()
{
  StepResult r = inner_->endStep();
  r.observation = appended(r.observation);
  return r;
}

}  // namespace snake_rl::env
