// The swimmer env: MuJoCo physics from the URDF-built model, SwimmerTask's observation and reward.
#include "snake_rl/env/swimmer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <utility>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/mjcf_builder.h"
#include "snake_rl/env/servo.h"

namespace snake_rl::env
{
namespace
{
constexpr const char* kStateTag = "snake_rl.env.Swimmer/2";
constexpr const char* kStateTagV1 = "snake_rl.env.Swimmer/1";  // before tasks had state: forward only

// MuJoCo's default warning handler appends to MUJOCO_LOG.TXT in the working directory (the repo, a run
// directory); ours prints to stderr only. Installed once, and only if the process has not set its own.
void warningToStderr(const char* msg)
{
  std::fprintf(stderr, "MuJoCo warning: %s\n", msg);
}

void installWarningHandler()
{
  static std::once_flag once;
  std::call_once(once,
                 []
                 {
                   if (!mju_user_warning)
                     mju_user_warning = warningToStderr;
                 });
}

/// ++n, stopping at INT_MAX: an episode without a step limit (or a loaded state) may reach it, and int overflow is
/// undefined.
void countUp(int& n)
{
  if (n < std::numeric_limits<int>::max())
    ++n;
}

/// `n` values of `src` without the one at `skip`, into `out` (n - 1 entries).
const mjtNum* without(const mjtNum* src, int n, int skip, std::vector<double>& out)
{
  std::copy(src, src + skip, out.begin());
  std::copy(src + skip + 1, src + n, out.begin() + skip);
  return out.data();
}

bool allFinite(const mjtNum* x, int n)
{
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x[i]))
      return false;
  return true;
}
}  // namespace

Swimmer::Swimmer(const std::string& urdf_path, const SwimmerParams& params) : Swimmer(loadRobotModel(urdf_path), params)
{
}

Swimmer::Swimmer(const RobotModel& robot, const SwimmerParams& params)
  : name_("Swimmer(" + robot.name + ")"),
    robot_(robot),
    params_(params),
    model_(buildSwimmerModel(robot, params)),
    task_(makeTask(robot.numJoints(), params)),
    randomizer_(params, *model_, task_->observationSize()),
    rng_(params.seed)
{
  installWarningHandler();
  data_.reset(mj_makeData(model_.get()));
  if (!data_)
    throw ModelError(robot_.source + ": mj_makeData failed");
  const mjModel* m = model_.get();
  if (params_.medium == "ground")
  {
    z_slide_ = mj_name2id(m, mjOBJ_JOINT, kBaseSlideZ);
    joint_offset_ = 4;
  }
  const int extra = z_slide_ >= 0 ? 1 : 0;
  if (m->nq != task_->nq() + extra || m->nv != task_->nv() + extra || m->nu != task_->numJoints())
    throw ModelError(robot_.source + ": compiled model has nq " + std::to_string(m->nq) + ", nv " +
                     std::to_string(m->nv) + ", nu " + std::to_string(m->nu) + ", expected " +
                     std::to_string(task_->nq() + extra) + ", " + std::to_string(task_->nv() + extra) + ", " +
                     std::to_string(task_->numJoints()));
  observation_space_ = task_->observationSpace();
  if (params_.privileged_fluid)
  {
    // The fluid's features after the task's entries, for a critic only.
    observation_space_ = withPrivilegedFluid(observation_space_);
    nominal_viscosity_ = params_.viscosity;
    nominal_density_ = params_.density;
  }
  action_space_ = task_->actionSpace();
  qpos_before_.assign(static_cast<size_t>(task_->nq()), 0.0);
  task_qpos_.assign(static_cast<size_t>(task_->nq()), 0.0);
  task_qvel_.assign(static_cast<size_t>(task_->nv()), 0.0);
  servo_ = params_.actuation == "position";
  if (servo_)
  {
    servo_slew_.resize(m->nu);
    for (int i = 0; i < m->nu; ++i)
      servo_slew_[i] = robot_.joints[i].velocity * m->opt.timestep;
  }
  joint_lower_.resize(robot_.numJoints());
  joint_upper_.resize(robot_.numJoints());
  for (int i = 0; i < robot_.numJoints(); ++i)
  {
    joint_names_.push_back(robot_.joints[i].name);
    joint_lower_[i] = robot_.joints[i].lower;
    joint_upper_[i] = robot_.joints[i].upper;
  }
  head_body_id_ = mj_name2id(m, mjOBJ_BODY, robot_.links.front().name.c_str());
  // A valid state before the first reset: the initial pose at rest.
  mj_forward(m, data_.get());
}

