// The swimmer simulator's behaviour without ROS types: the Swimmer env plus what a sim node adds on top of it
// (a monotonic clock across episodes, command validation and counting, automatic resets, pause, the held
// command and its timeout of realtime mode). SwimmerSim (swimmer_sim.h) only converts messages and delegates
// here, so everything below is unit-tested without a master.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "snake_rl/env/swimmer.h"
#include "snake_rl/env/swimmer_params.h"

namespace snake_rl::sim
{
enum class SimMode
{
  Lockstep,  // each command advances exactly one control period
  Realtime   // a timer advances the physics with wall time, holding the latest command
};

/// "lockstep" or "realtime"; ConfigError otherwise.
SimMode parseSimMode(const std::string& text);
std::string toString(SimMode mode);

/// Everything the sim node reads from its private params (docs/ROS_API.md), with the node's defaults.
struct SimConfig
{
  std::string model;           // URDF path (the node defaults it to the package's urdf/swimmer3.urdf)
  env::SwimmerParams swimmer;  // ~timestep, ~frame_skip, ~viscosity, ~density, ~reset_noise_scale, ~seed,
                               // ~max_episode_steps; the rest keep gym's values
  SimMode mode = SimMode::Lockstep;
  double realtime_factor = 1.0;  // realtime: sim seconds per wall second
  double command_timeout = 0.5;  // realtime: wall s after the last command before the effort drops to zero
  bool publish_tf = true;
  bool publish_clock = false;         // the node defaults it to /use_sim_time
  std::string world_frame = "world";  // odom frame_id and tf parent
  std::string frame_prefix;           // prepended to the head link's name for odom/tf (several sims, one tf tree)
};

/// Throws ConfigError naming the param ("~realtime_factor must be finite and > 0, got -1").
void validate(const SimConfig& config);

/// One published state: what joint_states, odom, tf and StepInfo.observation are made of.
struct SimState
{
  uint64_t stamp_ns = 0;                // the node's monotonic sim clock, ns
  double sim_time = 0.0;                // the same in s
  uint64_t episode = 0;                 // resets since start
  int episode_step = 0;                 // steps taken in this episode
  Eigen::VectorXd joint_position;       // (nu) rad
  Eigen::VectorXd joint_velocity;       // (nu) rad/s
  Eigen::VectorXd joint_effort;         // (nu) N m, applied in the last physics step (clamped ctrl * gear)
  Eigen::Vector3d base_pose;            // head frame in the world: x, y (m), yaw (rad, unwrapped) = qpos[0..2]
  Eigen::Vector3d base_velocity;        // vx, vy (m/s, world frame), yaw rate (rad/s) = qvel[0..2]
  double base_height = 0.0;             // m, the head frame above the plane z = 0 (medium ground; 0 in the fluid)
  double base_vertical_velocity = 0.0;  // m/s (medium ground; 0 in the fluid)
  Eigen::VectorXd observation;          // (2 nu + 4) SwimmerTask's: qpos[2:] then qvel
};

struct SimCounters
{
  uint64_t steps = 0;        // control periods simulated
  uint64_t rejected = 0;     // commands of the wrong length, NaN or Inf (never applied)
  uint64_t clamped = 0;      // commands applied with some effort outside [-1, 1]
  uint64_t ignored = 0;      // valid commands refused because of pause or mode
  uint64_t divergences = 0;  // episodes cut by diverging physics
};

/// A command checked against the action space. Valid: right length, all finite, and a finite control cost.
struct CommandCheck
{
  bool valid = false;
  bool clamped = false;    // some effort lies outside [-1, 1]; the motors apply the clamped value
  std::string error;       // why it is invalid ("command has 3 efforts, expected 2")
  Eigen::VectorXd action;  // (nu) the command as sent
};

/// What became of a command (StepInfo's status constants have the same values).
enum class StepStatus : uint8_t
{
  Stepped = 0,   // applied
  Rejected = 1,  // not applied: the command is invalid (length, NaN, Inf, too many steps)
  Ignored = 2    // not applied: valid, but the sim cannot step now (paused, or stepping on demand in realtime)
};

/// What a step call did; the state it led to is state().
struct StepOutcome
{
  StepStatus status = StepStatus::Rejected;  // not Stepped: nothing changed, `message` says why
  bool accepted() const { return status == StepStatus::Stepped; }
  std::string message;
  int steps_taken = 0;
  double reward = 0.0;  // summed over steps_taken
  bool terminated = false;
  bool truncated = false;
  bool diverged = false;
  bool reset = false;                 // a new episode was started after the last step (auto_reset)
  Eigen::VectorXd final_observation;  // terminated or truncated: the observation the episode ended in
};

class SwimmerSimCore
{
public:
  /// Validates the config (ConfigError), loads the URDF and builds the model (ModelError), starts episode 0
  /// with the configured seed. The clock starts at one control period: ROS reads a zero stamp as "no time".
  explicit SwimmerSimCore(SimConfig config);

