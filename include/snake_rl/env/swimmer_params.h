// Every parameter of the swimmer simulation and task in one struct, defaults = gym's Swimmer (v1 to v5).
// The MJCF builder reads the physics fields, SwimmerTask the task fields, Swimmer the rest.
#pragma once

#include <cstdint>
#include <map>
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
  double ctrl_limit = 1.0;         // torque: ctrlrange is [-ctrl_limit, ctrl_limit]; MuJoCo clamps ctrl to it

  // ---- medium: what the robot moves in ----
  // "fluid": gym's swimmer, no gravity, MuJoCo's inertia-box drag (viscosity, density) and no contacts.
  // "ground": a plane at z = 0 under gravity, no fluid; each link touches it through a contact pair with
  // anisotropic Coulomb friction, ground_friction_axial along the link's axis and ground_friction_lateral
  // across it (a snake's scales: lateral undulation needs lateral > axial). The base gets a vertical slide,
  // so gravity loads the contacts; tasks and observations still see the planar coordinates only. The ground needs
  // timestep <= 0.002 (config/*_ground.yaml: Euler, 0.001, frame_skip 40).
  std::string medium = "fluid";
  double ground_friction_axial = 0.03;
  double ground_friction_lateral = 0.3;

  // ---- actuation ----
  // "torque": gym's motors, torque = gear * clamp(action, -1, 1).
  // "position": position servos. The action in [-1, 1] maps linearly onto the joint's range (URDF limits) as the
  // target; a PD law servo_kp (N m / rad), servo_kd (N m s / rad) drives the joint, its torque clamped to the
  // URDF's effort, and the target slews at most at the URDF's velocity limit (a servo's profile velocity).
  std::string actuation = "torque";
  double servo_kp = 1000.0;
  double servo_kd = 100.0;

  // ---- task (SwimmerTask) ----
  int frame_skip = 4;                  // physics steps per env step: control period timestep * frame_skip
  double forward_reward_weight = 1.0;  // reward = w_fwd * dx / control_period - w_ctrl * |action|^2
  double ctrl_cost_weight = 1e-4;
  int max_episode_steps = 1000;  // truncation at this many steps (gym's TimeLimit); 0 = never

  // ---- which task (task.h): forward | velocity | goal ----
  std::string task = "forward";

  // ---- forward task (SwimmerTask) ----
  // The yaw of the head in the observation. "raw": gym's qpos[2], the unwrapped angle, which grows without
  // bound as the swimmer turns (after a full circle the same pose reads 2 pi larger, a state the networks have
  // never seen). "sincos": cos(yaw), sin(yaw), bounded and continuous (one more entry).
  std::string heading_observation = "raw";

  // ---- velocity task (VelocityTask): commands drawn per episode and at random times ----
  double cmd_speed_min = 0.0;            // m/s, commanded forward speed in [min, max]
  double cmd_speed_max = 0.2;            // m/s
  double cmd_yaw_rate_min = -0.15;       // rad/s, commanded yaw rate in [min, max] (+: counter-clockwise, left)
  double cmd_yaw_rate_max = 0.15;        // rad/s
  double cmd_zero_probability = 0.1;     // a drawn command is (0, 0) with this probability
  double cmd_resample_min = 5.0;         // s until the next command: uniform in [min, max]
  double cmd_resample_max = 15.0;        // s
  double velocity_filter_tau = 1.0;      // s: measured speed and yaw rate are low-passes with this time constant
  double tracking_sigma_speed = 0.1;     // m/s, width of the speed term: w exp(-(e / sigma)^2)
  double tracking_sigma_yaw_rate = 0.3;  // rad/s: wider, so the yaw swing of a fast stroke does not veto swimming
  double tracking_weight_speed = 1.0;
  double tracking_weight_yaw_rate = 0.5;
  double tracking_settle_time = 5.0;  // s after a command change (or a reset) before the settled metrics count

  // ---- goal task (GoalTask): targets in the world, a new one when one is reached ----
  double goal_radius = 0.5;                // m: reached when the head frame origin is this close
  double goal_distance_min = 1.5;          // m from the head, uniform in [min, max], any direction
  double goal_distance_max = 6.0;          // m
  double goal_progress_weight = 1.0;       // reward = w * (distance before - after) / control_period + bonus
  double goal_bonus = 10.0;                // reward for reaching a target
  int goal_count = 0;                      // the episode ends (terminated) after this many targets; 0 = never
  double goal_observe_distance_max = 0.0;  // m: the observed distance saturates here; 0: no cap
  double goal_phase_hz = 0.0;              // Hz: observe (cos, sin) of a clock running at this rate; 0: off

  // ---- domain randomization (DomainRandomizer): drawn per episode at reset; every one off by default ----
  // Factors on the nominal value, log-uniform in [min, max]; min = max = 1 switches one off.
  double dr_viscosity_min = 1.0;  // fluid viscosity
  double dr_viscosity_max = 1.0;
  double dr_density_min = 1.0;  // fluid density
  double dr_density_max = 1.0;
  double dr_gear_min = 1.0;  // motor strength, one factor per motor
  double dr_gear_max = 1.0;
  double dr_mass_min = 1.0;  // link mass (and inertia), one factor per link
  double dr_mass_max = 1.0;
  double dr_observation_noise = 0.0;  // std of Gaussian noise on every observation entry, every step; 0: off
  int dr_action_delay_max = 0;        // the actions reach the motors d periods late, d uniform in {0..max}

  // ---- privileged observations (an asymmetric actor-critic) ----
  // true: every observation ends in log(v / viscosity) and log(rho / density), v and rho the fluid the robot moves
  // in now (a randomized episode's, a setFluid's), each clipped to +-10, marked as the observation space's
  // privileged tail (Space::privileged = 2): PPO's critic reads it, its actor never. Fluid only.
  bool privileged_fluid = false;

  // ---- episodes ----
  double reset_noise_scale = 0.1;  // qpos and qvel each + uniform(-scale, scale) at reset
  uint64_t seed = 0;               // the env's RNG seed until reset(seed) reseeds it
};

