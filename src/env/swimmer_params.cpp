// Domain checks of SwimmerParams, so a bad value fails at construction with its field's name, not as a
// MuJoCo compile error or a silently diverging simulation.
#include "snake_rl/env/swimmer_params.h"

#include <cmath>

#include "snake_rl/common/error.h"

namespace snake_rl::env
{
namespace
{
void require(bool ok, const char* field, const std::string& what)
{
  if (!ok)
    throw InvalidArgument(std::string("SwimmerParams.") + field + " " + what);
}
}  // namespace

void validate(const SwimmerParams& p)
{
  require(std::isfinite(p.timestep) && p.timestep > 0, "timestep",
          "must be positive, got " + std::to_string(p.timestep));
  require(p.integrator == "RK4" || p.integrator == "Euler" || p.integrator == "implicit", "integrator",
          "must be RK4, Euler or implicit, got '" + p.integrator + "'");
  require(std::isfinite(p.viscosity) && p.viscosity >= 0, "viscosity", "must be >= 0");
  require(std::isfinite(p.density) && p.density >= 0, "density", "must be >= 0");
  require(std::isfinite(p.geom_density) && p.geom_density > 0, "geom_density", "must be positive");
  require(std::isfinite(p.armature) && p.armature >= 0, "armature", "must be >= 0");
  require(std::isfinite(p.gear) && p.gear != 0, "gear", "must be finite and non-zero");
  require(std::isfinite(p.ctrl_limit) && p.ctrl_limit > 0, "ctrl_limit", "must be positive");
  require(p.frame_skip >= 1, "frame_skip", "must be >= 1, got " + std::to_string(p.frame_skip));
  require(std::isfinite(p.forward_reward_weight), "forward_reward_weight", "must be finite");
  require(std::isfinite(p.ctrl_cost_weight), "ctrl_cost_weight", "must be finite");
  require(p.max_episode_steps >= 0, "max_episode_steps", "must be >= 0 (0: no limit)");
  require(std::isfinite(p.reset_noise_scale) && p.reset_noise_scale >= 0, "reset_noise_scale", "must be >= 0");
}

}  // namespace snake_rl::env
