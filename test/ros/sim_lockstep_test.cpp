// rostest, lockstep mode (sim_lockstep.test: max_episode_steps 20): one joint_states + odom + step_info per
// command stamped one control period later, repeatability by seed, the ~step service equal to the topic path,
// a sim clock that never runs backwards, bad commands rejected and counted without touching the physics,
// the observation rebuilt from joint_states + odom equal to the service's and the in-process env's, pause,
// set_fluid's checks, and a non-zero exit for bad params.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "sim_test_client.h"
#include "snake_rl/env/swimmer.h"

using snake_rl::bridge::fromMessages;
using snake_rl::bridge::GeneralizedCoordinates;
using snake_rl::bridge::test::SimClient;
using snake_rl::bridge::test::TopicReply;

namespace
{
constexpr uint64_t kPeriodNs = 40000000;  // 0.04 s
constexpr int kMaxEpisodeSteps = 20;      // as set in sim_lockstep.test

SimClient* client = nullptr;

std::vector<double> action(int k)
{
  return {std::sin(0.4 * k + 0.3), std::cos(0.25 * k)};
}

/// Everything a state message pair says, for exact comparison.
std::vector<double> flatten(const sensor_msgs::JointState& js, const nav_msgs::Odometry& od)
{
  std::vector<double> v = js.position;
  v.insert(v.end(), js.velocity.begin(), js.velocity.end());
  v.insert(v.end(), js.effort.begin(), js.effort.end());
  const auto& p = od.pose.pose;
  const auto& t = od.twist.twist;
  for (double x : {p.position.x, p.position.y, p.orientation.z, p.orientation.w, t.linear.x, t.linear.y, t.angular.z})
    v.push_back(x);
  return v;
}

/// The states of `n` commands sent over the topic after reset(seed).
std::vector<std::vector<double>> topicRun(int64_t seed, int n)
{
  client->reset(seed);
  std::vector<std::vector<double>> states;
  for (int k = 0; k < n; ++k)
  {
    const TopicReply r = client->stepTopic(action(k));
    states.push_back(flatten(r.joint_state, r.odom));
  }
  return states;
}

/// The observation a ROS-side env rebuilds from the pair, with SwimmerTask.
Eigen::VectorXd rebuild(const snake_rl::env::Task& task, const sensor_msgs::JointState& js,
                        const nav_msgs::Odometry& od, const std::vector<std::string>& names, double* yaw)
{
  const GeneralizedCoordinates q = fromMessages(js, od, names, *yaw);
  *yaw = q.qpos[2];
  return task.observation(q.qpos, q.qvel);
}

void expectSameObservation(const Eigen::VectorXd& rebuilt, const std::vector<double>& expected, int step)
{
  ASSERT_EQ(rebuilt.size(), static_cast<Eigen::Index>(expected.size()));
  EXPECT_NEAR(rebuilt[0], expected[0], 1e-12) << "yaw, step " << step;
  for (int i = 1; i < rebuilt.size(); ++i)
    EXPECT_EQ(rebuilt[i], expected[i]) << "index " << i << ", step " << step;
}

snake_rl::env::SwimmerParams paramsOf(const snake_rl::GetInfo::Response& info)
{
  snake_rl::env::SwimmerParams p;
  p.timestep = info.timestep;
  p.frame_skip = static_cast<int>(info.frame_skip);
  p.viscosity = info.viscosity;
  p.density = info.density;
  p.max_episode_steps = static_cast<int>(info.max_episode_steps);
  return p;
}

/// Runs the sim binary as node `name` with extra args against this master (a hang counts as exit 124).
/// Returns its exit status and puts its output in `output`.
int runSim(const std::string& name, const std::string& args, std::string* output)
{
  const std::string cmd = "timeout 10 " + std::string(SWIMMER_SIM_BIN) + " __name:=" + name + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe)
    return -1;
  char buffer[512];
  while (fgets(buffer, sizeof(buffer), pipe))
    *output += buffer;
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
}  // namespace

