// A checkpoint's policy driven by the robot's state: the observation rebuilt as the env built it in training.
#include "snake_rl/train/policy.h"

#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::train
{
Policy::Policy(const std::string& checkpoint, int num_joints) : num_joints_(num_joints)
{
  if (num_joints <= 0)
    throw InvalidArgument("Policy: a robot needs at least one joint, got " + std::to_string(num_joints));
  // The agent alone, as the run built it, with the checkpoint's weights and normalizers: no trainer, no
  // training or evaluation envs, no worker threads.
  std::string payload;
  spec_ = readCheckpointSpec(checkpoint, &payload);
  run_ = parseRunConfig(parseYaml(spec_.config_yaml, checkpoint), checkpoint);
  if (run_.env == "cartpole" || run_.env == "pendulum")
    throw ConfigError(checkpoint + " is a " + run_.env + " policy: only a swimmer's or a URDF robot's drives joints");
  const env::EnvPtr probe = makeEnv(run_, spec_.seed);  // the run's spaces; it also reads format 2's env states
  if (probe->actionSpace().isDiscrete())
    throw ConfigError(checkpoint + ": " + spec_.algorithm + " (discrete actions) cannot drive joints");
  agent_ = makeAgent(run_, probe->observationSpace(), probe->actionSpace(), spec_.seed);
  agent_->setParallelEnvs(run_.trainer.num_envs);  // as the trainer set it: the saved state has one slot per env
  loadCheckpointAgent(payload, checkpoint, *agent_, *probe);
  if (spec_.action_dim != num_joints)
    throw ConfigError("the robot has " + std::to_string(num_joints) + " actuated joints, " + checkpoint +
                      "'s policy drives " + std::to_string(spec_.action_dim));
  task_ = env::makeTask(num_joints, run_.env_options.swimmer);
  if (run_.env_options.history > 0)
    history_ =
        std::make_unique<env::ObservationHistory>(run_.env_options.history, task_->observationSize(), num_joints);
  // A privileged tail (env_options.privileged_fluid) was the critic's alone: the deployed actor does not read it,
  // so it gets zeros.
  privileged_ = probe->observationSpace().privileged;
  if (observationSize() + privileged_ != spec_.observation_dim)
    throw ConfigError(
        checkpoint + "'s " + task_->name() + " task on this robot observes " + std::to_string(observationSize()) +
        " values" + (history_ ? " (with its history of " + std::to_string(history_->length()) + ")" : "") +
        (privileged_ > 0 ? " and " + std::to_string(privileged_) + " privileged ones" : "") + ", its policy " +
        std::to_string(spec_.observation_dim) + ": another robot than it was trained on");
  last_action_ = Eigen::VectorXd::Zero(num_joints);
}

Policy::~Policy() = default;

int Policy::observationSize() const
{
  return history_ ? history_->size() : task_->observationSize();
}

const Eigen::VectorXd& Policy::step(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel, bool episode_start,
                                    bool drive)
{
  const Eigen::Index n = 3 + num_joints_;
  if (qpos.size() != n || qvel.size() != n)
    throw ShapeError("Policy::step: the state has " + std::to_string(qpos.size()) + " positions and " +
                     std::to_string(qvel.size()) + " velocities, this robot " + std::to_string(n) + " each");
  if (!qpos.allFinite() || !qvel.allFinite())
    throw InvalidArgument("Policy::step: the state is not finite");
  episode_start = episode_start || !started_;
  // The task's own state follows the robot as in training: advanced from the state before under the action sent,
  // restarted when an episode starts (the body jumps back). A command task keeps the operator's command: only
  // the velocity task's filters restart, the goal task's target stays.
  if (episode_start)
  {
    if (task_->name() == "velocity")
      task_->reset(qpos.data(), qvel.data());
    agent_->evaluationEpisodeStart();  // as an evaluation episode starts: the wave's clock restarts
  }
  else
  {
    task_->advance(previous_qpos_.data(), qpos.data(), qvel.data(), last_action_);
  }
  previous_qpos_ = qpos;
  observation_ = task_->observation(qpos, qvel);
  if (history_)
  {
    // As HistoryObservation does in training: restarted with the episode, else the action sent last and the state
    // it led to.
    if (episode_start)
      history_->reset(observation_);
    else
      history_->push(last_action_, observation_);
    observation_ = history_->stacked();
  }
  if (privileged_ > 0)
  {
    const Eigen::Index n_actor = observation_.size();
    observation_.conservativeResize(n_actor + privileged_);
    observation_.tail(privileged_).setZero();
  }
  started_ = true;
  if (drive)
    last_action_ = agent_->predict(observation_, false);
  else
    last_action_.setZero();
  return last_action_;
}

}  // namespace snake_rl::train
