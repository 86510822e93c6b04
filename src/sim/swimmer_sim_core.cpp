// The sim node's behaviour on top of the Swimmer env: clock, command checks, resets, pause, held command.
#include "snake_rl/sim/swimmer_sim_core.h"

#include <cmath>
#include <sstream>
#include <utility>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl::sim
{
namespace
{
std::string num(double x)
{
  std::ostringstream out;
  out << x;
  return out.str();
}

void require(bool ok, const std::string& param, const std::string& what)
{
  if (!ok)
    throw ConfigError("~" + param + " " + what);
}

/// Validates before building, so a bad param fails as a ConfigError naming the param rather than as the env's
/// own error about a SwimmerParams field.
env::Swimmer makeSwimmer(const SimConfig& config)
{
  validate(config);
  return env::Swimmer(config.model, config.swimmer);
}
}  // namespace

SimMode parseSimMode(const std::string& text)
{
  if (text == "lockstep")
    return SimMode::Lockstep;
  if (text == "realtime")
    return SimMode::Realtime;
  throw ConfigError("~mode must be 'lockstep' or 'realtime', got '" + text + "'");
}

std::string toString(SimMode mode)
{
  return mode == SimMode::Lockstep ? "lockstep" : "realtime";
}

void validate(const SimConfig& c)
{
  require(!c.model.empty(), "model", "is empty");
  require(std::isfinite(c.realtime_factor) && c.realtime_factor > 0, "realtime_factor",
          "must be finite and > 0, got " + num(c.realtime_factor));
  require(std::isfinite(c.command_timeout) && c.command_timeout > 0, "command_timeout",
          "must be finite and > 0 s, got " + num(c.command_timeout));
  require(!c.world_frame.empty(), "world_frame", "is empty");
  const env::SwimmerParams& p = c.swimmer;
  require(std::isfinite(p.timestep) && p.timestep > 0, "timestep", "must be finite and > 0 s, got " + num(p.timestep));
  require(p.frame_skip >= 1, "frame_skip", "must be >= 1, got " + std::to_string(p.frame_skip));
  require(std::isfinite(p.viscosity) && p.viscosity >= 0, "viscosity",
          "must be finite and >= 0, got " + num(p.viscosity));
  require(std::isfinite(p.density) && p.density >= 0, "density", "must be finite and >= 0, got " + num(p.density));
  require(std::isfinite(p.reset_noise_scale) && p.reset_noise_scale >= 0, "reset_noise_scale",
          "must be finite and >= 0, got " + num(p.reset_noise_scale));
  require(p.max_episode_steps >= 0, "max_episode_steps",
          "must be >= 0 (0: no limit), got " + std::to_string(p.max_episode_steps));
  // The remaining fields are not params; the env checks them all the same.
  try
  {
    env::validate(p);
  }
  catch (const InvalidArgument& e)
  {
    throw ConfigError(e.what());
  }
}

SwimmerSimCore::SwimmerSimCore(SimConfig config) : config_(std::move(config)), swimmer_(makeSwimmer(config_))
{
  held_action_ = Eigen::VectorXd::Zero(actionDim());
  swimmer_.reset(config_.swimmer.seed);
}

std::string SwimmerSimCore::headFrame() const
{
  // The URDF's root frame: tf's tree needs the sim's world -> robot transform to end at the root, and a
  // frame-only base_link sits exactly at the head frame's origin.
  const env::RobotModel& robot = swimmer_.robot();
  return config_.frame_prefix + (robot.base_link.empty() ? robot.links.front().name : robot.base_link);
}

uint64_t SwimmerSimCore::stampNs() const
{
  // Rounded from the exact product rather than summed per period, so no rounding error accumulates.
  return static_cast<uint64_t>(std::llround(simTime() * 1e9));
}

CommandCheck SwimmerSimCore::checkCommand(const std::vector<double>& command)
{
  CommandCheck check;
  const int n = actionDim();
  if (static_cast<int>(command.size()) != n)
  {
    check.error = "command has " + std::to_string(command.size()) + " efforts, expected " + std::to_string(n) +
                  " (one per actuated joint)";
    ++counters_.rejected;
    return check;
  }
  check.action = Eigen::Map<const Eigen::VectorXd>(command.data(), n);
  for (int i = 0; i < n; ++i)
  {
    if (!std::isfinite(command[i]))
    {
      check.error = "command[" + std::to_string(i) + "] is " + num(command[i]);
      ++counters_.rejected;
      return check;
    }
    if (std::abs(command[i]) > config_.swimmer.ctrl_limit)
      check.clamped = true;
  }
  // The reward charges the command as sent (gym's control cost), so an absurdly large finite effort would
  // give an infinite reward: refuse it rather than poison the learner.
  if (!std::isfinite(swimmer_.task().ctrlCost(check.action)))
  {
    check.error = "command is too large: its control cost is not finite";
    ++counters_.rejected;
    return check;
  }
  check.valid = true;
  if (check.clamped)
    ++counters_.clamped;
  return check;
}

StepOutcome SwimmerSimCore::step(const std::vector<double>& command, unsigned steps, bool auto_reset)
{
  StepOutcome outcome;
  const CommandCheck check = checkCommand(command);
  if (!check.valid)
  {
    outcome.message = "rejected: " + check.error;
    return outcome;
  }
  if (steps > kMaxStepsPerCall)
  {
    outcome.message = "rejected: " + std::to_string(steps) + " steps in one call, at most " +
                      std::to_string(kMaxStepsPerCall) + " (the call would hold the node that long)";
    return outcome;
  }
  if (config_.mode != SimMode::Lockstep)
  {
    ++counters_.ignored;
    outcome.status = StepStatus::Ignored;
    outcome.message = "ignored: stepping on demand needs mode lockstep (this node runs realtime)";
    return outcome;
  }
  if (paused_)
  {
    ++counters_.ignored;
    outcome.status = StepStatus::Ignored;
    outcome.message = "ignored: the simulation is paused";
    return outcome;
  }
  outcome = advance(check.action, steps == 0 ? 1 : steps, auto_reset);
  if (check.clamped)
    outcome.message = "efforts clamped to [-1, 1]" + (outcome.message.empty() ? "" : "; " + outcome.message);
  return outcome;
}

CommandCheck SwimmerSimCore::holdCommand(const std::vector<double>& command, double wall_time)
{
  CommandCheck check = checkCommand(command);
  if (check.valid)
  {
    held_action_ = check.action;
    held_since_ = wall_time;
    has_held_ = true;
  }
  return check;
}

StepOutcome SwimmerSimCore::stepHeld(double wall_time, bool* timed_out)
{
  if (paused_)
  {
    StepOutcome outcome;
    outcome.status = StepStatus::Ignored;
    outcome.message = "ignored: the simulation is paused";
    return outcome;
  }
  const bool fresh = has_held_ && wall_time - held_since_ <= config_.command_timeout;
  if (timed_out)
    *timed_out = !fresh;
  if (fresh)
    return advance(held_action_, 1, true);
  return advance(Eigen::VectorXd::Zero(actionDim()), 1, true);
}

StepOutcome SwimmerSimCore::advance(const Eigen::VectorXd& action, unsigned steps, bool auto_reset)
{
  StepOutcome outcome;
  outcome.status = StepStatus::Stepped;
  for (unsigned k = 0; k < steps; ++k)
  {
    const int divergences_before = swimmer_.divergences();
    const env::StepResult result = swimmer_.step(action);
    ++clock_periods_;
    ++counters_.steps;
    ++outcome.steps_taken;
    outcome.reward += result.reward;
    if (swimmer_.divergences() != divergences_before)
    {
      outcome.diverged = true;
      ++counters_.divergences;
    }
    if (result.terminated || result.truncated)
    {
      outcome.terminated = result.terminated;
      outcome.truncated = result.truncated;
      outcome.final_observation = result.observation;
      break;
    }
  }
  if (outcome.diverged)
    outcome.message = "the physics diverged: episode truncated";
  if ((outcome.terminated || outcome.truncated) && auto_reset)
  {
    // The new episode takes the step's stamp: the ended state is reported only through final_observation.
    swimmer_.reset(std::nullopt);
    ++episode_;
    outcome.reset = true;
    outcome.message += std::string(outcome.message.empty() ? "" : "; ") + "episode ended, new episode " +
                       std::to_string(episode_) + " started";
  }
  return outcome;
}

void SwimmerSimCore::reset(std::optional<uint64_t> seed)
{
  swimmer_.reset(seed);
  ++episode_;
  ++clock_periods_;
}

void SwimmerSimCore::setFluid(double viscosity, double density)
{
  swimmer_.setFluid(viscosity, density);
  config_.swimmer.viscosity = viscosity;
  config_.swimmer.density = density;
}

std::string SwimmerSimCore::saveState() const
{
  BinaryWriter out;
  swimmer_.saveState(out);
  return out.release();
}

void SwimmerSimCore::loadState(const std::string& bytes)
{
  BinaryReader in(bytes, "swimmer_sim ~load_state");
  // Swimmer::loadState reads everything before it changes anything; bytes left over mean foreign data, so the
  // state before is put back.
  const std::string before = saveState();
  swimmer_.loadState(in);
  if (!in.atEnd())
  {
    BinaryReader undo(before, "swimmer_sim ~load_state (undo)");
    swimmer_.loadState(undo);
    in.fail(std::to_string(in.remaining()) + " bytes left over after the state");
  }
  ++episode_;
  ++clock_periods_;
}

SimState SwimmerSimCore::state() const
{
  const mjData* d = swimmer_.data();
  SimState s;
  s.stamp_ns = stampNs();
  s.sim_time = simTime();
  s.episode = episode_;
  s.episode_step = swimmer_.stepCount();
  s.joint_position = swimmer_.jointPositions();
  s.joint_velocity = swimmer_.jointVelocities();
  s.joint_effort = swimmer_.appliedEffort();
  s.base_pose = swimmer_.basePose();
  s.base_velocity = Eigen::Vector3d(d->qvel[0], d->qvel[1], d->qvel[2]);
  s.base_height = swimmer_.baseHeight();
  s.base_vertical_velocity = swimmer_.baseVerticalVelocity();
  s.observation = swimmer_.observation();  // as the last step returned it, observation noise included
  return s;
}

std::vector<double> SwimmerSimCore::jointCommandToAction(const std::vector<double>& command) const
{
  if (swimmer_.params().actuation != "position" || static_cast<int>(command.size()) != swimmer_.numJoints())
    return command;
  std::vector<double> action(command.size());
  for (size_t i = 0; i < command.size(); ++i)
    action[i] = std::isfinite(command[i]) ? swimmer_.targetToAction(static_cast<int>(i), command[i]) : command[i];
  return action;
}

}  // namespace snake_rl::sim