TEST(SimLockstep, GetInfoDescribesTheSwimmer)
{
  const snake_rl::GetInfo::Response info = client->info();
  ASSERT_EQ(info.joint_names, (std::vector<std::string>{"joint_1", "joint_2"}));
  EXPECT_EQ(info.action_dim, 2u);
  EXPECT_EQ(info.observation_dim, 8u);
  EXPECT_DOUBLE_EQ(info.control_period, 0.04);
  EXPECT_EQ(info.mode, "lockstep");
  EXPECT_EQ(info.max_episode_steps, static_cast<uint32_t>(kMaxEpisodeSteps));
  EXPECT_NEAR(info.upper_limits[0], 100.0 * M_PI / 180.0, 1e-12);
  EXPECT_EQ(info.head_frame, "base_link");
}

TEST(SimLockstep, EachCommandGetsExactlyOneStatePairOnePeriodLater)
{
  const snake_rl::Reset::Response start = client->reset(1);
  client->clear();
  uint64_t stamp = start.joint_state.header.stamp.toNSec();
  const int n = kMaxEpisodeSteps + 10;  // crosses one truncation
  for (int k = 0; k < n; ++k)
  {
    const TopicReply r = client->stepTopic(action(k));
    ASSERT_TRUE(r.info.accepted) << r.info.message;
    stamp += kPeriodNs;
    EXPECT_EQ(r.info.header.stamp.toNSec(), stamp) << "step " << k;
    EXPECT_EQ(r.joint_state.header.stamp.toNSec(), stamp);
    EXPECT_EQ(r.odom.header.stamp.toNSec(), stamp);
    const bool ends = k + 1 == kMaxEpisodeSteps;
    EXPECT_EQ(r.info.truncated, ends) << "step " << k;
    EXPECT_EQ(r.info.reset, ends);
    EXPECT_FALSE(r.info.terminated);
    EXPECT_EQ(r.info.final_observation.size(), ends ? 8u : 0u);
    EXPECT_EQ(r.info.episode, start.episode + (k + 1 >= kMaxEpisodeSteps ? 1 : 0));
    EXPECT_EQ(r.info.episode_step, static_cast<uint32_t>(ends ? 0 : (k + 1) % kMaxEpisodeSteps));
  }
  client->spinFor(0.3);  // nothing else may come
  EXPECT_EQ(client->infos.size(), static_cast<size_t>(n));
  EXPECT_EQ(client->joint_states.size(), static_cast<size_t>(n));
  EXPECT_EQ(client->odoms.size(), static_cast<size_t>(n));
}

TEST(SimLockstep, SameSeedGivesTheSameStateSequence)
{
  const auto first = topicRun(7, kMaxEpisodeSteps + 5);
  const auto second = topicRun(7, kMaxEpisodeSteps + 5);
  const auto other = topicRun(8, kMaxEpisodeSteps + 5);
  ASSERT_EQ(first.size(), second.size());
  for (size_t k = 0; k < first.size(); ++k)
    EXPECT_EQ(first[k], second[k]) << "step " << k;
  EXPECT_NE(first[0], other[0]);
}

TEST(SimLockstep, StepServiceGivesTheSameStatesAsTheTopicPath)
{
  const int n = kMaxEpisodeSteps + 5;
  client->reset(7);
  std::vector<TopicReply> topic;
  topic.reserve(n);
  for (int k = 0; k < n; ++k)
    topic.push_back(client->stepTopic(action(k)));

  client->reset(7);
  for (int k = 0; k < n; ++k)
  {
    const snake_rl::Step::Response res = client->stepService(action(k));
    ASSERT_TRUE(res.success) << res.message;
    EXPECT_EQ(res.reward, topic[k].info.reward) << "step " << k;
    EXPECT_EQ(res.truncated, topic[k].info.truncated);
    if (!res.truncated)
    {
      EXPECT_EQ(flatten(res.joint_state, res.odom), flatten(topic[k].joint_state, topic[k].odom)) << "step " << k;
      EXPECT_EQ(res.observation, topic[k].info.observation);
      continue;
    }
    // The topic path reset by itself: its final_observation is the service's end state, and its state is what
    // ~reset with the continued RNG stream gives.
    EXPECT_EQ(res.observation, topic[k].info.final_observation);
    const snake_rl::Reset::Response again = client->reset(-1);
    EXPECT_EQ(flatten(again.joint_state, again.odom), flatten(topic[k].joint_state, topic[k].odom));
    EXPECT_EQ(again.observation, topic[k].info.observation);
  }
}

