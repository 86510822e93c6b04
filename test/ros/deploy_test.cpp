// rostest (deploy.test: swimmer_sim in realtime mode, one endless episode): snake_deploy moves the swimmer forward.
// The suite makes its own checkpoint first (a short PPO run of the train tool into a temp dir; nothing binary is
// committed), then starts snake_deploy on it (the node needs ~checkpoint at start-up, so it cannot be in the .test
// file), and measures the head's +x travel on /swimmer/odom over a fixed span of sim time
// (sim time, not wall time: a loaded machine slows the sim, not the distance per sim second).
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <ros/topic.h>
#include <std_msgs/Float64MultiArray.h>
#include <sys/wait.h>

#include <csignal>

#include <algorithm>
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
#include "snake_rl/GetStatus.h"
#include "snake_rl/SetFluid.h"
#include "snake_rl/TrainingStatus.h"

namespace
{
namespace fs = std::filesystem;

using snake_rl::test::tail;
using snake_rl::test::waitFor;
using PolicyProcess = snake_rl::test::ChildProcess;

class DeployTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    ros::NodeHandle pnh("~");
    pnh.param("train_steps", train_steps_, 100000);
    pnh.param("measure_sim_seconds", measure_sim_seconds_, 40.0);
    pnh.param("min_forward_m", min_forward_m_, 3.0);

    char tmpl[] = "/tmp/snake_rl_deploy_test_XXXXXX";
    if (!mkdtemp(tmpl))
    {
      setup_error_ = "mkdtemp failed";
      return;
    }
    dir_ = tmpl;

    // The checkpoint: the default PPO swimmer config (100k steps score about 200, the random policy about 0);
    // no periodic evaluation and a one-episode final one, which only cost time here.
    const fs::path log = dir_ / "train.log";
    const std::string cmd = std::string(TRAIN_BIN) + " --algorithm ppo --env swimmer --steps " +
                            std::to_string(train_steps_) + " --seed 1 --out " + (dir_ / "run").string() +
                            " --set trainer.eval_every=0 --set trainer.eval_episodes=1 --quiet > " + log.string() +
                            " 2>&1";
    const ros::WallTime train_start = ros::WallTime::now();
    const int rc = std::system(cmd.c_str());
    checkpoint_ = dir_ / "run" / "checkpoints" / "final.ckpt";
    if (rc != 0 || !fs::is_regular_file(checkpoint_))
    {
      setup_error_ = "train failed (" + std::to_string(rc) + "): " + cmd + "\n" + tail(log);
      return;
    }
    ROS_INFO_STREAM("deploy_test: trained " << train_steps_ << " PPO steps in "
                                            << (ros::WallTime::now() - train_start).toSec() << " s:\n"
                                            << tail(log, 400));

    if (!policy_.start(
            {SNAKE_DEPLOY_BIN, "__name:=snake_deploy", "_checkpoint:=" + checkpoint_.string(), "_sim_ns:=swimmer"}))
      setup_error_ = "fork failed";
  }

  static void TearDownTestSuite()
  {
    policy_.stop();
    std::error_code ec;
    if (!dir_.empty())
      fs::remove_all(dir_, ec);
  }

  void SetUp() override
  {
    ASSERT_TRUE(setup_error_.empty()) << setup_error_;
    status_sub_ = nh_.subscribe<snake_rl::TrainingStatus>("/snake_deploy/status", 10,
                                                          [this](const snake_rl::TrainingStatus::ConstPtr& m)
                                                          {
                                                            std::lock_guard<std::mutex> lock(mutex_);
                                                            status_ = *m;
                                                          });
    // The node loads the checkpoint and asks the sim for its joints (up to 30 s) before it serves anything.
    const bool up = waitFor(
        [this]
        {
          int status = 0;
          if (policy_.exited(&status))
            return true;
          std::lock_guard<std::mutex> lock(mutex_);
          return status_.state == "deploying" && status_.step > 0;
        },
        90.0);
    int status = 0;
    ASSERT_FALSE(policy_.exited(&status)) << "snake_deploy ended at start-up (status " << status << ")";
    ASSERT_TRUE(up) << "snake_deploy did not report deploying with commands sent within 90 s (state '"
                    << lastStatus().state << "')";
  }

  snake_rl::TrainingStatus lastStatus()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_;
  }

  static int train_steps_;
  static double measure_sim_seconds_;
  static double min_forward_m_;
  static fs::path dir_;
  static fs::path checkpoint_;
  static std::string setup_error_;
  static PolicyProcess policy_;

  ros::NodeHandle nh_;
  std::mutex mutex_;
  snake_rl::TrainingStatus status_;
  ros::Subscriber status_sub_;  // last: shut down before what its callback touches is destroyed
};

int DeployTest::train_steps_ = 0;
double DeployTest::measure_sim_seconds_ = 0.0;
double DeployTest::min_forward_m_ = 0.0;
fs::path DeployTest::dir_;
fs::path DeployTest::checkpoint_;
std::string DeployTest::setup_error_;
PolicyProcess DeployTest::policy_;