  const SimConfig& config() const { return config_; }
  const env::Swimmer& swimmer() const { return swimmer_; }
  int actionDim() const { return swimmer_.numJoints(); }
  int observationDim() const { return swimmer_.observationSpace().dim(); }
  double controlPeriod() const { return swimmer_.controlPeriod(); }
  /// The tf frame of the head pose (odom, tf): frame_prefix + the URDF's root link (base_link, or the head).
  std::string headFrame() const;

  /// Checks `command` and counts it as rejected or clamped. No state change otherwise.
  CommandCheck checkCommand(const std::vector<double>& command);

  /// Lockstep: applies `command` for max(steps, 1) control periods, stopping when the episode ends. With
  /// auto_reset a finished episode is followed at once by a new one (same stamp; the old end is in
  /// final_observation). Refused (accepted false, counted) in realtime mode, while paused or for a bad command.
  /// At most kMaxStepsPerCall control periods per call (~0.5 s of the node's time); more is rejected.
  StepOutcome step(const std::vector<double>& command, unsigned steps, bool auto_reset);
  static constexpr unsigned kMaxStepsPerCall = 10000;

  /// Realtime: checks and holds `command` from `wall_time` (s, any monotonic clock) on. Returns the check.
  CommandCheck holdCommand(const std::vector<double>& command, double wall_time);
  /// A joint_commands message in the convention of the actuation (ros_control's): normalized efforts for torque
  /// motors (returned as they are), joint position targets in rad for servos (returned as the env's actions:
  /// a target beyond the joint's range becomes an action beyond [-1, 1], clamped and counted as any). Values
  /// that are not finite, and a message of the wrong length, pass through for the command check to refuse.
  std::vector<double> jointCommandToAction(const std::vector<double>& command) const;
  /// Realtime: one control period with the held command, or zero effort if it is older than command_timeout;
  /// resets automatically after the episode ends. `timed_out` tells whether zero effort was applied.
  StepOutcome stepHeld(double wall_time, bool* timed_out = nullptr);

  /// New episode; a seed reseeds the reset-noise RNG, nullopt continues its stream. The clock advances one
  /// control period, so the new state never shares a stamp with the last one published.
  void reset(std::optional<uint64_t> seed);

  /// Throws InvalidArgument unless both are finite and >= 0; nothing changes then.
  void setFluid(double viscosity, double density);

  /// The swimmer's state (env::Swimmer::saveState: physics, step counter, RNG) as bytes, for ~save_state.
  std::string saveState() const;
  /// Puts the swimmer into a state saveState returned; counts as a new episode (episode and clock advance as
  /// for reset, the step counter and the RNG are the saved ones). Throws SerializationError for a state of
  /// another model or a corrupt one; nothing changes then.
  void loadState(const std::string& bytes);

  void setPaused(bool paused) { paused_ = paused; }
  bool paused() const { return paused_; }

  SimState state() const;
  uint64_t stampNs() const;
  double simTime() const { return static_cast<double>(clock_periods_) * controlPeriod(); }
  uint64_t episode() const { return episode_; }
  const SimCounters& counters() const { return counters_; }

private:
  /// The stepping shared by step and stepHeld; the action is valid.
  StepOutcome advance(const Eigen::VectorXd& action, unsigned steps, bool auto_reset);

  SimConfig config_;
  env::Swimmer swimmer_;
  // The clock counts control periods since start, so stamps never depend on mjData::time, which restarts at
  // each reset and also when MuJoCo resets a diverged simulation.
  uint64_t clock_periods_ = 1;
  uint64_t episode_ = 0;
  bool paused_ = false;
  SimCounters counters_;
  Eigen::VectorXd held_action_;  // (nu) realtime: the latest valid command
  double held_since_ = 0.0;      // wall s when it came
  bool has_held_ = false;
};

}  // namespace snake_rl::sim