TEST(SimLockstep, SimTimeNeverGoesBackwards)
{
  client->reset(2);
  client->clear();
  for (int k = 0; k < kMaxEpisodeSteps + 3; ++k)  // a truncation reset
    client->stepTopic(action(k));
  client->reset(2);  // explicit resets, both kinds
  client->reset(-1);
  client->stepService(action(0), 3);
  for (int k = 0; k < 3; ++k)
    client->stepTopic(action(k));
  client->spinFor(0.2);
  ASSERT_GT(client->joint_states.size(), static_cast<size_t>(kMaxEpisodeSteps));
  for (size_t i = 1; i < client->joint_states.size(); ++i)
    EXPECT_LT(client->joint_states[i - 1].header.stamp, client->joint_states[i].header.stamp) << "message " << i;
  for (size_t i = 1; i < client->infos.size(); ++i)
    EXPECT_LT(client->infos[i - 1].header.stamp, client->infos[i].header.stamp) << "step_info " << i;
}

TEST(SimLockstep, BadCommandsAreRejectedCountedAndNeverReachThePhysics)
{
  const snake_rl::GetInfo::Response before = client->info();
  client->reset(5);
  const TopicReply a = client->stepTopic(action(0));
  client->clear();
  const double inf = std::numeric_limits<double>::infinity();
  for (const std::vector<double>& bad :
       {std::vector<double>{0.5}, {0.1, 0.2, 0.3}, {std::nan(""), 0.0}, {0.0, inf}, {-inf, 0.2}})
  {
    const TopicReply r = client->stepTopic(bad);
    EXPECT_FALSE(r.info.accepted);
    EXPECT_NE(r.info.message.find("rejected"), std::string::npos) << r.info.message;
    EXPECT_EQ(r.info.header.stamp, a.info.header.stamp);  // the clock did not move
    EXPECT_EQ(r.info.observation, a.info.observation);
  }
  const snake_rl::Step::Response bad_srv = client->stepService({std::nan(""), 0.0});
  EXPECT_FALSE(bad_srv.success);
  EXPECT_NE(bad_srv.message.find("rejected"), std::string::npos);
  EXPECT_EQ(bad_srv.observation, a.info.observation);
  client->spinFor(0.2);
  EXPECT_TRUE(client->joint_states.empty());  // no state was published for them
  EXPECT_EQ(client->info().rejected_commands, before.rejected_commands + 6);

  // The node still answers, from the untouched state: the same as without the bad commands in between.
  const TopicReply b = client->stepTopic(action(1));
  ASSERT_TRUE(b.info.accepted);
  EXPECT_EQ(b.info.header.stamp.toNSec(), a.info.header.stamp.toNSec() + kPeriodNs);
  client->reset(5);
  client->stepTopic(action(0));
  const TopicReply clean = client->stepTopic(action(1));
  EXPECT_EQ(flatten(b.joint_state, b.odom), flatten(clean.joint_state, clean.odom));
}

TEST(SimLockstep, OutOfRangeEffortsAreClampedAndCounted)
{
  const uint64_t clamped_before = client->info().clamped_commands;
  client->reset(5);
  const TopicReply over = client->stepTopic({3.0, -2.0});
  client->reset(5);
  const TopicReply limit = client->stepTopic({1.0, -1.0});
  ASSERT_TRUE(over.info.accepted);
  EXPECT_NE(over.info.message.find("clamped"), std::string::npos);
  EXPECT_EQ(over.joint_state.effort, (std::vector<double>{150.0, -150.0}));
  EXPECT_EQ(over.joint_state.position, limit.joint_state.position);
  EXPECT_EQ(client->info().clamped_commands, clamped_before + 1);
}

