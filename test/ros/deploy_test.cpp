// rostest (deploy.test: swimmer_sim in realtime mode, one endless episode): deploy mode moves the swimmer forward.
// The suite makes its own checkpoint first (a short PPO run of the train tool into a temp dir; nothing binary is
// committed), then starts snake_policy with ~mode deploy on it (deploy needs ~checkpoint at start-up, so the node
// cannot be in the .test file), and measures the head's +x travel on /swimmer/odom over a fixed span of sim time
// (sim time, not wall time: a loaded machine slows the sim, not the distance per sim second).
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>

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

    if (!policy_.start({SNAKE_POLICY_BIN, "__name:=snake_policy", "_mode:=deploy",
                        "_checkpoint:=" + checkpoint_.string(), "_sim_ns:=swimmer"}))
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
    status_sub_ = nh_.subscribe<snake_rl::TrainingStatus>("/snake_policy/status", 10,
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
    ASSERT_FALSE(policy_.exited(&status)) << "snake_policy ended at start-up (status " << status << ")";
    ASSERT_TRUE(up) << "snake_policy did not report deploying with commands sent within 90 s (state '"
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
  ASSERT_TRUE(ros::service::waitForService("/snake_policy/get_status", ros::Duration(30.0)));
  snake_rl::GetStatus srv;
  ASSERT_TRUE(ros::service::call("/snake_policy/get_status", srv));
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

}  // namespace

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "deploy_test");
  ros::AsyncSpinner spinner(1);  // the callbacks run while the test waits or blocks in a service call
  spinner.start();
  return RUN_ALL_TESTS();
}
