// The MuJoCo swimmer as an Env: gym's Swimmer (3 links) or an N-link snake, built from a URDF. Also the
// physics core of the ROS sim node, which needs the model, the data and the accessors below.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/env/domain_randomization.h"
#include "snake_rl/env/env.h"
#include "snake_rl/env/mujoco_ptr.h"
#include "snake_rl/env/robot_model.h"
#include "snake_rl/env/swimmer_params.h"
#include "snake_rl/env/task.h"

namespace snake_rl::env
{
/// Episodes: reset(seed) puts the model at its initial pose plus uniform(-scale, scale) noise on every qpos
/// and qvel; step(action) sets ctrl = action (MuJoCo clamps it to ctrlrange), runs frame_skip physics steps
/// and returns the task's observation and reward (params.task: forward, gym's Swimmer, by default; see
/// task.h). Only the goal task has terminal states; `truncated` comes at params.max_episode_steps (1000:
/// gym's TimeLimit, so no TimeLimit wrapper is needed for the swimmer).
///
/// Divergence: if the physics blows up (MuJoCo's bad-qpos/qvel/qacc warnings, which also make MuJoCo reset
/// the data, or a non-finite state), the step returns truncated = true, reward 0 and the observation of the
/// model's initial pose (finite, so nothing downstream is poisoned); divergences() counts such episodes. The
/// caller resets as after any truncation. Steps after truncation keep simulating (gym leaves them undefined);
/// before the first reset the env sits at the initial pose at rest, RNG seeded with params.seed.
///
/// Domain randomization (params.dr_*, DomainRandomizer): at each reset the episode's fluid, motor strengths
/// and link masses are drawn and written into the model, and its action delay; every step's observation gets
/// its noise. The control cost counts the action the policy gave, not the delayed one the motors get.
///
/// params.privileged_fluid: each observation ends in the fluid's features (fluidFeatures, no noise), marked as the
/// observation space's privileged tail, for a critic only.
class Swimmer : public Env
{
public:
  /// Reads the URDF (ModelError on a bad file) and compiles the model; params are validated (InvalidArgument).
  explicit Swimmer(const std::string& urdf_path, const SwimmerParams& params = SwimmerParams());
  explicit Swimmer(const RobotModel& robot, const SwimmerParams& params = SwimmerParams());
  ~Swimmer() override;

  Swimmer(const Swimmer&) = delete;
  Swimmer& operator=(const Swimmer&) = delete;

  // ---- Env ----
  std::string name() const override { return name_; }
  const Space& observationSpace() const override { return observation_space_; }
  const Space& actionSpace() const override { return action_space_; }
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  /// Throws InvalidArgument naming the index for an action of the wrong size, NaN or Inf.
  StepResult step(const Eigen::VectorXd& action) override;
  const TaskMetrics* taskMetrics() const override { return &task_->metrics(); }
  void clearTaskMetrics() override { task_->clearMetrics(); }
  /// qpos, qvel, act, qacc_warmstart, time, step counter, divergence count, RNG, the task's state: continues
  /// bit-exactly.
  void saveState(BinaryWriter& out) const override;
  /// Throws SerializationError if the state belongs to a model of another size or is corrupt (a value that is not
  /// finite, a negative counter); the env is unchanged then.
  void loadState(BinaryReader& in) override;

  // ---- for the ROS sim node and tools ----
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  const RobotModel& robot() const { return robot_; }
  const SwimmerParams& params() const { return params_; }
  const Task& task() const { return *task_; }
  /// For an operator's commands (Task::setCommand).
  Task& mutableTask() { return *task_; }

