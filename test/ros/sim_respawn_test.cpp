// rostest (sim_respawn.test: one lockstep sim with respawn="true", max_episode_steps 20, seed 0): the sim is killed
// with SIGKILL (a crash: no unregistering, no goodbye) mid-episode. RosSwimmerEnv must not hang: step() reports
// the wait, returns interrupted with the respawned sim's first state and steps on normally; a reset() waits the
// same way; with should_abort set the blocked step() throws SimUnavailable at once; a sim frozen (SIGSTOP) for
// longer than the step timeout counts as lost, its late answer never taken for a reply; and no service call to a
// frozen sim (~reset, ~get_info, ~save_state) outlasts its deadline.

#include "snake_rl/GetInfo.h"

#include <gtest/gtest.h>
#include <ros/master.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <sys/types.h>
#include <csignal>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "node_pid.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/ros/ros_swimmer_env.h"

using snake_rl::bridge::RosSwimmerEnv;
using snake_rl::bridge::RosSwimmerEnvOptions;

namespace
{
constexpr int kMaxEpisodeSteps = 20;  // as set in sim_respawn.test
constexpr const char* kSimNode = "/swimmer/swimmer_sim";
constexpr double kStepTimeout = 3.0;  // s; the crash is seen sooner, by the dropped connection

Eigen::VectorXd action(int k)
{
  Eigen::VectorXd a(2);
  a << std::sin(0.4 * k + 0.3), std::cos(0.25 * k);
  return a;
}

bool same(const Eigen::VectorXd& a, const Eigen::VectorXd& b)
{
  return a.size() == b.size() && (a.array() == b.array()).all();
}

/// The sim's pid as its own XML-RPC server tells it (what rosnode info shows); -1 while no live node answers.
int simPid()
{
  return snake_rl_test::nodePid(kSimNode);
}

double simTime()
{
  snake_rl::GetInfo srv;
  EXPECT_TRUE(ros::service::call(std::string(kSimNode) + "/get_info", srv));
  return srv.response.sim_time;
}

/// Kills the sim as a crash would; returns its pid.
int crashSim()
{
  const int pid = simPid();
  EXPECT_GT(pid, 0);
  if (pid > 0)
  {
    EXPECT_EQ(kill(pid, SIGKILL), 0);
  }
  return pid;
}

/// The in-process twin of a freshly (re)spawned sim with the test's params: it has reset itself with seed 0.
std::unique_ptr<snake_rl::env::Swimmer> freshTwin()
{
  snake_rl::env::SwimmerParams p;
  p.max_episode_steps = kMaxEpisodeSteps;
  auto twin = std::make_unique<snake_rl::env::Swimmer>(std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/swimmer3.urdf", p);
  twin->reset(0);
  return twin;
}

double since(std::chrono::steady_clock::time_point t0)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

TEST(SimRespawn, AStepThroughACrashReturnsInterruptedAndSteppingGoesOn)
{
  std::vector<bool> events;
  RosSwimmerEnvOptions options;
  options.step_timeout = kStepTimeout;
  options.on_wait_for_sim = [&](bool waiting) { events.push_back(waiting); };
  RosSwimmerEnv env("swimmer", options);
  env.reset(1);
  for (int k = 0; k < 5; ++k)
    ASSERT_FALSE(env.step(action(k)).interrupted);
  ASSERT_TRUE(events.empty());

  const int old_pid = crashSim();
  const auto t0 = std::chrono::steady_clock::now();
  const snake_rl::env::StepResult r = env.step(action(5));
  const double waited = since(t0);
  EXPECT_LT(waited, 20.0);
  EXPECT_TRUE(r.interrupted);
  EXPECT_FALSE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_EQ(events, (std::vector<bool>{true, false}));
  EXPECT_EQ(env.interruptions(), 1u);
  const int new_pid = simPid();
  EXPECT_GT(new_pid, 0);
  EXPECT_NE(new_pid, old_pid);

  // The respawned sim reset itself with its ~seed, the env reset it once more (RNG stream continued): exactly
  // the in-process twin's second episode. From there a full episode runs as in-process.
  const std::unique_ptr<snake_rl::env::Swimmer> twin = freshTwin();
  ASSERT_EQ(r.observation.size(), 8);
  EXPECT_TRUE(r.observation.allFinite());
  EXPECT_TRUE(same(r.observation, twin->reset()));
  for (int k = 0; k < kMaxEpisodeSteps; ++k)
  {
    const snake_rl::env::StepResult s = env.step(action(k));
    const snake_rl::env::StepResult t = twin->step(action(k));
    ASSERT_FALSE(s.interrupted) << "step " << k;
    EXPECT_TRUE(same(s.observation, t.observation)) << "step " << k;
    EXPECT_EQ(s.reward, t.reward) << "step " << k;
    EXPECT_EQ(s.truncated, k + 1 == kMaxEpisodeSteps) << "step " << k;
  }
  EXPECT_TRUE(same(env.reset(), twin->reset()));
  EXPECT_FALSE(env.step(action(0)).interrupted);
  EXPECT_EQ(events.size(), 2u);
  ROS_INFO_STREAM("sim_respawn: the step through the crash took " << waited << " s");
}

TEST(SimRespawn, AResetWhileTheSimIsGoneWaitsForItAndResets)
{
  std::vector<bool> events;
  RosSwimmerEnvOptions options;
  options.step_timeout = kStepTimeout;
  options.on_wait_for_sim = [&](bool waiting) { events.push_back(waiting); };
  RosSwimmerEnv env("swimmer", options);
  env.reset(2);
  env.step(action(0));
  crashSim();
  // Give the crash time to be noticed (the kernel closes the sim's sockets), so reset() meets a dead sim.
  ros::WallDuration(0.2).sleep();
  const Eigen::VectorXd obs = env.reset(7);
  const std::unique_ptr<snake_rl::env::Swimmer> twin = freshTwin();
  EXPECT_TRUE(same(obs, twin->reset(7)));
  EXPECT_EQ(events, (std::vector<bool>{true, false}));
  const snake_rl::env::StepResult s = env.step(action(0));
  EXPECT_FALSE(s.interrupted);
  EXPECT_TRUE(same(s.observation, twin->step(action(0)).observation));
}

TEST(SimRespawn, AnAbortWhileTheSimIsGoneThrowsSimUnavailableAndTheEnvRecoversLater)
{
  std::vector<bool> events;
  std::atomic<bool> abort{false};
  RosSwimmerEnvOptions options;
  options.step_timeout = kStepTimeout;
  options.on_wait_for_sim = [&](bool waiting) { events.push_back(waiting); };
  options.should_abort = [&] { return abort.load(); };
  RosSwimmerEnv env("swimmer", options);
  env.reset(3);
  for (int k = 0; k < 3; ++k)
    env.step(action(k));

  abort = true;
  crashSim();
  const auto t0 = std::chrono::steady_clock::now();
  bool threw = false;
  try
  {
    env.step(action(3));
  }
  catch (const snake_rl::EnvUnavailable& e)  // what the trainer catches
  {
    threw = dynamic_cast<const snake_rl::SimUnavailable*>(&e) != nullptr;
    EXPECT_NE(std::string(e.what()).find("aborted"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(threw);
  EXPECT_LT(since(t0), kStepTimeout + 1.0);
  EXPECT_EQ(events, (std::vector<bool>{true, false}));

  // Once the owner lets it, the env waits for the respawned sim and reports the lost episode.
  abort = false;
  const snake_rl::env::StepResult r = env.step(action(3));
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.observation.size(), 8);
  EXPECT_EQ(events, (std::vector<bool>{true, false, true, false}));
  // A trainer answers the interruption with reset(): that is the same state, with no second ~reset.
  const double t = simTime();
  EXPECT_TRUE(same(env.reset(), r.observation));
  EXPECT_EQ(simTime(), t);
  EXPECT_FALSE(env.step(action(4)).interrupted);
}

TEST(SimRespawn, ASimSlowerThanTheStepTimeoutCountsAsLostAndItsLateAnswerIsNeverTakenForAReply)
{
  std::vector<bool> events;
  RosSwimmerEnvOptions options;
  options.step_timeout = 1.0;
  options.on_wait_for_sim = [&](bool waiting) { events.push_back(waiting); };
  RosSwimmerEnv env("swimmer", options);
  const std::unique_ptr<snake_rl::env::Swimmer> twin = freshTwin();
  env.reset(4);
  twin->reset(4);
  for (int k = 0; k < 3; ++k)
    env.step(action(k));
  for (int k = 0; k < 3; ++k)
    twin->step(action(k));

  // Frozen for longer than the step timeout: the command sent meanwhile is answered only after the env gave up.
  const int pid = simPid();
  ASSERT_GT(pid, 0);
  ASSERT_EQ(kill(pid, SIGSTOP), 0);
  std::thread thaw(
      [pid]
      {
        std::this_thread::sleep_for(std::chrono::milliseconds(2000));
        kill(pid, SIGCONT);
      });
  const auto t0 = std::chrono::steady_clock::now();
  const snake_rl::env::StepResult r = env.step(action(3));
  const double waited = since(t0);
  thaw.join();
  EXPECT_GE(waited, 1.9);
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(events, (std::vector<bool>{true, false}));
  EXPECT_EQ(simPid(), pid);  // the same process, not a respawn

  // The new episode's first state does not depend on whether the late command was applied before the reset;
  // had it been applied after it, or its answer been taken for the next step's, the steps below would differ.
  EXPECT_TRUE(same(r.observation, twin->reset()));
  for (int k = 0; k < 5; ++k)
  {
    const snake_rl::env::StepResult s = env.step(action(10 + k));
    ASSERT_FALSE(s.interrupted) << "step " << k;
    EXPECT_TRUE(same(s.observation, twin->step(action(10 + k)).observation)) << "step " << k;
  }
}

namespace
{
/// Freezes the sim (SIGSTOP) now and thaws it (SIGCONT) after `seconds`, or when destroyed.
class Freeze
{
public:
  explicit Freeze(double seconds) : pid_(simPid())
  {
    EXPECT_GT(pid_, 0);
    if (pid_ <= 0)
      return;
    EXPECT_EQ(kill(pid_, SIGSTOP), 0);
    thaw_ = std::thread(
        [this, seconds]
        {
          std::unique_lock<std::mutex> lock(mutex_);
          cv_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return stop_; });
          kill(pid_, SIGCONT);
        });
  }
  ~Freeze()
  {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thaw_.joinable())
      thaw_.join();
  }
  Freeze(const Freeze&) = delete;
  Freeze& operator=(const Freeze&) = delete;

private:
  int pid_;
  std::thread thaw_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
};
}  // namespace

TEST(SimRespawn, AStepToASimFrozenForLongGivesUpAtTheReconnectTimeoutAndTheEnvGoesOnWhenItThaws)
{
  RosSwimmerEnvOptions options;
  options.step_timeout = 1.0;
  options.reconnect_timeout = 3.0;
  RosSwimmerEnv env("swimmer", options);
  env.reset(6);
  for (int k = 0; k < 3; ++k)
    env.step(action(k));
  {
    // Its topics and services stay connected, so only deadlines can end the waits: the step's answer (1 s),
    // then every ~get_info and ~reset call while the env looks for the sim again, until the reconnect timeout.
    const Freeze freeze(20.0);
    const auto t0 = std::chrono::steady_clock::now();
    bool threw = false;
    try
    {
      env.step(action(3));
    }
    catch (const snake_rl::SimUnavailable& e)
    {
      threw = true;
      EXPECT_NE(std::string(e.what()).find("gave up"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(threw);
    const double waited = since(t0);
    EXPECT_GE(waited, options.step_timeout + options.reconnect_timeout - 0.2);
    EXPECT_LT(waited, options.step_timeout + options.reconnect_timeout + options.step_timeout + 1.5);

    // A seeded reset calls ~reset: that call has the same deadline.
    const auto t1 = std::chrono::steady_clock::now();
    EXPECT_THROW(env.reset(7), snake_rl::SimUnavailable);
    EXPECT_LT(since(t1), options.reconnect_timeout + 2 * options.step_timeout + 1.5);
  }
  // Thawed: the env finds the same sim again and goes on.
  const Eigen::VectorXd obs = env.reset(8);
  EXPECT_EQ(obs.size(), 8);
  for (int k = 0; k < 5; ++k)
    EXPECT_FALSE(env.step(action(20 + k)).interrupted) << "step " << k;
}

TEST(SimRespawn, AnAbortEndsACallToAFrozenSimAtOnce)
{
  // The policy node's slices: its should_abort ends waits after a fraction of a second so that its own services
  // stay answered. A ~reset call to a frozen sim must end then too, not at the step timeout.
  std::atomic<bool> abort{false};
  RosSwimmerEnvOptions options;
  options.step_timeout = 5.0;
  options.should_abort = [&] { return abort.load(); };
  RosSwimmerEnv env("swimmer", options);
  env.reset(10);
  {
    const Freeze freeze(20.0);
    std::thread trip(
        [&abort]
        {
          std::this_thread::sleep_for(std::chrono::milliseconds(500));
          abort = true;
        });
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_THROW(env.reset(11), snake_rl::SimUnavailable);
    const double waited = since(t0);
    trip.join();
    EXPECT_GE(waited, 0.45);
    EXPECT_LT(waited, 0.8);
  }
  abort = false;
  EXPECT_EQ(env.reset(12).size(), 8);
  EXPECT_FALSE(env.step(action(0)).interrupted);
}

TEST(SimRespawn, SavingTheStateOfAFrozenSimEndsAtTheStepTimeout)
{
  RosSwimmerEnvOptions options;
  options.step_timeout = 1.0;
  options.reconnect_timeout = 2.0;
  RosSwimmerEnv env("swimmer", options);
  env.reset(9);
  env.step(action(0));
  {
    const Freeze freeze(20.0);
    const auto t0 = std::chrono::steady_clock::now();
    snake_rl::BinaryWriter out;
    env.saveState(out);  // the sim does not answer: the state is saved as lost, the next step starts afresh
    EXPECT_LT(since(t0), options.step_timeout + 1.0);
  }
  const snake_rl::env::StepResult r = env.step(action(1));
  EXPECT_TRUE(r.interrupted);
  EXPECT_FALSE(env.step(action(2)).interrupted);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_respawn_test");
  ros::NodeHandle nh;
  if (!ros::service::waitForService(std::string(kSimNode) + "/get_info", ros::Duration(30.0)))
  {
    ADD_FAILURE() << "swimmer_sim did not come up";
    return 1;
  }
  return RUN_ALL_TESTS();
}
