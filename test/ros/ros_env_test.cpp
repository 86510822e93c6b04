// rostest (ros_env.test: lockstep sims `swimmer`, `swimmer_0`, `swimmer_1`, max_episode_steps 25): RosSwimmerEnv
// against the in-process swimmer the trainer builds: the same spaces, bit-identical episodes across the sim's
// automatic resets, bad actions refused before anything is sent, no round trip for the reset after an automatic
// one, a paused sim waited for, checkpoints that continue bit-exactly, two envs stepping on two threads as they
// do one after the other, a missing sim given up on, and the step rate.

#include "snake_rl/GetInfo.h"
#include "snake_rl/LoadState.h"
#include "snake_rl/SaveState.h"

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "snake_rl/common/serialization.h"
#include "snake_rl/ros/ros_swimmer_env.h"
#include "snake_rl/train/run_config.h"

using snake_rl::bridge::RosSwimmerEnv;
using snake_rl::bridge::RosSwimmerEnvOptions;

namespace
{
constexpr int kMaxEpisodeSteps = 25;  // as set in ros_env.test
constexpr double kPeriod = 0.04;      // s, the default control period

/// Varied efforts, some beyond [-1, 1] (the motors clamp them, the reward charges them as sent).
Eigen::VectorXd action(int k)
{
  Eigen::VectorXd a(2);
  a << 1.3 * std::sin(0.4 * k + 0.3), std::cos(0.25 * k);
  return a;
}

/// The in-process swimmer exactly as the trainer builds it (train::makeEnv, default env options), with the
/// sims' time limit.
snake_rl::env::EnvPtr makeLocal(uint64_t seed = 0)
{
  snake_rl::train::RunConfig config;
  config.algorithm = "ppo";
  config.env = "swimmer";
  config.env_options.max_episode_steps = kMaxEpisodeSteps;
  return snake_rl::train::makeEnv(config, seed);
}

snake_rl::GetInfo::Response simInfo(const std::string& ns = "swimmer")
{
  snake_rl::GetInfo srv;
  EXPECT_TRUE(ros::service::call("/" + ns + "/swimmer_sim/get_info", srv));
  return srv.response;
}

bool setPaused(bool paused)
{
  std_srvs::SetBool srv;
  srv.request.data = paused;
  return ros::service::call("/swimmer/swimmer_sim/set_paused", srv) && srv.response.success;
}

bool same(const Eigen::VectorXd& a, const Eigen::VectorXd& b)
{
  return a.size() == b.size() && (a.array() == b.array()).all();
}

/// Everything an episode run gives, for exact comparison.
struct Trace
{
  std::vector<Eigen::VectorXd> observations;
  std::vector<double> rewards;
  std::vector<int> flags;  // terminated + 2 truncated + 4 interrupted
};

void record(Trace* trace, const snake_rl::env::StepResult& r)
{
  trace->observations.push_back(r.observation);
  trace->rewards.push_back(r.reward);
  trace->flags.push_back(int(r.terminated) + 2 * int(r.truncated) + 4 * int(r.interrupted));
}

void expectSameTrace(const Trace& a, const Trace& b, const std::string& what)
{
  ASSERT_EQ(a.observations.size(), b.observations.size()) << what;
  for (size_t k = 0; k < a.observations.size(); ++k)
  {
    EXPECT_TRUE(same(a.observations[k], b.observations[k]))
        << what << ", entry " << k << ": " << a.observations[k].transpose() << " vs " << b.observations[k].transpose();
    EXPECT_EQ(a.rewards[k], b.rewards[k]) << what << ", entry " << k;
    EXPECT_EQ(a.flags[k], b.flags[k]) << what << ", entry " << k;
  }
}

/// `steps` steps from reset(seed) (or from where the env is, without a seed), resetting after each episode end;
/// the reset observations go into the trace too.
Trace run(snake_rl::env::Env& env, std::optional<uint64_t> seed, int steps, int first_action = 0)
{
  Trace trace;
  if (seed)
    record(&trace, snake_rl::env::StepResult{env.reset(*seed)});
  for (int k = 0; k < steps; ++k)
  {
    const snake_rl::env::StepResult r = env.step(action(first_action + k));
    record(&trace, r);
    if (r.terminated || r.truncated)
      record(&trace, snake_rl::env::StepResult{env.reset()});
  }
  return trace;
}
}  // namespace