Swimmer::~Swimmer() = default;

int Swimmer::badStateWarnings() const
{
  const mjData* d = data_.get();
  return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number + d->warning[mjWARN_BADQACC].number;
}

Eigen::VectorXd Swimmer::reset(std::optional<uint64_t> seed)
{
  if (seed)
  {
    rng_.seed(*seed);
    task_->seed(*seed);
    randomizer_.seed(*seed);
  }
  mjModel* m = model_.get();
  mjData* d = data_.get();
  randomizer_.beginEpisode(m, d);
  mj_resetData(m, d);
  // gym's order: all qpos draws, then all qvel draws. The ground's vertical slide starts at rest on the plane.
  const double s = params_.reset_noise_scale;
  for (int i = 0; i < m->nq; ++i)
    d->qpos[i] = m->qpos0[i] + (i == z_slide_ ? 0.0 : uniform(rng_, -s, s));
  for (int i = 0; i < m->nv; ++i)
    d->qvel[i] = i == z_slide_ ? 0.0 : uniform(rng_, -s, s);
  // A servo holds the pose it wakes up in.
  if (servo_)
    for (int i = 0; i < m->nu; ++i)
      d->ctrl[i] =
          std::clamp(d->qpos[joint_offset_ + i], m->actuator_ctrlrange[2 * i], m->actuator_ctrlrange[2 * i + 1]);
  mj_forward(m, d);
  steps_ = 0;
  task_->reset(taskQpos(), taskQvel());
  Eigen::VectorXd obs(observation_space_.dim());
  task_->observe(taskQpos(), taskQvel(), obs.data());
  randomizer_.addNoise(obs.data(), task_->observationSize());
  writePrivileged(obs);
  return obs;
}

StepResult Swimmer::step(const Eigen::VectorXd& action)
{
  checkAction(action_space_, action, name_);
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const Eigen::VectorXd& applied = randomizer_.delayed(action);
  if (!servo_)
    for (int i = 0; i < m->nu; ++i)
      d->ctrl[i] = applied[i];
  const mjtNum* before = taskQpos();
  std::copy(before, before + task_->nq(), qpos_before_.begin());
  const int warnings_before = badStateWarnings();
  for (int k = 0; k < params_.frame_skip; ++k)
  {
    if (servo_)
      slewServos(applied);
    mj_step(m, d);
  }
  countUp(steps_);

  StepResult result;
  result.observation.resize(observation_space_.dim());
  // MuJoCo resets the data itself on a bad qpos/qvel/qacc and only counts a warning, so the warnings are
  // the primary signal; the finiteness check catches what slipped through within the last step.
  if (badStateWarnings() != warnings_before || !allFinite(d->qpos, m->nq) || !allFinite(d->qvel, m->nv))
  {
    countUp(divergences_);
    mj_resetData(m, d);
    mj_forward(m, d);
    task_->observe(taskQpos(), taskQvel(), result.observation.data());
    randomizer_.addNoise(result.observation.data(), task_->observationSize());
    writePrivileged(result.observation);
    result.reward = 0.0;
    result.truncated = true;
    return result;
  }
  // The task advances first: the observation shows its new state (filters, a new command or target).
  const mjtNum* qpos = taskQpos();
  const mjtNum* qvel = taskQvel();
  result.reward = task_->advance(qpos_before_.data(), qpos, qvel, action);
  task_->observe(qpos, qvel, result.observation.data());
  randomizer_.addNoise(result.observation.data(), task_->observationSize());
  writePrivileged(result.observation);
  result.terminated = task_->terminated();
  result.truncated = task_->truncated(steps_);
  return result;
}

