// Privileged observations for an asymmetric actor-critic (Pinto et al. 2018): the swimmer's observation with
// the fluid the episode swims in appended, for the critic only. Under domain randomization the returns of an
// episode depend on its water (dense water is fast), which a critic blind to it must credit to the actions.
#pragma once

#include "snake_rl/env/wrapper.h"

namespace snake_rl::env
{
class Swimmer;

/// Appends log(viscosity / nominal viscosity) and log(density / nominal density) of the fluid the swimmer
/// moves in now (its model's opt, so a randomized episode's draw and a mid-episode setFluid both show) to
/// every observation, and marks them in the observation space as its privileged tail (Space::privileged = 2,
/// bounds +-inf). The nominal fluid is the swimmer's params when the wrapper is built (the config's fluid; a later
/// setFluid moves the swimmer's nominal, not this reference). Stateless: saveState and loadState forward.
class PrivilegedFluid : public Wrapper
{
public:
  static constexpr int kSize = 2;
  /// Each feature is clipped to +-kLogClip (a fluid set to 0 would give -inf).
  static constexpr double kLogClip = 10.0;

  /// Throws InvalidArgument unless the innermost env is a Swimmer in the fluid medium with a positive nominal
  /// viscosity and density, or if the inner observation space is not a box or already has a privileged tail.
  explicit PrivilegedFluid(EnvPtr inner);

  const Space& observationSpace() const override { return observation_space_; }
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  StepResult step(const Eigen::VectorXd& action) override;
  bool beginStep(const Eigen::VectorXd& action) override;
  StepResult endStep() override;

  /// The tail for the swimmer's fluid now.
  Eigen::Vector2d fluidFeatures() const;

private:
  Eigen::VectorXd appended(const Eigen::VectorXd& observation) const;

  const Swimmer* swimmer_ = nullptr;
  double nominal_viscosity_ = 0.0;
  double nominal_density_ = 0.0;
  Space observation_space_;
};

}  // namespace snake_rl::env
