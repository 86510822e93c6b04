// The ground medium (a plane under gravity, anisotropic Coulomb friction through contact pairs) and position
// servos: the compiled model, the physics each promises, exact resume, and the refusals.
#include <gtest/gtest.h>

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/mjcf_builder.h"
#include "snake_rl/env/robot_model.h"
#include "snake_rl/env/swimmer.h"
#include "swimmer_test_util.h"

using namespace snake_rl;
using namespace snake_rl::env;
using snake_rl::env::test::contains;
using snake_rl::env::test::travellingWave;
using snake_rl::env::test::urdfPath;

namespace
{
/// config/ppo_swimmer_ground.yaml's physics.
SwimmerParams groundParams(double axial = 0.03, double lateral = 0.3)
{
  SwimmerParams p;
  p.medium = "ground";
  p.ground_friction_axial = axial;
  p.ground_friction_lateral = lateral;
  p.integrator = "Euler";
  p.timestep = 0.001;
  p.frame_skip = 40;
  p.reset_noise_scale = 0.0;
  return p;
}

SwimmerParams servoParams()
{
  SwimmerParams p;
  p.actuation = "position";
  p.reset_noise_scale = 0.0;
  return p;
}

/// Forward distance (m) of the head after `steps` of the travelling wave, from rest.
double waveDistance(Swimmer& env, int steps)
{
  env.reset(0);
  for (int t = 0; t < steps; ++t)
    env.step(travellingWave(env.numJoints(), t, env.controlPeriod()));
  return env.basePose()[0];
}

/// Saves mid-episode after `steps` of the wave, then checks that a fresh env loaded from the state takes the
/// same next `steps` observations, bit for bit.
void expectResumesBitForBit(const std::string& urdf, const SwimmerParams& p, uint64_t seed, int steps)
{
  Swimmer env(urdf, p);
  env.reset(seed);
  for (int t = 0; t < steps; ++t)
    env.step(travellingWave(env.numJoints(), t, env.controlPeriod()));
  BinaryWriter out;
  env.saveState(out);
  std::vector<Eigen::VectorXd> first;
  for (int t = steps; t < 2 * steps; ++t)
    first.push_back(env.step(travellingWave(env.numJoints(), t, env.controlPeriod())).observation);
  Swimmer other(urdf, p);
  BinaryReader in(out.buffer(), "test");
  other.loadState(in);
  for (int t = steps; t < 2 * steps; ++t)
    ASSERT_EQ(other.step(travellingWave(other.numJoints(), t, other.controlPeriod())).observation, first[t - steps])
        << "step " << t;
}

std::string throwMessage(const SwimmerParams& p, const std::string& urdf = urdfPath("swimmer3"))
{
  try
  {
    Swimmer env(urdf, p);
  }
  catch (const std::exception& e)
  {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Ground, TheModelHasGravityAVerticalSlideAndOneContactPairPerLink)
{
  const SwimmerParams p = groundParams(0.04, 0.5);
  Swimmer env(urdfPath("snake5"), p);
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 5 + 3);
  EXPECT_EQ(m->nv, 5 + 3);
  EXPECT_EQ(m->jnt_type[3], mjJNT_SLIDE);
  EXPECT_EQ(std::string(mj_id2name(m, mjOBJ_JOINT, 3)), kBaseSlideZ);
  EXPECT_DOUBLE_EQ(m->opt.gravity[2], -kGravity);
  EXPECT_EQ(m->opt.viscosity, 0.0);
  EXPECT_EQ(m->opt.density, 0.0);
  ASSERT_EQ(m->npair, 5);
  for (int i = 0; i < m->npair; ++i)
  {
    EXPECT_EQ(m->pair_dim[i], 3);
    EXPECT_DOUBLE_EQ(m->pair_friction[5 * i], 0.04);
    EXPECT_DOUBLE_EQ(m->pair_friction[5 * i + 1], 0.5);
  }
  // The head starts with its capsules touching the plane (radius 0.1), and the tasks see the fluid's layout.
  EXPECT_DOUBLE_EQ(env.baseHeight(), 0.1);
  Swimmer fluid(urdfPath("snake5"));
  EXPECT_EQ(env.observationSpace().low.size(), fluid.observationSpace().low.size());
  EXPECT_EQ(env.actionSpace().low.size(), fluid.actionSpace().low.size());
}

TEST(Ground, JointAccessorsSkipTheVerticalSlide)
{
  Swimmer env(urdfPath("swimmer3"), groundParams());
  env.reset(0);
  for (int t = 0; t < 20; ++t)
    env.step(travellingWave(env.numJoints(), t, env.controlPeriod()));
  const mjData* d = env.data();
  for (int i = 0; i < env.numJoints(); ++i)
  {
    EXPECT_EQ(env.jointPositions()[i], d->qpos[4 + i]);
    EXPECT_EQ(env.jointVelocities()[i], d->qvel[4 + i]);
  }
  // The observation (gym's layout: yaw, joints, then vx, vy, yaw rate, joint rates) has no vertical entries.
  const Eigen::VectorXd obs = env.observation();
  EXPECT_EQ(obs[0], d->qpos[2]);
  EXPECT_EQ(obs[1], d->qpos[4]);
  EXPECT_EQ(obs[3], d->qvel[0]);
  EXPECT_EQ(obs[5], d->qvel[2]);
  EXPECT_EQ(obs[6], d->qvel[4]);
}

TEST(Ground, ItRestsOnThePlaneWithoutAction)
{
  Swimmer env(urdfPath("snake5"), groundParams());
  env.reset(0);
  for (int t = 0; t < 100; ++t)
    env.step(Eigen::VectorXd::Zero(env.numJoints()));
  EXPECT_NEAR(env.baseHeight(), 0.1, 1e-3);  // settled into its soft contacts, not sunk and not floating
  EXPECT_LT(env.basePose().head<2>().norm(), 1e-6);
  EXPECT_EQ(env.data()->ncon, 2 * 5);  // plane-capsule: one contact at each end of every capsule
  double normal = 0.0;
  for (int c = 0; c < env.data()->ncon; ++c)
  {
    mjtNum force[6];
    mj_contactForce(env.model(), env.data(), c, force);
    normal += force[0];
  }
  EXPECT_NEAR(normal, kGravity * mj_getTotalmass(env.model()), 1e-3 * normal);  // the plane carries the weight
}

// A horizontal push of 0.2 m g, spread over the links like their mass, along the snake's axis or across it:
// along, the snake slides with Coulomb's deceleration (0.2 - mu_axial) g; across, static friction (0.3) holds it.
// With the snake turned by 0.7 rad the same holds in its own frame, so the friction is the links', not the world's.
TEST(Ground, FrictionIsAnisotropicInEachLinksFrame)
{
  for (const double yaw : {0.0, 0.7})
    for (const bool across : {false, true})
    {
      Swimmer env(urdfPath("swimmer3"), groundParams());
      env.reset(0);
      mjData* d = const_cast<mjData*>(env.data());
      d->qpos[2] = yaw;
      mj_forward(env.model(), d);
      const double direction = yaw + (across ? M_PI / 2 : 0.0);
      const int steps = 50;  // 2 s
      for (int t = 0; t < steps; ++t)
      {
        for (int b = 1; b < env.model()->nbody; ++b)
        {
          const double f = 0.2 * kGravity * env.model()->body_mass[b];
          d->xfrc_applied[6 * b] = f * std::cos(direction);
          d->xfrc_applied[6 * b + 1] = f * std::sin(direction);
        }
        env.step(Eigen::VectorXd::Zero(env.numJoints()));
      }
      const Eigen::Vector2d moved = env.basePose().head<2>();
      const double along = moved.x() * std::cos(direction) + moved.y() * std::sin(direction);
      const double sideways = -moved.x() * std::sin(direction) + moved.y() * std::cos(direction);
      const double time = steps * env.controlPeriod();
      if (across)
        EXPECT_LT(moved.norm(), 1e-3) << "yaw " << yaw;
      else
      {
        EXPECT_NEAR(along, 0.5 * (0.2 - 0.03) * kGravity * time * time, 0.01 * along) << "yaw " << yaw;
        EXPECT_LT(std::fabs(sideways), 1e-3) << "yaw " << yaw;
      }
    }
}

TEST(Ground, LateralUndulationNeedsMoreGripAcrossThanAlong)
{
  Swimmer scales(urdfPath("swimmer3"), groundParams(0.03, 0.3));
  Swimmer reversed(urdfPath("swimmer3"), groundParams(0.3, 0.03));
  const double forward = waveDistance(scales, 500);
  const double backward = waveDistance(reversed, 500);
  EXPECT_GT(forward, 5.0);  // 20 s of the wave: 11.7 m (swapped: 1.9 m backward)
  EXPECT_LT(std::fabs(backward), 0.2 * forward);
}

TEST(Ground, ResumesBitForBit)
{
  SwimmerParams p = groundParams();
  p.reset_noise_scale = 0.1;
  expectResumesBitForBit(urdfPath("swimmer3"), p, 7, 30);
}

TEST(Ground, RefusesWhatItCannotSimulate)
{
  SwimmerParams p = groundParams();
  p.timestep = 0.01;
  EXPECT_TRUE(contains(throwMessage(p), "timestep")) << throwMessage(p);
  p = groundParams();
  p.dr_density_min = 0.5;
  EXPECT_TRUE(contains(throwMessage(p), "no fluid")) << throwMessage(p);
  p = groundParams();
  p.ground_friction_lateral = 0.0;
  EXPECT_TRUE(contains(throwMessage(p), "ground_friction_lateral")) << throwMessage(p);
  p = groundParams();
  p.medium = "water";
  EXPECT_TRUE(contains(throwMessage(p), "medium")) << throwMessage(p);

  Swimmer env(urdfPath("swimmer3"), groundParams());
  EXPECT_THROW(env.setFluid(0.1, 4000.0), InvalidArgument);

  RobotModel robot = loadRobotModel(urdfPath("swimmer3"));
  robot.links[1].name = kGroundGeom;
  try
  {
    buildMjcf(robot, groundParams());
    FAIL() << "a link named like the plane was accepted";
  }
  catch (const ModelError& e)
  {
    EXPECT_TRUE(contains(e.what(), "ground")) << e.what();
  }
}

TEST(Ground, TheFluidModelIsUnchanged)
{
  // The fluid's MJCF has no plane, no pairs, no gravity attribute and no vertical slide: gym's, as before.
  const std::string mjcf = buildMjcf(loadRobotModel(urdfPath("swimmer3")), SwimmerParams());
  EXPECT_FALSE(contains(mjcf, "gravity"));
  EXPECT_FALSE(contains(mjcf, "<pair"));
  EXPECT_FALSE(contains(mjcf, kBaseSlideZ));
  EXPECT_FALSE(contains(mjcf, "general"));
}

TEST(Servo, TheActuatorsArePdServosWithTheUrdfLimits)
{
  Swimmer env(urdfPath("swimmer3"), servoParams());
  const mjModel* m = env.model();
  ASSERT_EQ(m->nu, 2);
  for (int i = 0; i < m->nu; ++i)
  {
    EXPECT_EQ(m->actuator_gaintype[i], mjGAIN_FIXED);
    EXPECT_EQ(m->actuator_biastype[i], mjBIAS_AFFINE);
    EXPECT_DOUBLE_EQ(m->actuator_gainprm[mjNGAIN * i], 1000.0);
    EXPECT_DOUBLE_EQ(m->actuator_biasprm[mjNBIAS * i + 1], -1000.0);
    EXPECT_DOUBLE_EQ(m->actuator_biasprm[mjNBIAS * i + 2], -100.0);
    EXPECT_DOUBLE_EQ(m->actuator_forcerange[2 * i + 1], 150.0);  // the URDF's effort
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], env.jointLower()[i]);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], env.jointUpper()[i]);
  }
  EXPECT_DOUBLE_EQ(env.actionToTarget(0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(env.actionToTarget(0, 1.0), env.jointUpper()[0]);
  EXPECT_DOUBLE_EQ(env.actionToTarget(0, -2.0), env.jointLower()[0]);
  EXPECT_DOUBLE_EQ(env.targetToAction(0, env.actionToTarget(0, 0.3)), 0.3);
}

TEST(Servo, ItHoldsTheTargetAngle)
{
  for (const bool ground : {false, true})
  {
    SwimmerParams p = ground ? groundParams() : servoParams();
    p.actuation = "position";
    Swimmer env(urdfPath("swimmer3"), p);
    env.reset(0);
    Eigen::VectorXd action(2);
    action << 0.5, -0.25;
    for (int t = 0; t < 100; ++t)
      env.step(action);
    // In the fluid nothing loads a joint at rest. On the ground a P law stops where its torque meets static
    // friction: one link's lateral friction about its joint is 0.3 m g L / 2 = 52 N m, two links' (the first joint
    // turns the head against the rest) under 100 N m: 0.1 rad at kp 1000.
    for (int i = 0; i < 2; ++i)
      EXPECT_NEAR(env.jointPositions()[i], env.actionToTarget(i, action[i]), ground ? 0.1 : 0.01)
          << (ground ? "ground" : "fluid");
  }
}

TEST(Servo, ItsTorqueStaysWithinTheEffortAndItsTargetWithinTheVelocityLimit)
{
  Swimmer env(urdfPath("swimmer3"), servoParams());
  env.reset(0);
  const double slew = 10.0 * env.model()->opt.timestep;  // URDF velocity 10 rad/s, per physics step
  Eigen::VectorXd previous = env.servoTargets();
  ASSERT_EQ(previous.size(), 2);
  EXPECT_EQ(previous, env.jointPositions());  // a servo wakes up holding its pose
  double largest = 0.0;
  for (int t = 0; t < 200; ++t)
  {
    const double a = (t / 10) % 2 == 0 ? 1.0 : -1.0;  // bang-bang across the whole range
    env.step(Eigen::Vector2d(a, -a));
    const Eigen::VectorXd targets = env.servoTargets();
    EXPECT_LE((targets - previous).cwiseAbs().maxCoeff(), env.params().frame_skip * slew + 1e-12);
    previous = targets;
    largest = std::max(largest, env.appliedEffort().cwiseAbs().maxCoeff());
  }
  EXPECT_LE(largest, 150.0 + 1e-9);
  EXPECT_GT(largest, 140.0);  // the limit is reached, so it was tested
}

TEST(Servo, RandomizedStrengthScalesGainsAndTorqueLimit)
{
  SwimmerParams p = servoParams();
  p.dr_gear_min = 0.5;
  p.dr_gear_max = 2.0;
  Swimmer env(urdfPath("swimmer3"), p);
  env.reset(3);
  const mjModel* m = env.model();
  for (int i = 0; i < 2; ++i)
  {
    const double f = env.domainSample().gear_factors[i];
    EXPECT_NE(f, 1.0);
    EXPECT_DOUBLE_EQ(m->actuator_gainprm[mjNGAIN * i], 1000.0 * f);
    EXPECT_DOUBLE_EQ(m->actuator_biasprm[mjNBIAS * i + 2], -100.0 * f);
    EXPECT_DOUBLE_EQ(m->actuator_forcerange[2 * i + 1], 150.0 * f);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 1.0);  // the targets keep their meaning
  }
}

TEST(Servo, ResumesBitForBit)
{
  SwimmerParams p = servoParams();
  p.reset_noise_scale = 0.1;
  expectResumesBitForBit(urdfPath("snake5"), p, 11, 25);
}

TEST(Servo, AJointWithoutLimitsForAServoIsRefusedByName)
{
  RobotModel robot = loadRobotModel(urdfPath("swimmer3"));
  robot.joints[1].effort = 0.0;
  try
  {
    buildMjcf(robot, servoParams());
    FAIL() << "a servo without an effort limit was accepted";
  }
  catch (const ModelError& e)
  {
    EXPECT_TRUE(contains(e.what(), robot.joints[1].name)) << e.what();
    EXPECT_TRUE(contains(e.what(), "effort")) << e.what();
  }
  SwimmerParams p = servoParams();
  p.actuation = "velocity";
  EXPECT_TRUE(contains(throwMessage(p), "actuation")) << throwMessage(p);
}