void Swimmer::saveState(BinaryWriter& out) const
{
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  out.writeTag(kStateTag);
  out.write<int32_t>(m->nq);
  out.write<int32_t>(m->nv);
  out.write<int32_t>(m->na);
  out.write<int32_t>(m->nu);
  out.writeBytes(d->qpos, sizeof(mjtNum) * m->nq);
  out.writeBytes(d->qvel, sizeof(mjtNum) * m->nv);
  out.writeBytes(d->act, sizeof(mjtNum) * m->na);
  // The constraint solver (joint limits) starts from the warm start: without it the steps after a load
  // differ in the last bits while limits are active (the save/load test saves in such a state).
  out.writeBytes(d->qacc_warmstart, sizeof(mjtNum) * m->nv);
  out.writeBytes(d->ctrl, sizeof(mjtNum) * m->nu);
  out.write<double>(d->time);
  out.write<int32_t>(steps_);
  out.write<int32_t>(divergences_);
  out.writeRng(rng_);
  task_->saveState(out);
  // Last, and only when on: states of envs without randomization stay as they were.
  if (randomizer_.enabled())
    randomizer_.save(out);
}

void Swimmer::loadState(BinaryReader& in)
{
  const mjModel* m = model_.get();
  // Version 1 states come from before tasks had a state of their own: the forward task's, which has none.
  const bool v1 = in.readTagIf(kStateTagV1);
  if (v1 && task_->name() != "forward")
    in.fail(name_ + ": a state saved before tasks had states holds no " + task_->name() + " task state");
  if (!v1)
    in.expectTag(kStateTag);
  const auto nq = in.read<int32_t>();
  const auto nv = in.read<int32_t>();
  const auto na = in.read<int32_t>();
  const auto nu = in.read<int32_t>();
  if (nq != m->nq || nv != m->nv || na != m->na || nu != m->nu)
    in.fail(name_ + ": state of a model with nq " + std::to_string(nq) + ", nv " + std::to_string(nv) + ", na " +
            std::to_string(na) + ", nu " + std::to_string(nu) + "; this model has " + std::to_string(m->nq) + ", " +
            std::to_string(m->nv) + ", " + std::to_string(m->na) + ", " + std::to_string(m->nu));
  // Read everything before touching the simulation, so a truncated buffer leaves the env as it was.
  std::vector<mjtNum> qpos(nq), qvel(nv), act(na), warmstart(nv), ctrl(nu);
  in.readBytes(qpos.data(), sizeof(mjtNum) * nq);
  in.readBytes(qvel.data(), sizeof(mjtNum) * nv);
  in.readBytes(act.data(), sizeof(mjtNum) * na);
  in.readBytes(warmstart.data(), sizeof(mjtNum) * nv);
  in.readBytes(ctrl.data(), sizeof(mjtNum) * nu);
  const auto time = in.read<double>();
  const auto steps = in.read<int32_t>();
  const auto divergences = in.read<int32_t>();
  // What step() saves is finite (a diverged step resets first) with counters >= 0; anything else is corrupt, and
  // would be published (the sim node's ~load_state) or stepped from as it is.
  const auto require_finite = [&](const char* field, const std::vector<mjtNum>& values)
  {
    for (size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        in.fail(name_ + ": state's " + field + "[" + std::to_string(i) + "] is " + std::to_string(values[i]));
  };
  require_finite("qpos", qpos);
  require_finite("qvel", qvel);
  require_finite("act", act);
  require_finite("qacc_warmstart", warmstart);
  require_finite("ctrl", ctrl);
  if (!std::isfinite(time))
    in.fail(name_ + ": state's time is " + std::to_string(time));
  if (steps < 0 || divergences < 0)
    in.fail(name_ + ": state's step count " + std::to_string(steps) + " or divergence count " +
            std::to_string(divergences) + " is negative");
  Rng rng;
  in.readRng(rng);
  TaskPtr task = task_->clone();
  if (!v1)
    task->loadState(in);
  std::optional<DomainRandomizer::State> randomization;
  if (randomizer_.enabled())
    randomization = randomizer_.read(in);
  else if (in.remaining() > 0 && in.readTagIf("snake_rl.env.DomainRandomizer/1"))
    in.fail(name_ + ": the state has domain randomization, this env has none (env_options.dr_*)");

  mjData* d = data_.get();
  if (randomization)
    randomizer_.apply(*randomization, model_.get(), d);
  mj_resetData(m, d);
  std::copy(qpos.begin(), qpos.end(), d->qpos);
  std::copy(qvel.begin(), qvel.end(), d->qvel);
  std::copy(act.begin(), act.end(), d->act);
  std::copy(ctrl.begin(), ctrl.end(), d->ctrl);
  d->time = time;
  mj_forward(m, d);
  // After mj_forward, in case it touches the warm start.
  std::copy(warmstart.begin(), warmstart.end(), d->qacc_warmstart);
  steps_ = steps;
  divergences_ = divergences;
  rng_ = rng;
  task_ = std::move(task);
}

const mjtNum* Swimmer::taskQpos() const
{
  return z_slide_ < 0 ? data_->qpos : without(data_->qpos, model_->nq, z_slide_, task_qpos_);
}

const mjtNum* Swimmer::taskQvel() const
{
  return z_slide_ < 0 ? data_->qvel : without(data_->qvel, model_->nv, z_slide_, task_qvel_);
}

void Swimmer::slewServos(const Eigen::VectorXd& action)
{
  mjData* d = data_.get();
  for (int i = 0; i < model_->nu; ++i)
  {
    const double step = std::clamp(actionToTarget(i, action[i]) - d->ctrl[i], -servo_slew_[i], servo_slew_[i]);
    d->ctrl[i] += step;
  }
}

double Swimmer::actionToTarget(int joint, double a) const
{
  return servo_ ? servoTarget(joint_lower_[joint], joint_upper_[joint], a) : a;
}

double Swimmer::targetToAction(int joint, double target) const
{
  return servo_ ? servoAction(joint_lower_[joint], joint_upper_[joint], target) : target;
}

Eigen::VectorXd Swimmer::servoTargets() const
{
  if (!servo_)
    return Eigen::VectorXd();
  return Eigen::Map<const Eigen::VectorXd>(data_->ctrl, model_->nu);
}

Eigen::VectorXd Swimmer::jointPositions() const
{
  return Eigen::Map<const Eigen::VectorXd>(data_->qpos + joint_offset_, model_->nu);
}

Eigen::VectorXd Swimmer::jointVelocities() const
{
  return Eigen::Map<const Eigen::VectorXd>(data_->qvel + joint_offset_, model_->nu);
}

double Swimmer::baseHeight() const
{
  return data_->xpos[3 * head_body_id_ + 2];
}

Eigen::VectorXd Swimmer::appliedEffort() const
{
  // actuator_force is in actuator space (the clamped ctrl for a motor); the joint torque is gear times that.
  Eigen::VectorXd effort(model_->nu);
  for (int i = 0; i < model_->nu; ++i)
    effort[i] = data_->actuator_force[i] * model_->actuator_gear[6 * i];
  return effort;
}

Eigen::Vector3d Swimmer::basePose() const
{
  return Eigen::Vector3d(data_->qpos[0], data_->qpos[1], data_->qpos[2]);
}

double Swimmer::baseVerticalVelocity() const
{
  return z_slide_ >= 0 ? data_->qvel[z_slide_] : 0.0;
}

double Swimmer::simTime() const
{
  return data_->time;
}

Eigen::VectorXd Swimmer::observation() const
{
  Eigen::VectorXd obs(observation_space_.dim());
  task_->observe(taskQpos(), taskQvel(), obs.data());
  const Eigen::Index n = task_->observationSize();
  if (randomizer_.lastNoise().size() == n)
    obs.head(n) += randomizer_.lastNoise();
  writePrivileged(obs);
  return obs;
}

Eigen::Vector2d Swimmer::fluidFeatures() const
{
  // A fluid set to 0 at run time (setFluid allows it) gives the clip, not -inf.
  const auto feature = [](double value, double nominal)
  { return std::clamp(std::log(value / nominal), -kPrivilegedFluidClip, kPrivilegedFluidClip); };
  return {feature(model_->opt.viscosity, nominal_viscosity_), feature(model_->opt.density, nominal_density_)};
}

void Swimmer::writePrivileged(Eigen::VectorXd& obs) const
{
  if (params_.privileged_fluid)
    obs.tail<kPrivilegedFluidSize>() = fluidFeatures();
}

void Swimmer::setFluid(double viscosity, double density)
{
  if (z_slide_ >= 0)
    throw InvalidArgument(name_ + ": setFluid on the ground (medium: ground), which has no fluid");
  if (!std::isfinite(viscosity) || viscosity < 0 || !std::isfinite(density) || density < 0)
    throw InvalidArgument(name_ + ": setFluid needs finite, non-negative viscosity and density, got " +
                          std::to_string(viscosity) + " and " + std::to_string(density));
  model_->opt.viscosity = viscosity;
  model_->opt.density = density;
  params_.viscosity = viscosity;
  params_.density = density;
  randomizer_.setNominalFluid(viscosity, density);
}

}  // namespace snake_rl::env
