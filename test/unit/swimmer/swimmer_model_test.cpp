// The URDF-built MuJoCo model against gym's Swimmer: the compiled numbers of gym's swimmer.xml, and the
// trajectory of gym's own swimmer.xml under the same controls.
#include <gtest/gtest.h>

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "snake_rl/common/error.h"
#include "snake_rl/env/mjcf_builder.h"
#include "snake_rl/env/robot_model.h"
#include "swimmer_test_util.h"

using namespace snake_rl::env;
using snake_rl::env::test::urdfPath;

namespace
{
// gym's swimmer.xml (gym/envs/mujoco/assets/swimmer.xml, Swimmer-v1..v4, Gymnasium v5), adapted to
// MuJoCo 2.2: the obsolete option collision="predefined" is dropped (MuJoCo 2.x rejects it; contype and
// conaffinity 0 already exclude every contact). Everything else is verbatim.
constexpr const char* kGymSwimmerXml = R"(
<mujoco model="swimmer">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <option density="4000" integrator="RK4" timestep="0.01" viscosity="0.1"/>
  <default>
    <geom conaffinity="0" condim="1" contype="0" material="geom" rgba="0.8 0.6 .4 1"/>
    <joint armature='0.1'  />
  </default>
  <asset>
    <texture builtin="gradient" height="100" rgb1="1 1 1" rgb2="0 0 0" type="skybox" width="100"/>
    <texture builtin="flat" height="1278" mark="cross" markrgb="1 1 1" name="texgeom" random="0.01" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4" type="cube" width="127"/>
    <texture builtin="checker" height="100" name="texplane" rgb1="0 0 0" rgb2="0.8 0.8 0.8" type="2d" width="100"/>
    <material name="MatPlane" reflectance="0.5" shininess="1" specular="1" texrepeat="30 30" texture="texplane"/>
    <material name="geom" texture="texgeom" texuniform="true"/>
  </asset>
  <worldbody>
    <light cutoff="100" diffuse="1 1 1" dir="-0 0 -1.3" directional="true" exponent="1" pos="0 0 1.3" specular=".1 .1 .1"/>
    <geom conaffinity="1" condim="3" material="MatPlane" name="floor" pos="0 0 -0.1" rgba="0.8 0.9 0.8 1" size="40 40 0.1" type="plane"/>
    <!--  ================= SWIMMER ================= /-->
    <body name="torso" pos="0 0 0">
      <camera name="track" mode="trackcom" pos="0 -3 3" xyaxes="1 0 0 0 1 1"/>
      <geom density="1000" fromto="1.5 0 0 0.5 0 0" size="0.1" type="capsule"/>
      <joint axis="1 0 0" name="slider1" pos="0 0 0" type="slide"/>
      <joint axis="0 1 0" name="slider2" pos="0 0 0" type="slide"/>
      <joint axis="0 0 1" name="free_body_rot" pos="0 0 0" type="hinge"/>
      <body name="mid" pos="0.5 0 0">
        <geom density="1000" fromto="0 0 0 -1 0 0" size="0.1" type="capsule"/>
        <joint axis="0 0 1" limited="true" name="motor1_rot" pos="0 0 0" range="-100 100" type="hinge"/>
        <body name="back" pos="-1 0 0">
          <geom density="1000" fromto="0 0 0 -1 0 0" size="0.1" type="capsule"/>
          <joint axis="0 0 1" limited="true" name="motor2_rot" pos="0 0 0" range="-100 100" type="hinge"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor ctrllimited="true" ctrlrange="-1 1" gear="150.0" joint="motor1_rot"/>
    <motor ctrllimited="true" ctrlrange="-1 1" gear="150.0" joint="motor2_rot"/>
  </actuator>
</mujoco>
)";

constexpr double kLinkMass = 35.60;                 // kg, gym's: capsule r 0.1, length 1, density 1000
constexpr double kJointRange = 1.7453292519943295;  // rad, 100 deg

