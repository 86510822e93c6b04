// Every parameter of the swimmer simulation and task in one struct, defaults = gym's Swimmer (v1 to v5).
// The MJCF builder reads the physics fields, SwimmerTask the task fields, Swimmer the rest.
#pragma once

#include <cstdint>
#include <string>

namespace snake_rl::env
{
struct SwimmerParams
{
  // ---- physics (MJCF) ----
  double timestep = 0.01;          // s, MuJoCo's opt.timestep
  std::string integrator = "RK4";  // MuJoCo integrator: "RK4", "Euler" or "implicit"
  double viscosity = 0.1;          // fluid viscosity (MuJoCo's inertia-box fluid model)
  double density = 4000.0;         // kg/m^3, fluid density
  double geom_density = 1000.0;    // kg/m^3, capsule density: 35.60 kg per link of radius 0.1, length 1
  double armature = 0.1;           // kg m^2, on every joint, the base's included (gym's default class)
  double gear = 150.0;             // N m per unit of ctrl: the motor torque is gear * clamp(ctrl, -1, 1)
  double ctrl_limit = 1.0;         // ctrlrange is [-ctrl_limit, ctrl_limit]; MuJoCo clamps ctrl to it

  // ---- task (SwimmerTask) ----
  int frame_skip = 4;                  // physics steps per env step: control period timestep * frame_skip
  double forward_reward_weight = 1.0;  // reward = w_fwd * dx / control_period - w_ctrl * |action|^2
  double ctrl_cost_weight = 1e-4;
  int max_episode_steps = 1000;  // truncation at this many steps (gym's TimeLimit); 0 = never

  // ---- episodes ----
  double reset_noise_scale = 0.1;  // qpos and qvel each + uniform(-scale, scale) at reset
  uint64_t seed = 0;               // the env's RNG seed until reset(seed) reseeds it
};

/// Throws InvalidArgument naming the first field outside its domain (timestep > 0, frame_skip >= 1,
/// densities and viscosity >= 0, gear != 0, ctrl_limit > 0, max_episode_steps >= 0, noise >= 0, a known integrator).
void validate(const SwimmerParams& params);

}  // namespace snake_rl::env
