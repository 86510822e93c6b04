// NormalizeObservation wrapper.
#include "snake_rl/env/normalize_observation.h"

#include <cmath>
#include <string>

#include "snake_rl/common/serialization.h"

namespace snake_rl::env
{
namespace
{
const char* const kTag = "NormalizeObservation";

int checkedDim(const Space& inner, double clip, double epsilon)
{
  if (inner.isDiscrete())
    throw InvalidArgument("NormalizeObservation: the inner observation space is discrete");
  if (!(clip > 0.0))
    throw InvalidArgument("NormalizeObservation: clip must be positive, got " + std::to_string(clip));
  if (!(epsilon >= 0.0) || !std::isfinite(epsilon))
    throw InvalidArgument("NormalizeObservation: epsilon must be finite and >= 0, got " + std::to_string(epsilon));
  return inner.dim();
}
}  // namespace

NormalizeObservation::NormalizeObservation(EnvPtr inner, double clip, double epsilon, bool training,
                                           double count_epsilon)
  : Wrapper(std::move(inner)),
    clip_(clip),
    epsilon_(epsilon),
    training_(training),
    observation_space_(
        Space::box(Eigen::VectorXd::Constant(checkedDim(inner_->observationSpace(), clip, epsilon), -clip),
                   Eigen::VectorXd::Constant(inner_->observationSpace().dim(), clip))),
    rms_(inner_->observationSpace().dim(), count_epsilon)
{
}

Eigen::VectorXd NormalizeObservation::process(const Eigen::VectorXd& raw)
{
  if (training_ && raw.allFinite())
    rms_.update(raw);
  return normalize(raw);
}

Eigen::VectorXd NormalizeObservation::reset(std::optional<uint64_t> seed)
{
  return process(inner_->reset(seed));
}

StepResult NormalizeObservation::step(const Eigen::VectorXd& action)
{
  StepResult result = inner_->step(action);
  result.observation = process(result.observation);
  return result;
}

void NormalizeObservation::saveState(BinaryWriter& out) const
{
  out.writeTag(kTag);
  rms_.save(out);
  inner_->saveState(out);
}

void NormalizeObservation::loadState(BinaryReader& in)
{
  in.expectTag(kTag);
  // Into a copy, committed only once the inner env has loaded too.
  RunningMeanStd rms = rms_;
  rms.load(in);
  inner_->loadState(in);
  rms_ = rms;
}

}  // namespace snake_rl::env
