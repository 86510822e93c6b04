// Domain checks of SwimmerParams, so a bad value fails at construction with its field's name, not as a
// MuJoCo compile error or a silently diverging simulation.
#include "snake_rl/env/swimmer_params.h"

#include <cmath>
#include <iomanip>
#include <sstream>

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

  require(p.medium == "fluid" || p.medium == "ground", "medium", "must be fluid or ground, got '" + p.medium + "'");
  // The contacts' default time constant is 0.02 s: at gym's 0.01 s step, sliding links chatter by millimetres.
  require(p.medium == "fluid" || p.timestep <= 0.002, "timestep",
          "must be <= 0.002 s on the ground (contacts), got " + std::to_string(p.timestep) +
              "; config/*_ground.yaml use 0.001 with frame_skip 40 (the fluid's 0.04 s control period)");
  require(std::isfinite(p.ground_friction_axial) && p.ground_friction_axial > 0, "ground_friction_axial",
          "must be finite and > 0");
  require(std::isfinite(p.ground_friction_lateral) && p.ground_friction_lateral > 0, "ground_friction_lateral",
          "must be finite and > 0");
  require(p.actuation == "torque" || p.actuation == "position", "actuation",
          "must be torque or position, got '" + p.actuation + "'");
  require(std::isfinite(p.servo_kp) && p.servo_kp > 0, "servo_kp", "must be finite and > 0");
  require(std::isfinite(p.servo_kd) && p.servo_kd >= 0, "servo_kd", "must be finite and >= 0");
  require(p.task == "forward" || p.task == "velocity" || p.task == "goal", "task",
          "must be forward, velocity or goal, got '" + p.task + "'");
  require(p.heading_observation == "raw" || p.heading_observation == "sincos", "heading_observation",
          "must be raw or sincos, got '" + p.heading_observation + "'");
  const auto finite_pos = [](double x) { return std::isfinite(x) && x > 0; };
  require(std::isfinite(p.cmd_speed_min) && std::isfinite(p.cmd_speed_max) && p.cmd_speed_min <= p.cmd_speed_max,
          "cmd_speed_min", "must be finite and <= cmd_speed_max");
  require(std::isfinite(p.cmd_yaw_rate_min) && std::isfinite(p.cmd_yaw_rate_max) &&
              p.cmd_yaw_rate_min <= p.cmd_yaw_rate_max,
          "cmd_yaw_rate_min", "must be finite and <= cmd_yaw_rate_max");
  require(std::isfinite(p.cmd_zero_probability) && p.cmd_zero_probability >= 0 && p.cmd_zero_probability <= 1,
          "cmd_zero_probability", "must lie in [0, 1]");
  require(
      finite_pos(p.cmd_resample_min) && std::isfinite(p.cmd_resample_max) && p.cmd_resample_min <= p.cmd_resample_max,
      "cmd_resample_min", "must be > 0 and <= cmd_resample_max");
  require(finite_pos(p.velocity_filter_tau), "velocity_filter_tau", "must be > 0");
  require(finite_pos(p.tracking_sigma_speed), "tracking_sigma_speed", "must be > 0");
  require(finite_pos(p.tracking_sigma_yaw_rate), "tracking_sigma_yaw_rate", "must be > 0");
  require(std::isfinite(p.tracking_weight_speed), "tracking_weight_speed", "must be finite");
  require(std::isfinite(p.tracking_weight_yaw_rate), "tracking_weight_yaw_rate", "must be finite");
  require(std::isfinite(p.tracking_settle_time) && p.tracking_settle_time >= 0, "tracking_settle_time",
          "must be finite and >= 0");
  require(finite_pos(p.goal_radius), "goal_radius", "must be > 0");
  const auto factor_range = [&](double lo, double hi, const char* key)
  {
    require(finite_pos(lo) && finite_pos(hi) && lo <= hi && lo >= 0.01 && hi <= 100.0, key,
            "must be a range of factors with 0.01 <= min <= max <= 100 (1, 1: off), got [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "]");
  };
  factor_range(p.dr_viscosity_min, p.dr_viscosity_max, "dr_viscosity_min");
  factor_range(p.dr_density_min, p.dr_density_max, "dr_density_min");
  require(p.medium == "fluid" || (p.dr_viscosity_min == 1.0 && p.dr_viscosity_max == 1.0 && p.dr_density_min == 1.0 &&
                                  p.dr_density_max == 1.0),
          "dr_viscosity_min", "and dr_density_*: the ground has no fluid to randomize (medium: ground)");
  require(!p.privileged_fluid || (p.medium == "fluid" && p.viscosity > 0 && p.density > 0), "privileged_fluid",
          "needs the fluid with a positive viscosity and density (its features are log factors on them); medium is " +
              p.medium);
  factor_range(p.dr_gear_min, p.dr_gear_max, "dr_gear_min");
  factor_range(p.dr_mass_min, p.dr_mass_max, "dr_mass_min");
  require(std::isfinite(p.dr_observation_noise) && p.dr_observation_noise >= 0, "dr_observation_noise",
          "must be finite and >= 0");
  require(p.dr_action_delay_max >= 0 && p.dr_action_delay_max <= 100, "dr_action_delay_max",
          "must be in [0, 100] control periods, got " + std::to_string(p.dr_action_delay_max));
  require(finite_pos(p.goal_distance_min) && std::isfinite(p.goal_distance_max) &&
              p.goal_distance_min <= p.goal_distance_max,
          "goal_distance_min", "must be > 0 and <= goal_distance_max");
  require(std::isfinite(p.goal_progress_weight), "goal_progress_weight", "must be finite");
  require(std::isfinite(p.goal_bonus), "goal_bonus", "must be finite");
  require(p.goal_count >= 0, "goal_count", "must be >= 0 (0: no end)");
  require(std::isfinite(p.goal_observe_distance_max) && p.goal_observe_distance_max >= 0, "goal_observe_distance_max",
          "must be finite and >= 0 (0: no cap)");
  // Beyond a quarter turn per control period the clock aliases: its samples no longer tell its direction.
  require(std::isfinite(p.goal_phase_hz) && p.goal_phase_hz >= 0 && p.goal_phase_hz * p.timestep * p.frame_skip <= 0.25,
          "goal_phase_hz", "must be >= 0 (0: off) and at most a quarter turn per control period");
}

std::map<std::string, std::string> taskFieldText(SwimmerParams p)
{
  std::map<std::string, std::string> values;
  const auto text = [&values](const char* key, const auto& field, const char* /*doc*/)
  {
    std::ostringstream out;
    out << std::setprecision(17) << field;
    values[key] = out.str();
  };
  visitTaskFields(p, text);
  return values;
}

}  // namespace snake_rl::env
