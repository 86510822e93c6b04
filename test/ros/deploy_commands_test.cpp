// rostest (deploy_commands.test: swimmer_sim in realtime mode, one endless episode): an operator steers deployed
// policies. The suite trains two short PPO runs with the train tool (the velocity and the goal task, into a temp
// dir), then deploys each with snake_deploy and checks, in sim time on /swimmer/odom:
//   velocity: a Twist turning left turns the heading left, one turning right turns it right, a faster speed
//             command swims farther, and without cmd_vel the efforts drop to zero after ~cmd_timeout;
//   goal:     a goal given in the head's own frame (resolved through tf) gets closer.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "child_process.h"
#include "snake_rl/TrainingStatus.h"

namespace
{
namespace fs = std::filesystem;

using snake_rl::test::tail;
using snake_rl::test::waitFor;
using PolicyProcess = snake_rl::test::ChildProcess;

double yawOf(const nav_msgs::Odometry& m)
{
  const auto& q = m.pose.pose.orientation;
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

/// Trains `config` for `steps` into dir/name; returns the checkpoint or an error in *error.
fs::path train(const fs::path& dir, const std::string& name, const std::string& config, int steps, std::string* error)
{
  const fs::path log = dir / (name + ".log");
  const std::string cmd = std::string(TRAIN_BIN) + " --algorithm ppo --env swimmer --config " + SNAKE_RL_SOURCE_DIR +
                          "/config/" + config + " --steps " + std::to_string(steps) + " --seed 1 --out " +
                          (dir / name).string() + " --set trainer.eval_every=0 --set trainer.eval_episodes=1" +
                          " --quiet > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  fs::path ckpt = dir / name / "checkpoints" / "final.ckpt";
  if (rc != 0 || !fs::is_regular_file(ckpt))
    *error = "train failed (" + std::to_string(rc) + "): " + cmd + "\n" + tail(log);
  return ckpt;
}

class DeployCommandsTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    ros::NodeHandle pnh("~");
    pnh.param("velocity_steps", velocity_steps_, 1000000);
    pnh.param("goal_steps", goal_steps_, 3000000);
    char tmpl[] = "/tmp/snake_rl_deploy_commands_XXXXXX";
    if (!mkdtemp(tmpl))
    {
      setup_error_ = "mkdtemp failed";
      return;
    }
    dir_ = tmpl;
    velocity_ckpt_ = train(dir_, "velocity", "ppo_swimmer_velocity.yaml", velocity_steps_, &setup_error_);
    if (setup_error_.empty())
      goal_ckpt_ = train(dir_, "goal", "ppo_swimmer_goal.yaml", goal_steps_, &setup_error_);
  }

  static void TearDownTestSuite()
  {
    std::error_code ec;
    if (!dir_.empty())
      fs::remove_all(dir_, ec);
  }

  void SetUp() override
  {
    ASSERT_TRUE(setup_error_.empty()) << setup_error_;
    odom_sub_ = nh_.subscribe<nav_msgs::Odometry>("/swimmer/odom", 1000,
                                                  [this](const nav_msgs::Odometry::ConstPtr& m)
                                                  {
                                                    std::lock_guard<std::mutex> lock(mutex_);
                                                    if (!odoms_.empty())
                                                    {
                                                      // unwrapped yaw
                                                      double d = yawOf(*m) - std::remainder(yaw_, 2 * M_PI);
                                                      yaw_ += std::remainder(d, 2 * M_PI);
                                                    }
                                                    else
                                                      yaw_ = yawOf(*m);
                                                    odoms_.push_back(*m);
                                                  });
    command_sub_ = nh_.subscribe<std_msgs::Float64MultiArray>("/swimmer/joint_commands", 10,
                                                              [this](const std_msgs::Float64MultiArray::ConstPtr& m)
                                                              {
                                                                std::lock_guard<std::mutex> lock(mutex_);
                                                                last_command_ = *m;
                                                                ++commands_;
                                                              });
    status_sub_ = nh_.subscribe<snake_rl::TrainingStatus>("/snake_deploy/status", 10,
                                                          [this](const snake_rl::TrainingStatus::ConstPtr& m)
                                                          {
                                                            std::lock_guard<std::mutex> lock(mutex_);
                                                            status_ = *m;
                                                          });
    twist_pub_ = nh_.advertise<geometry_msgs::Twist>("/cmd_vel", 10);
    goal_pub_ = nh_.advertise<geometry_msgs::PoseStamped>("/goal", 10, true);
  }

  void TearDown() override { policy_.stop(); }

  void startPolicy(const fs::path& checkpoint)
  {
    ASSERT_TRUE(policy_.start({SNAKE_DEPLOY_BIN, "__name:=snake_deploy", "_checkpoint:=" + checkpoint.string(),
                               "_sim_ns:=swimmer", "_cmd_timeout:=0.5"}));
    const bool up = waitFor(
        [this]
        {
          if (policy_.exited())
            return true;
          std::lock_guard<std::mutex> lock(mutex_);
          return status_.state == "deploying" && status_.step > 0;
        },
        90.0);
    ASSERT_FALSE(policy_.exited()) << "snake_deploy ended at start-up";
    ASSERT_TRUE(up) << "snake_deploy did not report deploying within 90 s";
  }

  struct Pose
  {
    double x, y, yaw, t;
  };