TEST(RosEnv, SpacesAndDimsMatchTheInProcessSwimmer)
{
  RosSwimmerEnv env("swimmer");
  const snake_rl::env::EnvPtr local = makeLocal();
  const snake_rl::env::Space& obs = env.observationSpace();
  const snake_rl::env::Space& act = env.actionSpace();
  EXPECT_EQ(obs.kind, local->observationSpace().kind);
  EXPECT_TRUE(same(obs.low, local->observationSpace().low));
  EXPECT_TRUE(same(obs.high, local->observationSpace().high));
  EXPECT_EQ(act.kind, local->actionSpace().kind);
  EXPECT_TRUE(same(act.low, local->actionSpace().low));
  EXPECT_TRUE(same(act.high, local->actionSpace().high));
  EXPECT_EQ(obs.dim(), 8);
  EXPECT_EQ(act.dim(), 2);
  EXPECT_EQ(act.high, Eigen::VectorXd::Ones(2));
  EXPECT_EQ(env.name(), "RosSwimmer(/swimmer)");
  EXPECT_EQ(env.simNamespace(), "/swimmer");
  EXPECT_EQ(env.description().joint_names, (std::vector<std::string>{"joint_1", "joint_2"}));
  EXPECT_EQ(env.description().max_episode_steps, kMaxEpisodeSteps);
  EXPECT_DOUBLE_EQ(env.description().control_period, kPeriod);
  EXPECT_NEAR(env.description().upper_limits[0], 100.0 * M_PI / 180.0, 1e-12);
}

TEST(RosEnv, SameSeedAndActionsGiveBitIdenticalEpisodesAcrossAutomaticResets)
{
  RosSwimmerEnv env("swimmer");
  const snake_rl::env::EnvPtr local = makeLocal();
  const int n = 2 * kMaxEpisodeSteps + 7;  // two automatic resets
  const Trace remote = run(env, 11, n);
  const Trace inprocess = run(*local, 11, n);
  expectSameTrace(remote, inprocess, "seed 11");
  int ends = 0;
  for (int f : remote.flags)
    ends += (f & 2) ? 1 : 0;
  EXPECT_EQ(ends, 2);
  // The episode's end is the final observation, not the sim's next first state.
  const Trace again = run(env, 11, n);
  expectSameTrace(again, remote, "seed 11 again");
  const Trace other = run(env, 12, 3);
  EXPECT_FALSE(same(other.observations[0], remote.observations[0]));
}

