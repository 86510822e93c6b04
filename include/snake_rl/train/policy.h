// A trained policy loaded from a checkpoint: what a deploy loop needs, without ROS. It rebuilds the observation the
// policy was trained on from the robot's state alone, as the env did in training: the checkpoint's task (with its
// params) observes the planar state, its own state (the velocity task's speed filters) is advanced under the action
// sent, and a policy trained with an observation history sees the stack of observations and actions. Its action is
// the deterministic one (the agent's act without exploration), normalized to [-1, 1] per joint. Only the agent is
// loaded (loadCheckpointAgent): no trainer, no worker threads, and no env beyond the one that gives the run's spaces.
//
// The ROS deploy loop (node snake_deploy, ros/deploy_node.h) turns joint_states and odom into the state, and the action
// into joint_commands; a test drives it from the in-process env and gets the evaluation's actions bit for bit.
#pragma once

#include <Eigen/Core>

#include <memory>
#include <string>

#include "snake_rl/env/observation_history.h"
#include "snake_rl/env/task.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/train/checkpoint.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::train
{
class Policy
{
public:
  /// Loads `checkpoint` for a robot with `num_joints` actuated joints. Throws IoError / SerializationError for a
  /// missing or bad file, ConfigError for a policy with discrete actions (it cannot drive joints), a checkpoint of
  /// another env than a swimmer or URDF robot, or a robot other than the one it was trained on (another number of
  /// joints, so another observation).
  Policy(const std::string& checkpoint, int num_joints);
  ~Policy();
  Policy(const Policy&) = delete;
  Policy& operator=(const Policy&) = delete;

  const RunSpec& spec() const { return spec_; }
  const RunConfig& runConfig() const { return run_; }
  const env::SwimmerParams& swimmerParams() const { return run_.env_options.swimmer; }
  int numJoints() const { return num_joints_; }
  /// The checkpoint's task: its name, and for the command tasks setCommand() (the operator's command).
  env::Task& task() { return *task_; }
  const env::Task& task() const { return *task_; }
  /// Observations per step the policy takes (the task's, or the history's stack), without the zeros that stand in
  /// for a privileged tail (env_options.privileged_fluid: the critic's alone).
  int observationSize() const;

  /// One control step at the robot's state: qpos (3 + n: x, y, yaw, the joints) and qvel (3 + n), the planar
  /// coordinates of env::Swimmer's tasks. `episode_start`: the state begins an episode (the sim reset the body),
  /// so the velocity task's filters and the history restart, as at an env reset; the first state is one too.
  /// With `drive` the policy's action, else zeros (a stopped robot; the task and the history still see the
  /// zero action it gets). Returns the action, valid until the next step. Throws ShapeError for a state of the
  /// wrong size and InvalidArgument for one that is not finite.
  const Eigen::VectorXd& step(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel, bool episode_start, bool drive);
  /// The action of the last step (zeros before the first).
  const Eigen::VectorXd& lastAction() const { return last_action_; }
  /// The observation of the last step, as the policy saw it (a privileged tail as zeros, which the actor ignores).
  const Eigen::VectorXd& lastObservation() const { return observation_; }

private:
  RunSpec spec_;
  RunConfig run_;
  int num_joints_;
  rl::AgentPtr agent_;
  env::TaskPtr task_;
  std::unique_ptr<env::ObservationHistory> history_;
  int privileged_ = 0;  // trailing zeros the observation gets for a privileged tail
  bool started_ = false;
  Eigen::VectorXd previous_qpos_;
  Eigen::VectorXd last_action_;
  Eigen::VectorXd observation_;
};

}  // namespace snake_rl::train