TEST_F(DeployTest, GetStatusReportsDeploying)
{
  ASSERT_TRUE(ros::service::waitForService("/snake_deploy/get_status", ros::Duration(30.0)));
  snake_rl::GetStatus srv;
  ASSERT_TRUE(ros::service::call("/snake_deploy/get_status", srv));
  EXPECT_EQ(srv.response.status.state, "deploying");
  EXPECT_EQ(srv.response.status.run_id, checkpoint_.string());
  EXPECT_EQ(srv.response.status.algorithm, "ppo");
  EXPECT_GT(srv.response.status.step, 0u);  // commands sent
}

TEST_F(DeployTest, MovesSwimmerForward)
{
  std::vector<nav_msgs::Odometry> odoms;
  ros::Subscriber odom_sub = nh_.subscribe<nav_msgs::Odometry>("/swimmer/odom", 1000,
                                                               [&](const nav_msgs::Odometry::ConstPtr& m)
                                                               {
                                                                 std::lock_guard<std::mutex> lock(mutex_);
                                                                 odoms.push_back(*m);
                                                               });
  auto count = [&]
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return odoms.size();
  };
  ASSERT_TRUE(waitFor([&] { return count() > 0; }, 30.0)) << "no /swimmer/odom within 30 s";
  const uint64_t steps_before = lastStatus().step;

  // From the first odom received to the first one `measure_sim_seconds` of sim time later.
  auto span = [&]
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return (odoms.back().header.stamp - odoms.front().header.stamp).toSec();
  };
  const double wall_timeout = 30.0 + 3.0 * measure_sim_seconds_;  // a slow sim is slow, not wrong
  ASSERT_TRUE(waitFor([&] { return span() >= measure_sim_seconds_; }, wall_timeout))
      << "the sim advanced only " << span() << " s of sim time in " << wall_timeout << " wall s";
  odom_sub.shutdown();

  std::lock_guard<std::mutex> lock(mutex_);
  const auto& first = odoms.front().pose.pose.position;
  const auto& last = odoms.back().pose.pose.position;
  const double forward = last.x - first.x;
  const double sim_seconds = (odoms.back().header.stamp - odoms.front().header.stamp).toSec();
  const double periods = sim_seconds / 0.04;  // control periods of the default swimmer
  const uint64_t commands = status_.step - steps_before;
  ROS_INFO_STREAM("deploy_test: head moved dx " << forward << " m, dy " << last.y - first.y << " m in " << sim_seconds
                                                << " s of sim time (" << odoms.size() << " odoms, ~" << commands
                                                << " commands); required dx > " << min_forward_m_ << " m");
  RecordProperty("forward_m", std::to_string(forward));
  EXPECT_GT(forward, min_forward_m_) << "the deployed policy did not swim forward (+x): dx " << forward << " m over "
                                     << sim_seconds << " s of sim time";
  // The policy drove the sim: about one command per published state (some are skipped when the sim catches up).
  EXPECT_GT(static_cast<double>(commands), 0.25 * periods) << commands << " commands for " << periods << " periods";
}