TEST(RosEnv, TheTasksGiveBitIdenticalEpisodesThroughTheSimAndInProcess)
{
  // The sims' task params, as ros_env.test sets them.
  snake_rl::train::RunConfig config;
  config.algorithm = "ppo";
  config.env = "swimmer";
  config.env_options.max_episode_steps = kMaxEpisodeSteps;
  snake_rl::env::SwimmerParams& p = config.env_options.swimmer;
  for (const std::string variant : {"velocity", "goal", "sincos", "privileged"})
  {
    const std::string task = variant == "sincos" || variant == "privileged" ? "forward" : variant;
    p.task = task;
    const bool privileged = variant == "privileged";
    p.privileged_fluid = privileged;
    p.dr_viscosity_min = privileged ? 0.25 : 1.0;
    p.dr_viscosity_max = privileged ? 4.0 : 1.0;
    p.dr_density_min = privileged ? 0.5 : 1.0;
    p.dr_density_max = privileged ? 2.0 : 1.0;
    p.heading_observation = variant == "sincos" ? "sincos" : "raw";
    p.cmd_resample_min = 0.2;
    p.cmd_resample_max = 0.5;
    p.goal_distance_min = 0.6;
    p.goal_distance_max = 0.9;
    p.goal_radius = 0.8;
    RosSwimmerEnv env("swimmer_" + variant);
    EXPECT_EQ(env.description().task, task);
    if (variant == "sincos")
    {
      EXPECT_EQ(env.observationSpace().dim(), 9);
    }
    const snake_rl::env::EnvPtr local = snake_rl::train::makeEnv(config, 0);
    ASSERT_EQ(env.observationSpace().dim(), local->observationSpace().dim()) << variant;
    ASSERT_EQ(env.observationSpace().privileged, privileged ? 2 : 0) << variant;
    ASSERT_EQ(env.observationSpace().low, local->observationSpace().low) << variant;
    const int n = 3 * kMaxEpisodeSteps + 4;
    const Trace remote = run(env, 21, n);
    const Trace inprocess = run(*local, 21, n);
    expectSameTrace(remote, inprocess, variant + ", seed 21");
    // The task's own state travels with the sim's: a saved state continues exactly.
    snake_rl::BinaryWriter w;
    env.saveState(w);
    const Trace after = run(env, std::nullopt, 30, 500);
    snake_rl::BinaryReader r(w.buffer(), "ros env state");
    env.loadState(r);
    expectSameTrace(run(env, std::nullopt, 30, 500), after, variant + ", after load");
  }
}

TEST(RosEnv, ResetAfterTheSimsAutomaticResetNeedsNoRoundTripButASeededOneCallsIt)
{
  RosSwimmerEnv env("swimmer");
  env.reset(3);
  snake_rl::env::StepResult r;
  for (int k = 0; k < kMaxEpisodeSteps; ++k)
    r = env.step(action(k));
  ASSERT_TRUE(r.truncated);
  const double t0 = simInfo().sim_time;
  env.reset();  // the sim has started the next episode already
  EXPECT_EQ(simInfo().sim_time, t0);
  env.reset();  // a second one is a real reset (RNG stream continued): the clock advances one period
  EXPECT_NEAR(simInfo().sim_time, t0 + kPeriod, 1e-9);
  env.step(action(0));
  env.reset(4);  // mid-episode, seeded
  EXPECT_NEAR(simInfo().sim_time, t0 + 3 * kPeriod, 1e-9);
  for (int k = 0; k < kMaxEpisodeSteps; ++k)
    env.step(action(k));
  const double t1 = simInfo().sim_time;
  env.reset(4);  // after an automatic reset, a seeded reset still calls ~reset
  EXPECT_NEAR(simInfo().sim_time, t1 + kPeriod, 1e-9);
}

TEST(RosEnv, AnEnvTakesTheLatchedStateAtConnectionAndResetsForRealUnlessAnEpisodeJustBegan)
{
  {
    RosSwimmerEnv first("swimmer");
    first.reset(8);
    first.step(action(0));
  }
  // Mid-episode: the first reset() must call ~reset.
  RosSwimmerEnv second("swimmer");
  const double t0 = simInfo().sim_time;
  const Eigen::VectorXd obs = second.reset();
  EXPECT_NEAR(simInfo().sim_time, t0 + kPeriod, 1e-9);
  // At the start of an episode: the first reset() takes it as it is, with no round trip.
  RosSwimmerEnv third("swimmer");
  const double t1 = simInfo().sim_time;
  EXPECT_TRUE(same(third.reset(), obs));
  EXPECT_EQ(simInfo().sim_time, t1);
  EXPECT_FALSE(third.step(action(0)).interrupted);
}

