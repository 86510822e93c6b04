// Message conversions without a master: the yaw survives the quaternion on the right branch, odom carries the
// world-frame twist, and joint_states + odom rebuild SwimmerTask's observation.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/ros/conversions.h"
#include "snake_rl/sim/swimmer_sim_core.h"

using namespace snake_rl::bridge;
namespace sim = snake_rl::sim;

namespace
{
sim::SimConfig config()
{
  sim::SimConfig c;
  c.model = std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/swimmer3.urdf";
  return c;
}
}  // namespace

TEST(Conversions, YawRoundTripsOnTheBranchNearestTheHint)
{
  for (double yaw = -20.0; yaw <= 20.0; yaw += 0.37)
  {
    const geometry_msgs::Quaternion q = yawToQuaternion(yaw);
    EXPECT_NEAR(std::hypot(q.w, q.z), 1.0, 1e-15);
    EXPECT_NEAR(yawFromQuaternion(q, yaw + 2.5), yaw, 1e-12);
    EXPECT_NEAR(yawFromQuaternion(q, yaw - 2.5), yaw, 1e-12);
  }
  EXPECT_NEAR(yawFromQuaternion(yawToQuaternion(0.05)), 0.05, 1e-15);
}

TEST(Conversions, MessagesCarryTheStateInTheWorldFrame)
{
  sim::SwimmerSimCore sim(config());
  for (int k = 0; k < 30; ++k)
    sim.step({0.8, -0.5}, 1, true);
  const sim::SimState s = sim.state();
  const nav_msgs::Odometry odom = toOdometry(s, "world", "head");
  EXPECT_EQ(odom.header.frame_id, "world");
  EXPECT_EQ(odom.child_frame_id, "head");
  EXPECT_EQ(odom.header.stamp.toNSec(), s.stamp_ns);
  EXPECT_EQ(odom.pose.pose.position.x, sim.swimmer().data()->qpos[0]);
  EXPECT_EQ(odom.twist.twist.linear.x, sim.swimmer().data()->qvel[0]);
  EXPECT_EQ(odom.twist.twist.linear.y, sim.swimmer().data()->qvel[1]);
  EXPECT_EQ(odom.twist.twist.angular.z, sim.swimmer().data()->qvel[2]);
  // The head body's orientation in MuJoCo equals the odom quaternion.
  const double* xquat = sim.swimmer().data()->xquat + 4 * sim.swimmer().headBodyId();
  EXPECT_NEAR(std::abs(xquat[0] * odom.pose.pose.orientation.w + xquat[3] * odom.pose.pose.orientation.z), 1.0, 1e-12);
  const geometry_msgs::TransformStamped tf = toTransform(s, "world", "head");
  EXPECT_EQ(tf.transform.translation.y, odom.pose.pose.position.y);

  const sensor_msgs::JointState js = toJointState(s, sim.swimmer().jointNames());
  ASSERT_EQ(js.name.size(), 2u);
  EXPECT_EQ(js.name[0], "joint_1");
  EXPECT_EQ(js.position[1], sim.swimmer().data()->qpos[4]);
  EXPECT_EQ(js.effort[0], 150.0 * 0.8);
}

TEST(Conversions, JointStatesAndOdomRebuildTheObservation)
{
  sim::SwimmerSimCore sim(config());
  double yaw = 0.0;
  for (int k = 0; k < 300; ++k)
  {
    sim.step({std::sin(0.2 * k), std::cos(0.2 * k)}, 1, true);
    const sim::SimState s = sim.state();
    const GeneralizedCoordinates q = fromMessages(toJointState(s, sim.swimmer().jointNames()),
                                                  toOdometry(s, "world", "head"), sim.swimmer().jointNames(), yaw);
    yaw = q.qpos[2];
    const Eigen::VectorXd obs = sim.swimmer().task().observation(q.qpos, q.qvel);
    ASSERT_EQ(obs.size(), s.observation.size());
    EXPECT_NEAR(obs[0], s.observation[0], 1e-12);  // yaw, through the quaternion
    for (int i = 1; i < obs.size(); ++i)
      ASSERT_EQ(obs[i], s.observation[i]) << "index " << i << " step " << k;
  }
}

TEST(Conversions, JointsAreMatchedByNameAndMissingOnesAreErrors)
{
  sim::SwimmerSimCore sim(config());
  sim.step({0.5, -0.5}, 1, true);
  const sim::SimState s = sim.state();
  sensor_msgs::JointState js = toJointState(s, sim.swimmer().jointNames());
  std::swap(js.name[0], js.name[1]);
  std::swap(js.position[0], js.position[1]);
  std::swap(js.velocity[0], js.velocity[1]);
  const nav_msgs::Odometry odom = toOdometry(s, "world", "head");
  const GeneralizedCoordinates q = fromMessages(js, odom, sim.swimmer().jointNames());
  EXPECT_EQ(q.qpos[3], s.joint_position[0]);
  EXPECT_EQ(q.qvel[4], s.joint_velocity[1]);
  js.name[0] = "elbow";
  EXPECT_THROW(fromMessages(js, odom, sim.swimmer().jointNames()), snake_rl::InvalidArgument);
  js.name.clear();
  js.position.pop_back();
  EXPECT_THROW(fromMessages(js, odom, sim.swimmer().jointNames()), snake_rl::InvalidArgument);
}

TEST(Conversions, StateTrackerFollowsTurnsAndRestartsTheYawAtAnEpisodeStart)
{
  sim::SwimmerSimCore sim(config());
  sim.step({0.3, -0.2}, 1, true);
  sim::SimState s = sim.state();
  const std::vector<std::string> names = sim.swimmer().jointNames();
  const sensor_msgs::JointState js = toJointState(s, names);
  StateTracker tracker(names);
  StateTracker forgetful(names);  // never told about the episode start: the old behaviour
  // A robot that turns by 0.3 rad per state, 30 states: 9 rad, more than a full turn.
  for (int k = 0; k <= 30; ++k)
  {
    s.base_pose[2] = 0.3 * k;
    const nav_msgs::Odometry odom = toOdometry(s, "world", "head");
    EXPECT_NEAR(tracker.update(js, odom, k == 0).qpos[2], 0.3 * k, 1e-12) << k;
    forgetful.update(js, odom, false);
  }
  // The sim starts a new episode near yaw 0: the tracker takes the branch of 0, not that of 9 rad.
  s.base_pose[2] = 0.05;
  const nav_msgs::Odometry start = toOdometry(s, "world", "head");
  EXPECT_NEAR(tracker.update(js, start, true).qpos[2], 0.05, 1e-12);
  EXPECT_NEAR(tracker.yaw(), 0.05, 1e-12);
  EXPECT_NEAR(forgetful.update(js, start, false).qpos[2], 0.05 + 2.0 * M_PI, 1e-12);  // off by a turn
  // and keeps following from there
  s.base_pose[2] = -0.25;
  EXPECT_NEAR(tracker.update(js, toOdometry(s, "world", "head"), false).qpos[2], -0.25, 1e-12);
  // a bad message throws and leaves the yaw as it was
  sensor_msgs::JointState broken = js;
  broken.position.pop_back();
  EXPECT_THROW(tracker.update(broken, start, false), snake_rl::InvalidArgument);
  EXPECT_NEAR(tracker.yaw(), -0.25, 1e-12);
}