TEST(SimLockstep, ObservationRebuiltFromMessagesEqualsTheStepObservation)
{
  const snake_rl::GetInfo::Response info = client->info();
  snake_rl::env::Swimmer reference(info.model, paramsOf(info));
  const snake_rl::env::Task& task = reference.task();
  const int n = kMaxEpisodeSteps - 1;

  // The service path, against the in-process env from the same seed.
  const snake_rl::Reset::Response start = client->reset(9);
  const Eigen::VectorXd obs0 = reference.reset(9);
  EXPECT_EQ(start.observation, snake_rl::bridge::toStdVector(obs0));
  double yaw = 0.0;
  expectSameObservation(rebuild(task, start.joint_state, start.odom, info.joint_names, &yaw), start.observation, -1);
  for (int k = 0; k < n; ++k)
  {
    const snake_rl::Step::Response res = client->stepService(action(k));
    const snake_rl::env::StepResult expected = reference.step(snake_rl::bridge::toEigen(action(k)));
    ASSERT_EQ(res.observation, snake_rl::bridge::toStdVector(expected.observation)) << "step " << k;
    EXPECT_EQ(res.reward, expected.reward);
    expectSameObservation(rebuild(task, res.joint_state, res.odom, info.joint_names, &yaw), res.observation, k);
  }

  // The topic path: step_info's observation against its joint_states + odom.
  client->reset(9);
  yaw = 0.0;
  for (int k = 0; k < n; ++k)
  {
    const TopicReply r = client->stepTopic(action(k));
    expectSameObservation(rebuild(task, r.joint_state, r.odom, info.joint_names, &yaw), r.info.observation, k);
  }
}

TEST(SimLockstep, PausedNodeIgnoresCommands)
{
  client->reset(4);
  const TopicReply a = client->stepTopic(action(0));
  const uint64_t ignored = client->info().ignored_commands;
  ASSERT_TRUE(client->setPaused(true));
  EXPECT_TRUE(client->info().paused);
  const TopicReply r = client->stepTopic(action(1));
  EXPECT_FALSE(r.info.accepted);
  EXPECT_NE(r.info.message.find("paused"), std::string::npos);
  EXPECT_EQ(r.info.header.stamp, a.info.header.stamp);
  EXPECT_FALSE(client->stepService(action(1)).success);
  EXPECT_EQ(client->info().ignored_commands, ignored + 2);
  ASSERT_TRUE(client->setPaused(false));
  const TopicReply b = client->stepTopic(action(1));
  EXPECT_TRUE(b.info.accepted);
  EXPECT_EQ(b.info.header.stamp.toNSec(), a.info.header.stamp.toNSec() + kPeriodNs);
}

TEST(SimLockstep, SetFluidChecksItsArguments)
{
  EXPECT_FALSE(client->setFluid(-1.0, 4000.0).success);
  EXPECT_FALSE(client->setFluid(0.1, std::nan("")).success);
  EXPECT_FALSE(client->setFluid(std::numeric_limits<double>::infinity(), 1.0).success);
  EXPECT_DOUBLE_EQ(client->info().viscosity, 0.1);
  EXPECT_DOUBLE_EQ(client->info().density, 4000.0);  // a refusal changes neither
  const snake_rl::SetFluid::Response ok = client->setFluid(0.2, 3000.0);
  EXPECT_TRUE(ok.success) << ok.message;
  EXPECT_DOUBLE_EQ(client->info().density, 3000.0);
  EXPECT_DOUBLE_EQ(client->info().viscosity, 0.2);
  EXPECT_TRUE(client->setFluid(0.1, 4000.0).success);  // the defaults again, for the other tests
}

TEST(SimLockstep, BadParamsMakeTheNodeExitNonZeroNamingTheParam)
{
  // (args, what the fatal message must name); each run gets its own node name, so its private params stay its own.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"_mode:=warp", "~mode"},
      {"_timestep:=-0.01", "~timestep"},
      {"_timestep:=fast", "~timestep"},
      {"_frame_skip:=0", "~frame_skip"},
      {"_realtime_factor:=0", "~realtime_factor"},
      {"_seed:=-3", "~seed"},
      {"_max_episode_steps:=-1", "~max_episode_steps"},
      {"_model:=/nonexistent/robot.urdf", "/nonexistent/robot.urdf"},
  };
  for (size_t i = 0; i < cases.size(); ++i)
  {
    std::string output;
    EXPECT_EQ(runSim("bad_sim_" + std::to_string(i), cases[i].first, &output), 1) << cases[i].first << ": " << output;
    EXPECT_NE(output.find(cases[i].second), std::string::npos) << cases[i].first << ": " << output;
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_lockstep_test");
  ros::NodeHandle nh;
  SimClient sim_client;
  client = &sim_client;
  if (!sim_client.connect())
  {
    ADD_FAILURE() << "swimmer_sim did not come up";
    return 1;
  }
  return RUN_ALL_TESTS();
}