TEST(RosEnv, BadActionsThrowBeforeAnythingIsSent)
{
  RosSwimmerEnv env("swimmer");
  env.reset(5);
  env.step(action(0));
  const snake_rl::GetInfo::Response before = simInfo();
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::VectorXd nan_action(2), inf_action(2), huge_action(2);
  nan_action << std::nan(""), 0.0;
  inf_action << 0.0, -inf;
  huge_action << 1e300, 0.0;  // finite, but its control cost overflows: the sim would reject it
  for (const Eigen::VectorXd& bad :
       {Eigen::VectorXd(Eigen::VectorXd::Zero(3)), Eigen::VectorXd(Eigen::VectorXd::Zero(1)), Eigen::VectorXd(),
        nan_action, inf_action, huge_action})
    EXPECT_THROW(env.step(bad), snake_rl::InvalidArgument) << bad.transpose();
  const snake_rl::GetInfo::Response after = simInfo();
  EXPECT_EQ(after.steps, before.steps);
  EXPECT_EQ(after.rejected_commands, before.rejected_commands);
  EXPECT_EQ(after.sim_time, before.sim_time);
  // Nothing is out of step: the env goes on as if the bad actions had never been.
  const snake_rl::env::EnvPtr local = makeLocal();
  local->reset(5);
  local->step(action(0));
  const snake_rl::env::StepResult r = env.step(action(1));
  const snake_rl::env::StepResult l = local->step(action(1));
  EXPECT_FALSE(r.interrupted);
  EXPECT_TRUE(same(r.observation, l.observation));
  EXPECT_EQ(r.reward, l.reward);
  EXPECT_THROW(env.reset(uint64_t{1} << 63), snake_rl::InvalidArgument);
}

TEST(RosEnv, APausedSimIsWaitedForAndAnAbortEndsTheWait)
{
  std::vector<bool> events;
  bool abort = false;
  RosSwimmerEnvOptions options;
  options.on_wait_for_sim = [&](bool waiting) { events.push_back(waiting); };
  options.should_abort = [&] { return abort; };
  RosSwimmerEnv env("swimmer", options);
  const snake_rl::env::EnvPtr local = makeLocal();
  env.reset(6);
  local->reset(6);

  ASSERT_TRUE(setPaused(true));
  std::thread resume(
      []
      {
        std::this_thread::sleep_for(std::chrono::milliseconds(400));
        setPaused(false);
      });
  snake_rl::env::StepResult r;
  try
  {
    r = env.step(action(0));
  }
  catch (const std::exception& e)
  {
    ADD_FAILURE() << "step on the paused sim threw: " << e.what();
  }
  resume.join();
  const snake_rl::env::StepResult l = local->step(action(0));
  EXPECT_FALSE(r.interrupted);
  EXPECT_TRUE(same(r.observation, l.observation));
  EXPECT_EQ(r.reward, l.reward);
  EXPECT_EQ(events, (std::vector<bool>{true, false}));

  ASSERT_TRUE(setPaused(true));
  abort = true;
  EXPECT_THROW(env.step(action(1)), snake_rl::SimUnavailable);
  EXPECT_EQ(events, (std::vector<bool>{true, false, true, false}));
  ASSERT_TRUE(setPaused(false));
  abort = false;
  // The refused command changed nothing: the episode goes on.
  const snake_rl::env::StepResult r2 = env.step(action(1));
  const snake_rl::env::StepResult l2 = local->step(action(1));
  EXPECT_FALSE(r2.interrupted);
  EXPECT_TRUE(same(r2.observation, l2.observation));
}