MjModelPtr swimmer3()
{
  return buildSwimmerModel(loadRobotModel(urdfPath("swimmer3")), SwimmerParams());
}

/// Runs `steps` env steps (frame_skip 4) of a fixed control sequence from a fixed perturbed start; returns
/// the final qpos and qvel stacked.
std::vector<double> trajectory(const mjModel* m, int steps)
{
  mjData* d = mj_makeData(m);
  // Start off the symmetric pose so every joint moves.
  for (int i = 0; i < m->nq; ++i)
    d->qpos[i] = 0.05 * (i + 1) * (i % 2 ? -1 : 1);
  for (int i = 0; i < m->nv; ++i)
    d->qvel[i] = 0.02 * (i + 1);
  for (int k = 0; k < steps; ++k)
  {
    for (int j = 0; j < m->nu; ++j)
      d->ctrl[j] = 1.2 * std::sin(0.3 * k - 1.1 * j);  // beyond the ctrlrange at the peaks: exercises clamping
    for (int s = 0; s < 4; ++s)
      mj_step(m, d);
  }
  std::vector<double> out(d->qpos, d->qpos + m->nq);
  out.insert(out.end(), d->qvel, d->qvel + m->nv);
  mj_deleteData(d);
  return out;
}
}  // namespace

TEST(SwimmerModel, CompiledSwimmer3MatchesGymFacts)
{
  const MjModelPtr model = swimmer3();
  const mjModel* m = model.get();
  EXPECT_EQ(m->nbody, 4);  // world, head, link_2, link_3
  EXPECT_EQ(m->njnt, 5);   // slider1, slider2, free_body_rot, joint_1, joint_2
  EXPECT_EQ(m->nq, 5);
  EXPECT_EQ(m->nv, 5);
  EXPECT_EQ(m->nu, 2);
  EXPECT_EQ(m->ngeom, 3);

  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.viscosity, 0.1);
  EXPECT_EQ(m->opt.density, 4000.0);

  for (int b = 1; b < 4; ++b)
    EXPECT_NEAR(m->body_mass[b], kLinkMass, 0.01) << "body " << b;
  // Body frames: head at the world origin, link_2 at x 0.5 of the head, link_3 at x -1 of link_2.
  const double expected_body_x[4] = {0.0, 0.0, 0.5, -1.0};
  for (int b = 0; b < 4; ++b)
  {
    EXPECT_EQ(m->body_pos[3 * b + 0], expected_body_x[b]) << "body " << b;
    EXPECT_EQ(m->body_pos[3 * b + 1], 0.0);
    EXPECT_EQ(m->body_pos[3 * b + 2], 0.0);
  }
  // Capsules radius 0.1, half-length 0.5, centred at x 1.0 (head: 1.5..0.5), -0.5 (0..-1), -0.5.
  const double expected_geom_x[3] = {1.0, -0.5, -0.5};
  for (int g = 0; g < 3; ++g)
  {
    EXPECT_EQ(m->geom_type[g], mjGEOM_CAPSULE);
    EXPECT_EQ(m->geom_size[3 * g + 0], 0.1);
    EXPECT_EQ(m->geom_size[3 * g + 1], 0.5);
    EXPECT_NEAR(m->geom_pos[3 * g + 0], expected_geom_x[g], 1e-15);
    EXPECT_NEAR(m->geom_pos[3 * g + 1], 0.0, 1e-15);
    EXPECT_NEAR(m->geom_pos[3 * g + 2], 0.0, 1e-15);
    EXPECT_EQ(m->geom_contype[g], 0);
    EXPECT_EQ(m->geom_conaffinity[g], 0);
    EXPECT_EQ(m->geom_bodyid[g], g + 1);
  }

  const int expected_type[5] = {mjJNT_SLIDE, mjJNT_SLIDE, mjJNT_HINGE, mjJNT_HINGE, mjJNT_HINGE};
  const double expected_axis[5][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  for (int j = 0; j < 5; ++j)
  {
    EXPECT_EQ(m->jnt_type[j], expected_type[j]) << "joint " << j;
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(m->jnt_axis[3 * j + k], expected_axis[j][k]) << "joint " << j;
    EXPECT_EQ(m->jnt_pos[3 * j], 0.0);
    EXPECT_EQ(m->dof_armature[j], 0.1) << "dof " << j;  // gym's default class gives every joint 0.1
    EXPECT_EQ(m->jnt_bodyid[j], j < 3 ? 1 : j - 1);
  }
  for (int j = 0; j < 3; ++j)
    EXPECT_EQ(m->jnt_limited[j], 0) << "the base is unlimited";
  for (int j = 3; j < 5; ++j)
  {
    EXPECT_EQ(m->jnt_limited[j], 1);
    EXPECT_NEAR(m->jnt_range[2 * j + 0], -kJointRange, 1e-15);
    EXPECT_NEAR(m->jnt_range[2 * j + 1], kJointRange, 1e-15);
  }
  EXPECT_STREQ(mj_id2name(m, mjOBJ_JOINT, 0), "slider1");
  EXPECT_STREQ(mj_id2name(m, mjOBJ_JOINT, 1), "slider2");
  EXPECT_STREQ(mj_id2name(m, mjOBJ_JOINT, 2), "free_body_rot");
  EXPECT_STREQ(mj_id2name(m, mjOBJ_JOINT, 3), "joint_1");
  EXPECT_STREQ(mj_id2name(m, mjOBJ_JOINT, 4), "joint_2");

  for (int a = 0; a < 2; ++a)
  {
    EXPECT_EQ(m->actuator_trntype[a], mjTRN_JOINT);
    EXPECT_EQ(m->actuator_trnid[2 * a], 3 + a);
    EXPECT_EQ(m->actuator_gear[6 * a], 150.0);
    EXPECT_EQ(m->actuator_ctrllimited[a], 1);
    EXPECT_EQ(m->actuator_ctrlrange[2 * a + 0], -1.0);
    EXPECT_EQ(m->actuator_ctrlrange[2 * a + 1], 1.0);
    EXPECT_EQ(m->actuator_gaintype[a], mjGAIN_FIXED);
    EXPECT_EQ(m->actuator_biastype[a], mjBIAS_NONE);
  }
}