/// privileged_fluid: the entries it adds after the task's observation, and the clip of each.
constexpr int kPrivilegedFluidSize = 2;
constexpr double kPrivilegedFluidClip = 10.0;

/// The fields the learner and a ROS sim must agree on, with their keys (env_options.<key> in a run config, ~<key> on
/// the sim node): the task's, the medium and actuation, and domain randomization. One list for both sides.
template <class V>
void visitTaskFields(SwimmerParams& p, V& v)
{
  v("task", p.task, "forward | velocity | goal (include/snake_rl/env/task.h)");
  v("heading_observation", p.heading_observation,
    "forward: the yaw as gym's unwrapped angle (raw) or as cos, sin (sincos: bounded, one more entry)");
  v("cmd_speed_min", p.cmd_speed_min, "velocity: commanded speed range, m/s");
  v("cmd_speed_max", p.cmd_speed_max, "velocity: commanded speed range, m/s");
  v("cmd_yaw_rate_min", p.cmd_yaw_rate_min, "velocity: commanded yaw rate range, rad/s (+: left)");
  v("cmd_yaw_rate_max", p.cmd_yaw_rate_max, "velocity: commanded yaw rate range, rad/s (+: left)");
  v("cmd_zero_probability", p.cmd_zero_probability, "velocity: probability of a (0, 0) command");
  v("cmd_resample_min", p.cmd_resample_min, "velocity: s until the next command, uniform in [min, max]");
  v("cmd_resample_max", p.cmd_resample_max, "velocity: s until the next command, uniform in [min, max]");
  v("velocity_filter_tau", p.velocity_filter_tau, "velocity: low-pass time constant of the measures, s");
  v("tracking_sigma_speed", p.tracking_sigma_speed, "velocity: width of the speed reward term, m/s");
  v("tracking_sigma_yaw_rate", p.tracking_sigma_yaw_rate, "velocity: width of the yaw reward term, rad/s");
  v("tracking_weight_speed", p.tracking_weight_speed, "velocity: weight of the speed reward term");
  v("tracking_weight_yaw_rate", p.tracking_weight_yaw_rate, "velocity: weight of the yaw reward term");
  v("tracking_settle_time", p.tracking_settle_time, "velocity: s after a command change the settled metrics skip");
  v("goal_radius", p.goal_radius, "goal: reached within this distance, m");
  v("goal_distance_min", p.goal_distance_min, "goal: new targets this far from the head, m");
  v("goal_distance_max", p.goal_distance_max, "goal: new targets this far from the head, m");
  v("goal_progress_weight", p.goal_progress_weight, "goal: reward per m/s of approach");
  v("goal_bonus", p.goal_bonus, "goal: reward for reaching a target");
  v("goal_count", p.goal_count, "goal: episode ends after this many targets; 0: never");
  v("goal_observe_distance_max", p.goal_observe_distance_max,
    "goal: the observed distance saturates at this, m (farther targets look this far); 0: no cap");
  v("goal_phase_hz", p.goal_phase_hz,
    "goal: observe cos, sin of a clock at this rate (Hz) from the episode's start, two more entries; 0: off");
  v("medium", p.medium, "fluid | ground: swim in the fluid, or crawl on a plane with anisotropic friction");
  v("ground_friction_axial", p.ground_friction_axial, "ground: friction coefficient along each link's axis");
  v("ground_friction_lateral", p.ground_friction_lateral, "ground: friction coefficient across each link");
  v("actuation", p.actuation, "torque | position: motors (effort in [-1, 1]) or position servos (PD, URDF limits)");
  v("servo_kp", p.servo_kp, "position: servo stiffness, N m / rad");
  v("servo_kd", p.servo_kd, "position: servo damping, N m s / rad");
  v("dr_viscosity_min", p.dr_viscosity_min, "randomization: viscosity factor per episode, log-uniform in [min, max]");
  v("dr_viscosity_max", p.dr_viscosity_max, "randomization: viscosity factor per episode, log-uniform in [min, max]");
  v("dr_density_min", p.dr_density_min, "randomization: density factor per episode, log-uniform in [min, max]");
  v("dr_density_max", p.dr_density_max, "randomization: density factor per episode, log-uniform in [min, max]");
  v("dr_gear_min", p.dr_gear_min, "randomization: gear factor per motor and episode, log-uniform in [min, max]");
  v("dr_gear_max", p.dr_gear_max, "randomization: gear factor per motor and episode, log-uniform in [min, max]");
  v("dr_mass_min", p.dr_mass_min, "randomization: mass factor per link and episode, log-uniform in [min, max]");
  v("dr_mass_max", p.dr_mass_max, "randomization: mass factor per link and episode, log-uniform in [min, max]");
  v("dr_observation_noise", p.dr_observation_noise, "randomization: observation noise std per entry and step");
  v("dr_action_delay_max", p.dr_action_delay_max, "randomization: action delay per episode, 0 to this many periods");
  v("privileged_fluid", p.privileged_fluid,
    "fluid: end every observation in the log fluid factors, for PPO's critic only (the actor never reads them)");
}

/// The fields of visitTaskFields as text (17 significant digits), key by key: for comparing a learner's with a
/// sim's and naming what differs.
std::map<std::string, std::string> taskFieldText(SwimmerParams p);

/// Throws InvalidArgument naming the first field outside its domain (timestep > 0, frame_skip >= 1,
/// densities and viscosity >= 0, gear != 0, ctrl_limit > 0, max_episode_steps >= 0, noise >= 0, a known integrator).
void validate(const SwimmerParams& params);

}  // namespace snake_rl::env