  Pose pose()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (odoms_.empty())
      return {NAN, NAN, NAN, NAN};
    const auto& p = odoms_.back().pose.pose.position;
    return {p.x, p.y, yaw_, odoms_.back().header.stamp.toSec()};
  }

  /// Publishes `twist` every 0.1 wall s until `sim_seconds` of sim time have passed; the pose before and after.
  std::pair<Pose, Pose> drive(double speed, double yaw_rate, double sim_seconds)
  {
    geometry_msgs::Twist t;
    t.linear.x = speed;
    t.angular.z = yaw_rate;
    const Pose start = pose();
    const bool done = waitFor(
        [&]
        {
          twist_pub_.publish(t);
          ros::WallDuration(0.1).sleep();
          return pose().t - start.t >= sim_seconds;
        },
        30.0 + 3.0 * sim_seconds);
    EXPECT_TRUE(done) << "the sim did not advance " << sim_seconds << " s of sim time";
    return {start, pose()};
  }

  static int velocity_steps_, goal_steps_;
  static fs::path dir_, velocity_ckpt_, goal_ckpt_;
  static std::string setup_error_;

  PolicyProcess policy_;
  ros::NodeHandle nh_;
  std::mutex mutex_;
  std::vector<nav_msgs::Odometry> odoms_;
  double yaw_ = 0.0;
  std_msgs::Float64MultiArray last_command_;
  uint64_t commands_ = 0;
  snake_rl::TrainingStatus status_;
  ros::Publisher twist_pub_, goal_pub_;
  ros::Subscriber odom_sub_, command_sub_, status_sub_;  // last: shut down before what they touch goes
};

int DeployCommandsTest::velocity_steps_ = 0;
int DeployCommandsTest::goal_steps_ = 0;
fs::path DeployCommandsTest::dir_;
fs::path DeployCommandsTest::velocity_ckpt_;
fs::path DeployCommandsTest::goal_ckpt_;
std::string DeployCommandsTest::setup_error_;

TEST_F(DeployCommandsTest, VelocityPolicyTurnsAsTheTwistSaysAndSwimsFasterWhenAsked)
{
  startPolicy(velocity_ckpt_);
  ASSERT_TRUE(waitFor([&] { return !std::isnan(pose().t); }, 30.0)) << "no /swimmer/odom";
  drive(0.1, 0.0, 5.0);  // under way
  const auto left = drive(0.12, 0.12, 20.0);
  const auto right = drive(0.12, -0.12, 20.0);
  drive(0.05, 0.0, 5.0);
  const auto slow = drive(0.05, 0.0, 20.0);
  drive(0.2, 0.0, 5.0);
  const auto fast = drive(0.2, 0.0, 20.0);
  const double turn_left = left.second.yaw - left.first.yaw;
  const double turn_right = right.second.yaw - right.first.yaw;
  const auto dist = [](const std::pair<Pose, Pose>& p)
  { return std::hypot(p.second.x - p.first.x, p.second.y - p.first.y); };
  ROS_INFO_STREAM("deploy_commands_test: yaw change over 20 s: left "
                  << turn_left << " rad, right " << turn_right << " rad; travel over 20 s: 0.05 m/s " << dist(slow)
                  << " m, 0.2 m/s " << dist(fast) << " m");
  EXPECT_GT(turn_left, 0.5) << "angular.z +0.12 rad/s for 20 s should turn the heading left";
  EXPECT_LT(turn_right, -0.5) << "angular.z -0.12 rad/s for 20 s should turn the heading right";
  EXPECT_GT(dist(fast), dist(slow) + 1.0) << "linear.x 0.2 should swim farther than 0.05";

  // No cmd_vel: after ~cmd_timeout (0.5 s) the policy keeps commanding, zero efforts.
  ros::WallDuration(1.5).sleep();
  uint64_t before = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    before = commands_;
  }
  ros::WallDuration(0.5).sleep();
  std::lock_guard<std::mutex> lock(mutex_);
  EXPECT_GT(commands_, before) << "the policy stopped commanding instead of commanding zero effort";
  ASSERT_FALSE(last_command_.data.empty());
  for (double e : last_command_.data)
    EXPECT_EQ(e, 0.0) << "an effort after the command timed out";
}

TEST_F(DeployCommandsTest, GoalPolicyGetsCloserToAGoalGivenInTheHeadFrame)
{
  startPolicy(goal_ckpt_);
  ASSERT_TRUE(waitFor([&] { return !std::isnan(pose().t); }, 30.0)) << "no /swimmer/odom";
  // 3 m ahead and 1.5 m to the left of the head, in its own tf frame: the node resolves it into world.
  const Pose start = pose();
  geometry_msgs::PoseStamped goal;
  goal.header.frame_id = "base_link";
  goal.pose.position.x = 3.0;
  goal.pose.position.y = 1.5;
  goal.pose.orientation.w = 1.0;
  goal_pub_.publish(goal);
  const double gx = start.x + std::cos(start.yaw) * 3.0 - std::sin(start.yaw) * 1.5;
  const double gy = start.y + std::sin(start.yaw) * 3.0 + std::cos(start.yaw) * 1.5;
  const double d0 = std::hypot(gx - start.x, gy - start.y);
  double closest = d0;
  waitFor(
      [&]
      {
        const Pose p = pose();
        closest = std::min(closest, std::hypot(gx - p.x, gy - p.y));
        return p.t - start.t >= 60.0 || closest < 0.5;
      },
      200.0);
  ROS_INFO_STREAM("deploy_commands_test: goal at " << d0 << " m; closest approach " << closest << " m");
  EXPECT_LT(closest, d0 - 1.5) << "the goal policy did not get closer to its goal";
}

}  // namespace

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "deploy_commands_test");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