TEST_F(DeployTest, KeepsSwimmingWhenTheWaterChangesMidEpisode)
{
  // The sim's ~set_fluid halves the water's density while the policy swims (density is what matters here:
  // MuJoCo's quadratic drag term; 4x the viscosity changes this swimmer's speed by under 3%). The head's speed
  // is measured as its displacement over one stroke (the period of its yaw's oscillation after the change, so
  // the wiggle of each stroke cancels). It must settle at a new steady value, forward, and be back at >= 90% of
  // it within 5 s of sim time for good. The policy never saw this water: this is how a plain policy copes.
  struct Sample
  {
    double t, x, y, yaw;
  };
  std::vector<Sample> samples;
  ros::Time changed;
  bool have_change = false;
  ros::Subscriber odom_sub = nh_.subscribe<nav_msgs::Odometry>(
      "/swimmer/odom", 2000,
      [&](const nav_msgs::Odometry::ConstPtr& m)
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!have_change)
          return;
        const auto& q = m->pose.pose.orientation;
        samples.push_back({(m->header.stamp - changed).toSec(), m->pose.pose.position.x, m->pose.pose.position.y,
                           std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))});
      });
  nav_msgs::Odometry::ConstPtr now =
      ros::topic::waitForMessage<nav_msgs::Odometry>("/swimmer/odom", ros::Duration(30.0));
  ASSERT_TRUE(now) << "no /swimmer/odom";
  snake_rl::SetFluid fluid;
  fluid.request.viscosity = 0.1;
  fluid.request.density = 2000.0;
  ASSERT_TRUE(ros::service::call("/swimmer/swimmer_sim/set_fluid", fluid));
  ASSERT_TRUE(fluid.response.success) << fluid.response.message;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    changed = now->header.stamp;  // the state in force when the call went out (the sim is 4x real time)
    have_change = true;
  }
  const double after = 40.0;
  const auto span = [&]
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return samples.empty() ? 0.0 : samples.back().t;
  };
  ASSERT_TRUE(waitFor([&] { return span() >= after; }, 30.0 + 3.0 * after));
  odom_sub.shutdown();
  fluid.request.density = 4000.0;  // as the sim started, for any test after this one
  ros::service::call("/swimmer/swimmer_sim/set_fluid", fluid);

  std::lock_guard<std::mutex> lock(mutex_);
  // The stroke after the change: upward crossings of the yaw's mean over [10 s, end].
  double mean_yaw = 0.0;
  int n = 0;
  for (const Sample& s : samples)
    if (s.t >= 10.0)
    {
      mean_yaw += s.yaw;
      ++n;
    }
  mean_yaw /= std::max(n, 1);
  std::vector<double> crossings;
  for (size_t i = 1; i < samples.size(); ++i)
    if (samples[i].t >= 10.0 && samples[i - 1].yaw < mean_yaw && samples[i].yaw >= mean_yaw)
      crossings.push_back(samples[i].t);
  ASSERT_GE(crossings.size(), 3u) << "no stroke to measure: the head's yaw does not oscillate";
  const double period = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  // Speeds |p(t) - p(t - period)| / period, for t since the change.
  std::vector<std::pair<double, double>> speeds;
  size_t back = 0;
  for (size_t i = 0; i < samples.size(); ++i)
  {
    while (samples[i].t - samples[back].t > period)
      ++back;
    const double window = samples[i].t - samples[back].t;
    if (window < 0.95 * period)
      continue;
    speeds.emplace_back(samples[i].t,
                        std::hypot(samples[i].x - samples[back].x, samples[i].y - samples[back].y) / window);
  }
  ASSERT_FALSE(speeds.empty());
  double steady = 0.0;
  n = 0;
  for (const auto& [t, v] : speeds)
    if (t >= after - 10.0)
    {
      steady += v;
      ++n;
    }
  steady /= std::max(n, 1);
  double recovered = -1.0;
  for (size_t i = 0; i < speeds.size() && recovered < 0.0; ++i)
  {
    bool stays = true;
    for (size_t j = i; j < speeds.size() && stays; ++j)
      stays = speeds[j].second >= 0.9 * steady;
    if (stays)
      recovered = speeds[i].first;
  }
  // The first measurable speed needs one stroke of samples after the change: the time counts it.
  ROS_INFO_STREAM("deploy_test: density 4000 -> 2000: stroke " << period << " s, new steady speed " << steady
                                                               << " m/s, back to >= 90% of it " << recovered
                                                               << " s after the change");
  RecordProperty("steady_speed_after_change", std::to_string(steady));
  RecordProperty("recovery_s", std::to_string(recovered));
  EXPECT_GT(steady, 0.05) << "the policy stopped swimming in the thinner water";
  EXPECT_GE(recovered, 0.0);
  EXPECT_LE(recovered, 5.0) << "the speed took " << recovered << " s to settle within 10% of its new value";
}

// Last: it ends the node.
TEST_F(DeployTest, SigintSendsAStopCommandAndExitsCleanly)
{
  std::vector<std::vector<double>> commands;
  ros::Subscriber sub = nh_.subscribe<std_msgs::Float64MultiArray>("/swimmer/joint_commands", 1000,
                                                                   [&](const std_msgs::Float64MultiArray::ConstPtr& m)
                                                                   {
                                                                     std::lock_guard<std::mutex> lock(mutex_);
                                                                     commands.push_back(m->data);
                                                                   });
  const auto received = [&]
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return commands.size();
  };
  ASSERT_TRUE(waitFor([&] { return received() >= 20; }, 30.0)) << "no joint_commands while deployed";
  int status = 0;
  ASSERT_TRUE(policy_.signalAndWait(SIGINT, 10.0, &status)) << "snake_deploy did not end within 10 s of SIGINT";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "wait status " << status;
  ros::WallDuration(0.5).sleep();  // the last message's way through the subscriber's queue
  sub.shutdown();
  std::lock_guard<std::mutex> lock(mutex_);
  // The gait's efforts are far from zero; the node's last word is the stop: zero effort on every joint.
  bool moving = false;
  for (size_t i = 0; i + 1 < commands.size(); ++i)
    for (double e : commands[i])
      moving = moving || std::abs(e) > 0.1;
  EXPECT_TRUE(moving) << "the deployed gait sent no effort above 0.1 before the stop";
  const std::vector<double>& last = commands.back();
  EXPECT_EQ(last.size(), 2u);
  for (double e : last)
    EXPECT_EQ(e, 0.0) << "the last joint_commands after SIGINT is not a stop";
}

}  // namespace

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "deploy_test");
  ros::AsyncSpinner spinner(1);  // the callbacks run while the test waits or blocks in a service call
  spinner.start();
  return RUN_ALL_TESTS();
}