TEST(SwimmerModel, UrdfInertialsAreTheCapsulesMuJoCoComputes)
{
  // The URDF's inertials serve RViz and robot_state_publisher; they must be the physics the simulator uses.
  const RobotModel robot = loadRobotModel(urdfPath("swimmer3"));
  const MjModelPtr model = buildSwimmerModel(robot, SwimmerParams());
  for (int i = 0; i < robot.numLinks(); ++i)
  {
    const LinkModel& link = robot.links[i];
    const int b = i + 1;
    EXPECT_NEAR(link.mass, model->body_mass[b], 1e-9) << link.name;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(link.com[k], model->body_ipos[3 * b + k], 1e-12) << link.name;
    Eigen::Vector3d urdf_principal = Eigen::Vector3d(link.inertia.diagonal());
    Eigen::Vector3d mj_principal(model->body_inertia + 3 * b);
    std::sort(urdf_principal.data(), urdf_principal.data() + 3);
    std::sort(mj_principal.data(), mj_principal.data() + 3);
    EXPECT_NEAR((urdf_principal - mj_principal).norm(), 0.0, 1e-9) << link.name;
  }
}

TEST(SwimmerModel, UrdfBuiltModelReproducesGymSwimmerXmlTrajectory)
{
  const MjModelPtr gym = compileMjcf(kGymSwimmerXml, "gym_swimmer.xml");
  const MjModelPtr ours = swimmer3();
  ASSERT_EQ(gym->nq, ours->nq);
  ASSERT_EQ(gym->nv, ours->nv);
  ASSERT_EQ(gym->nu, ours->nu);
  // Same mass properties: the strongest static check.
  for (int b = 0; b < 4; ++b)
  {
    EXPECT_EQ(gym->body_mass[b], ours->body_mass[b]) << "body " << b;
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(gym->body_inertia[3 * b + k], ours->body_inertia[3 * b + k]) << "body " << b;
  }
  const std::vector<double> a = trajectory(gym.get(), 100);
  const std::vector<double> b = trajectory(ours.get(), 100);
  double max_diff = 0.0;
  for (size_t i = 0; i < a.size(); ++i)
    max_diff = std::max(max_diff, std::abs(a[i] - b[i]));
  // Same MuJoCo, same numbers in the same order: the trajectories agree to the bit (the brief asks 1e-9).
  EXPECT_EQ(max_diff, 0.0);
  // It really moved (the comparison is not between two resting models).
  EXPECT_GT(std::abs(a[0] - 0.05), 0.01);
  std::cout << "gym vs URDF-built swimmer after 100 steps: max |diff| of qpos, qvel = " << max_diff << "\n";
}