TEST(RosEnv, SavedStateContinuesBitExactlyAlsoAcrossAnAutomaticReset)
{
  RosSwimmerEnv env("swimmer");
  env.reset(21);
  for (int k = 0; k < 6; ++k)
    env.step(action(k));
  snake_rl::BinaryWriter mid;
  env.saveState(mid);
  const Trace first = run(env, std::nullopt, kMaxEpisodeSteps + 4, 6);  // crosses the episode end
  env.reset(99);                                                        // somewhere else entirely
  env.step(action(3));
  snake_rl::BinaryReader in(mid.buffer(), "mid");
  env.loadState(in);
  EXPECT_TRUE(in.atEnd());
  const Trace second = run(env, std::nullopt, kMaxEpisodeSteps + 4, 6);
  expectSameTrace(second, first, "after loadState");

  // Saved right after the episode end, with the sim's next episode pending: after loading, reset() still needs
  // no round trip and gives what it gave live, which is the in-process env's next episode.
  env.reset(22);
  snake_rl::env::StepResult r;
  for (int k = 0; k < kMaxEpisodeSteps; ++k)
    r = env.step(action(k));
  ASSERT_TRUE(r.truncated);
  snake_rl::BinaryWriter at_end;
  env.saveState(at_end);
  const Eigen::VectorXd live_first = env.reset();
  const Trace live = run(env, std::nullopt, 3);
  env.reset(98);
  env.step(action(0));
  snake_rl::BinaryReader in2(at_end.buffer(), "at_end");
  env.loadState(in2);
  const double t = simInfo().sim_time;
  const Eigen::VectorXd loaded_first = env.reset();
  EXPECT_EQ(simInfo().sim_time, t);
  EXPECT_TRUE(same(loaded_first, live_first));
  expectSameTrace(run(env, std::nullopt, 3), live, "after loading at the episode end");
  const snake_rl::env::EnvPtr local = makeLocal();
  local->reset(22);
  for (int k = 0; k < kMaxEpisodeSteps; ++k)
    local->step(action(k));
  EXPECT_TRUE(same(local->reset(), live_first));
  expectSameTrace(run(*local, std::nullopt, 3), live, "in-process");

  // Corrupt and foreign states are refused, and the env is untouched by them.
  const std::string truncated = mid.buffer().substr(0, mid.buffer().size() - 10);
  snake_rl::BinaryReader bad(truncated, "truncated");
  EXPECT_THROW(env.loadState(bad), snake_rl::SerializationError);
  snake_rl::BinaryWriter foreign;
  local->saveState(foreign);
  snake_rl::BinaryReader bad2(foreign.buffer(), "foreign");
  EXPECT_THROW(env.loadState(bad2), snake_rl::SerializationError);
  EXPECT_FALSE(env.step(action(0)).interrupted);
}

TEST(RosEnv, TheSimsLoadStateRefusesForeignBytesAndChangesNothingThen)
{
  RosSwimmerEnv env("swimmer");
  env.reset(23);
  env.step(action(0));
  snake_rl::SaveState save;
  ASSERT_TRUE(ros::service::call("/swimmer/swimmer_sim/save_state", save));
  ASSERT_TRUE(save.response.success);
  const std::vector<uint8_t> good = save.response.state;
  const snake_rl::GetInfo::Response before = simInfo();
  std::vector<uint8_t> longer = good;
  longer.push_back(0);
  for (const std::vector<uint8_t>& bad : {std::vector<uint8_t>(good.begin(), good.end() - 1), longer,
                                          std::vector<uint8_t>{1, 2, 3}, std::vector<uint8_t>()})
  {
    snake_rl::LoadState load;
    load.request.state = bad;
    ASSERT_TRUE(ros::service::call("/swimmer/swimmer_sim/load_state", load));
    EXPECT_FALSE(load.response.success) << bad.size() << " bytes";
  }
  const snake_rl::GetInfo::Response after = simInfo();
  EXPECT_EQ(after.sim_time, before.sim_time);
  EXPECT_EQ(after.episode, before.episode);
  // The env's state is untouched too: it steps on as the in-process env does.
  const snake_rl::env::EnvPtr local = makeLocal();
  local->reset(23);
  local->step(action(0));
  const snake_rl::env::StepResult r = env.step(action(1));
  EXPECT_FALSE(r.interrupted);
  EXPECT_TRUE(same(r.observation, local->step(action(1)).observation));

  snake_rl::LoadState load;
  load.request.state = good;
  ASSERT_TRUE(ros::service::call("/swimmer/swimmer_sim/load_state", load));
  EXPECT_TRUE(load.response.success) << load.response.message;
  EXPECT_EQ(load.response.episode, after.episode + 1);
  EXPECT_EQ(load.response.episode_step, 1u);
  EXPECT_NEAR(load.response.stamp.toSec(), after.sim_time + 2 * kPeriod, 1e-9);
}