  int numJoints() const { return task_->numJoints(); }                         // actuated joints = nu
  const std::vector<std::string>& jointNames() const { return joint_names_; }  // (nu) URDF order
  const Eigen::VectorXd& jointLower() const { return joint_lower_; }           // (nu) rad
  const Eigen::VectorXd& jointUpper() const { return joint_upper_; }           // (nu) rad
  Eigen::VectorXd jointPositions() const;                                      // (nu) rad
  Eigen::VectorXd jointVelocities() const;                                     // (nu) rad/s
  /// (nu) N m, the torque the actuators applied in the last physics step: gear * clamp(ctrl, ctrlrange) for
  /// motors, the PD law's clamped torque for servos.
  Eigen::VectorXd appliedEffort() const;
  /// Head frame pose in the world: x, y (m), yaw (rad) = qpos[0..2].
  Eigen::Vector3d basePose() const;
  /// m: the head frame's height above the plane z = 0 (0 in the fluid, where nothing moves vertically).
  double baseHeight() const;
  /// m/s: its vertical velocity (the ground's slide; 0 in the fluid).
  double baseVerticalVelocity() const;
  /// (nu) rad: the servos' current set points (actuation position), the action mapped onto each joint's range
  /// and slewed at the joint's velocity limit; empty for torque motors.
  Eigen::VectorXd servoTargets() const;
  /// The joint angle (rad) that action `a` asks a servo for: the joint range's middle + a * its half width,
  /// a clamped to [-1, 1]. For a torque motor, the action itself.
  double actionToTarget(int joint, double a) const;
  /// The inverse: the action that asks for angle `target`; outside [-1, 1] for a target beyond the joint's
  /// range (the servo then goes to the range's end). For a torque motor, `target` itself.
  double targetToAction(int joint, double target) const;
  /// Body id of the head link (its xpos/xquat are the head frame, for odom and tf).
  int headBodyId() const { return head_body_id_; }

  double simTime() const;                                          // s, mjData::time (0 at reset)
  double controlPeriod() const { return task_->controlPeriod(); }  // s, timestep * frame_skip
  int stepCount() const { return steps_; }                         // steps in the current episode (up to INT_MAX)
  int divergences() const { return divergences_; }                 // episodes cut by divergence, ever

  /// Changes the fluid at run time (MuJoCo reads opt.viscosity and opt.density every step). With the fluid
  /// randomized, it is the nominal fluid from the next episode on: the factors apply to it.
  void setFluid(double viscosity, double density);
  /// The observation of the current state as the last reset or step returned it (its noise included).
  Eigen::VectorXd observation() const;
  /// What domain randomization drew for this episode (all factors 1, no delay, when it is off).
  const DomainSample& domainSample() const { return randomizer_.sample(); }

  /// params.privileged_fluid: the observation's privileged tail, log(viscosity / nominal) and log(density /
  /// nominal) of the fluid now (the model's opt: a randomized episode's draw, a setFluid), each clipped to
  /// +-kPrivilegedFluidClip. The nominal fluid is the params' at construction (setFluid does not move it).
  Eigen::Vector2d fluidFeatures() const;

private:
  /// MuJoCo's bad qpos/qvel/qacc warnings in the data (mj_resetData zeroes them).
  int badStateWarnings() const;
  /// The state as tasks see it (x, y, yaw, joints; vx, vy, yaw rate, joint rates): MuJoCo's, or on the ground a
  /// copy without the vertical slide (in a scratch buffer: valid until the next call, not thread-safe).
  const mjtNum* taskQpos() const;
  const mjtNum* taskQvel() const;
  /// With params.privileged_fluid: the fluid's features into the last entries of a full observation.
  void writePrivileged(Eigen::VectorXd& obs) const;
  /// One physics step's servo set points: each moves toward its target by at most the joint's velocity limit.
  void slewServos(const Eigen::VectorXd& action);

  std::string name_;
  RobotModel robot_;
  SwimmerParams params_;
  MjModelPtr model_;  // before task_: a bad robot fails with the builder's ModelError first
  MjDataPtr data_;
  TaskPtr task_;
  std::vector<double> qpos_before_;  // (task nq) scratch of step(): the state the step started from, tasks' layout
  int z_slide_ = -1;                 // qpos/qvel index of the ground's vertical slide; -1 in the fluid
  int joint_offset_ = 3;             // qpos/qvel index of the first actuated joint
  mutable std::vector<double> task_qpos_;  // (task nq) scratch: the ground's state without the vertical slide
  mutable std::vector<double> task_qvel_;  // (task nv)
  bool servo_ = false;                     // actuation position
  Eigen::VectorXd servo_slew_;             // (nu) rad per physics step: velocity limit * timestep
  Space observation_space_;                // the task's, then the privileged tail (params.privileged_fluid)
  Space action_space_;
  double nominal_viscosity_ = 0.0;  // privileged_fluid: the features' reference
  double nominal_density_ = 0.0;
  std::vector<std::string> joint_names_;
  Eigen::VectorXd joint_lower_;
  Eigen::VectorXd joint_upper_;
  int head_body_id_ = -1;
  DomainRandomizer randomizer_;
  Rng rng_;
  int steps_ = 0;
  int divergences_ = 0;
};

}  // namespace snake_rl::env