TEST(SwimmerModel, SnakesCompileWithOneMotorPerJoint)
{
  for (int n : {5, 6})
  {
    const RobotModel robot = loadRobotModel(urdfPath("snake" + std::to_string(n)));
    ASSERT_EQ(robot.numLinks(), n);
    const MjModelPtr m = buildSwimmerModel(robot, SwimmerParams());
    EXPECT_EQ(m->nbody, n + 1);
    EXPECT_EQ(m->nq, n + 2);
    EXPECT_EQ(m->nu, n - 1);
    for (int b = 1; b <= n; ++b)
      EXPECT_NEAR(m->body_mass[b], kLinkMass, 0.01);
    for (int b = 3; b <= n; ++b)
      EXPECT_EQ(m->body_pos[3 * b], -1.0) << "link " << b << " sits at the far end of its parent";
  }
}

TEST(SwimmerModel, MjcfCompileErrorCarriesMuJoCosMessage)
{
  try
  {
    compileMjcf("<mujoco><worldbody><body><geom type=\"capsule\" size=\"oops\"/></body></worldbody></mujoco>",
                "broken.xml");
    FAIL() << "no throw";
  }
  catch (const snake_rl::ModelError& e)
  {
    EXPECT_TRUE(snake_rl::env::test::contains(e.what(), "broken.xml")) << e.what();
    EXPECT_GT(std::string(e.what()).size(), std::string("broken.xml: MuJoCo cannot compile the MJCF: ").size())
        << "MuJoCo's own text is missing: " << e.what();
  }
}

TEST(SwimmerModel, NamesWithXmlSpecialCharactersReachMuJoCoUnchanged)
{
  // Found with fuzz/urdf_fuzzer's MJCF check: URDF names went into the MJCF attributes as they were, so a quote in a
  // link or robot name broke the MJCF (MuJoCo refused a valid URDF), and a joint named `j" damping="1000` would have
  // added an attribute of its own.
  RobotModel robot = loadRobotModel(urdfPath("swimmer3"));
  robot.name = "swimmer \"3\"";
  robot.links[1].name = "link<2> & 'co'";
  robot.joints[0].name = "j\" damping=\"1000";
  robot.joints[1].name = "tab\tand\nnew\rline";
  const MjModelPtr m = compileMjcf(buildMjcf(robot, SwimmerParams()));
  for (const auto& [type, name] :
       {std::pair{mjOBJ_BODY, robot.links[1].name}, std::pair{mjOBJ_GEOM, robot.links[1].name},
        std::pair{mjOBJ_JOINT, robot.joints[0].name}, std::pair{mjOBJ_ACTUATOR, robot.joints[0].name},
        std::pair{mjOBJ_JOINT, robot.joints[1].name}})
    EXPECT_GE(mj_name2id(m.get(), type, name.c_str()), 0) << "no MuJoCo object named '" << name << "'";
  const int hinge = mj_name2id(m.get(), mjOBJ_JOINT, robot.joints[0].name.c_str());
  ASSERT_GE(hinge, 0);
  EXPECT_EQ(m->dof_damping[m->jnt_dofadr[hinge]], 0.0);
}