TEST(RosEnv, TwoEnvsSteppingOnTwoThreadsGiveWhatTheyGiveInTurn)
{
  RosSwimmerEnv a("swimmer_0");
  RosSwimmerEnv b("swimmer_1");
  const int n = 2 * kMaxEpisodeSteps + 10;
  const Trace a1 = run(a, 3, n);
  const Trace b1 = run(b, 4, n);
  Trace a2, b2;
  std::string error_a, error_b;
  auto guarded = [](RosSwimmerEnv& env, uint64_t seed, int steps, Trace* out, std::string* error)
  {
    try
    {
      *out = run(env, seed, steps);
    }
    catch (const std::exception& e)
    {
      *error = e.what();
    }
  };
  std::thread ta(guarded, std::ref(a), 3, n, &a2, &error_a);
  std::thread tb(guarded, std::ref(b), 4, n, &b2, &error_b);
  ta.join();
  tb.join();
  EXPECT_EQ(error_a, "");
  EXPECT_EQ(error_b, "");
  expectSameTrace(a2, a1, "swimmer_0");
  expectSameTrace(b2, b1, "swimmer_1");
  EXPECT_FALSE(same(a1.observations[0], b1.observations[0]));
  // And both are the in-process env's episodes.
  const snake_rl::env::EnvPtr local = makeLocal();
  expectSameTrace(a1, run(*local, 3, n), "swimmer_0 vs in-process");
}

TEST(RosEnv, AMissingSimIsGivenUpOnAfterTheConnectTimeoutOrAtAnAbort)
{
  std::vector<bool> events;
  RosSwimmerEnvOptions options;
  options.connect_timeout = 1.0;
  options.on_wait_for_sim = [&](bool waiting) { events.push_back(waiting); };
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(RosSwimmerEnv("no_such_sim", options), snake_rl::SimUnavailable);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited, 1.0);
  EXPECT_LT(waited, 5.0);
  EXPECT_EQ(events, (std::vector<bool>{true, false}));

  options.connect_timeout = 30.0;
  options.should_abort = [] { return true; };
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_THROW(RosSwimmerEnv("no_such_sim", options), snake_rl::SimUnavailable);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 2.0);

  options.step_timeout = 0.0;
  EXPECT_THROW(RosSwimmerEnv("swimmer", options), snake_rl::InvalidArgument);
}

TEST(RosEnv, StepRate)
{
  const int n = 2000;
  RosSwimmerEnv env("swimmer");
  run(env, 1, 50);  // warm up
  auto t0 = std::chrono::steady_clock::now();
  run(env, 1, n);
  const double one = n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  RosSwimmerEnv a("swimmer_0");
  RosSwimmerEnv b("swimmer_1");
  run(a, 1, 50);
  run(b, 1, 50);
  t0 = std::chrono::steady_clock::now();
  std::thread ta([&] { run(a, 1, n); });
  std::thread tb([&] { run(b, 1, n); });
  ta.join();
  tb.join();
  const double two = 2 * n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "RosSwimmerEnv steps/s: one env " << one << ", two envs on two threads " << two << " (total)\n";
  RecordProperty("steps_per_second_one_env", std::to_string(one));
  RecordProperty("steps_per_second_two_envs", std::to_string(two));
  // Far below what even a loaded machine gives; catches a sleep or a service call per step.
  EXPECT_GT(one, 100.0);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "ros_env_test");
  ros::NodeHandle nh;  // keeps the node up between the envs
  for (const char* ns : {"swimmer", "swimmer_0", "swimmer_1"})
    if (!ros::service::waitForService(std::string("/") + ns + "/swimmer_sim/get_info", ros::Duration(30.0)))
    {
      ADD_FAILURE() << "swimmer_sim in " << ns << " did not come up";
      return 1;
    }
  return RUN_ALL_TESTS();
}
