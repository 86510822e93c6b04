// rostest, realtime mode (sim_realtime.test; hztest checks the rates there too): every control period is
// published once at 25 Hz of wall time, the latest command is held until ~command_timeout, bad commands are
// rejected while the node keeps running, step_command is answered IGNORED, ~step is refused, and pause stops
// the clock.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>
#include <string>
#include <vector>

#include "sim_test_client.h"
#include "snake_rl/StepCommand.h"

using snake_rl::bridge::test::SimClient;

namespace
{
constexpr uint64_t kPeriodNs = 40000000;  // 0.04 s

SimClient* client = nullptr;

bool effortIs(const sensor_msgs::JointState& js, double e0, double e1)
{
  return js.effort.size() == 2 && std::abs(js.effort[0] - e0) < 1e-9 && std::abs(js.effort[1] - e1) < 1e-9;
}

/// Wall time (s) when a joint_states message with these efforts arrives, or a negative number on a timeout.
double waitForEffort(double e0, double e1, double timeout)
{
  size_t seen = client->joint_states.size();
  double when = -1.0;
  SimClient::waitFor(
      [&]
      {
        for (; seen < client->joint_states.size(); ++seen)
          if (effortIs(client->joint_states[seen], e0, e1))
          {
            when = ros::WallTime::now().toSec();
            return true;
          }
        return false;
      },
      timeout);
  return when;
}
}  // namespace

TEST(SimRealtime, EveryControlPeriodIsPublishedOnceAt25Hz)
{
  client->clear();
  const double start = ros::WallTime::now().toSec();
  SimClient::spinFor(2.0);
  const double elapsed = ros::WallTime::now().toSec() - start;
  const auto& js = client->joint_states;
  ASSERT_GT(js.size(), 10u);
  EXPECT_NEAR(static_cast<double>(js.size()) / elapsed, 25.0, 3.0);
  EXPECT_NEAR(static_cast<double>(client->odoms.size()) / elapsed, 25.0, 3.0);
  for (size_t i = 1; i < js.size(); ++i)
    EXPECT_EQ(js[i].header.stamp.toNSec() - js[i - 1].header.stamp.toNSec(), kPeriodNs) << "message " << i;
}

TEST(SimRealtime, HoldsTheLatestCommandUntilTheTimeoutThenZeroEffort)
{
  client->clear();
  client->publish({0.5, -0.2});  // once
  const double applied = waitForEffort(75.0, -30.0, 2.0);
  ASSERT_GT(applied, 0.0) << "the command was never applied";
  const double dropped = waitForEffort(0.0, 0.0, 2.0);
  ASSERT_GT(dropped, 0.0) << "the effort never dropped to zero";
  EXPECT_NEAR(dropped - applied, 0.5, 0.2);  // ~command_timeout
}

TEST(SimRealtime, BadCommandsAreRejectedAndTheNodeKeepsRunning)
{
  const uint64_t rejected = client->info().rejected_commands;
  // One at a time: realtime mode queues only the latest command, so a burst would lose all but the last.
  for (const std::vector<double>& bad : {std::vector<double>{std::nan(""), 0.0}, {0.1}})
  {
    client->clear();
    client->publish(bad);
    ASSERT_TRUE(SimClient::waitFor(
        [&]
        {
          for (const auto& info : client->infos)
            if (!info.accepted)
              return true;
          return false;
        },
        2.0));
  }
  EXPECT_EQ(client->info().rejected_commands, rejected + 2);
  client->clear();
  SimClient::spinFor(0.5);
  EXPECT_GT(client->joint_states.size(), 5u);
  for (const auto& js : client->joint_states)
    EXPECT_TRUE(effortIs(js, 0.0, 0.0));  // nothing of the bad commands was applied
}

TEST(SimRealtime, StepCommandIsAnsweredIgnoredWithItsSeq)
{
  // step_command is the lockstep protocol's: a realtime sim answers it IGNORED, echoing the seq, and holds
  // nothing of it.
  ros::NodeHandle nh("swimmer");
  ros::Publisher pub = nh.advertise<snake_rl::StepCommand>("step_command", 10);
  ASSERT_TRUE(SimClient::waitFor([&] { return pub.getNumSubscribers() > 0; }, 5.0));
  client->clear();
  snake_rl::StepCommand command;
  command.seq = 77;
  command.effort = {0.5, -0.5};
  pub.publish(command);
  const auto answered = [&]
  {
    for (const auto& info : client->infos)
      if (info.seq == 77)
        return true;
    return false;
  };
  ASSERT_TRUE(SimClient::waitFor(answered, 2.0));
  for (const auto& info : client->infos)
    if (info.seq == 77)
    {
      EXPECT_EQ(info.status, snake_rl::StepInfo::IGNORED);
      EXPECT_FALSE(info.accepted);
      EXPECT_NE(info.message.find("lockstep"), std::string::npos) << info.message;
    }
    else
    {
      EXPECT_EQ(info.seq, 0u);  // the timer's own steps
      EXPECT_EQ(info.status, snake_rl::StepInfo::STEPPED);
    }
  client->clear();
  SimClient::spinFor(0.3);
  for (const auto& js : client->joint_states)
    EXPECT_TRUE(effortIs(js, 0.0, 0.0));  // nothing of it was held
}

TEST(SimRealtime, StepServiceIsRefused)
{
  const snake_rl::Step::Response res = client->stepService({0.1, 0.1});
  EXPECT_FALSE(res.success);
  EXPECT_NE(res.message.find("lockstep"), std::string::npos) << res.message;
}

TEST(SimRealtime, PauseStopsTheClockAndResumeContinuesIt)
{
  ASSERT_TRUE(client->setPaused(true));
  SimClient::spinFor(0.2);  // what was on its way
  const double paused_time = client->info().sim_time;
  client->clear();
  SimClient::spinFor(0.6);
  EXPECT_TRUE(client->joint_states.empty());
  EXPECT_EQ(client->info().sim_time, paused_time);
  ASSERT_TRUE(client->setPaused(false));
  ASSERT_TRUE(SimClient::waitFor([] { return !client->joint_states.empty(); }, 1.0));
  EXPECT_EQ(client->joint_states.front().header.stamp.toNSec(),
            static_cast<uint64_t>(std::llround(paused_time * 1e9)) + kPeriodNs);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_realtime_test");
  ros::NodeHandle nh;
  SimClient sim_client;
  client = &sim_client;
  // connect() proves the connections with a reset; in realtime mode the states keep coming anyway.
  if (!sim_client.connect())
  {
    ADD_FAILURE() << "swimmer_sim did not come up";
    return 1;
  }
  const int result = RUN_ALL_TESTS();
  sim_client.setPaused(false);
  return result;
}
