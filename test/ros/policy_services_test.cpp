// snake_policy through ROS: the services' state machine (refusals included), a short run reaching done,
// save_checkpoint by name + load_checkpoint + evaluate giving the same mean, names that would escape refused,
// and the ~status / ~episode topics.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.h"
#include "snake_rl/EpisodeStats.h"
#include "snake_rl/Evaluate.h"
#include "snake_rl/GetStatus.h"
#include "snake_rl/LoadCheckpoint.h"
#include "snake_rl/SaveCheckpoint.h"
#include "snake_rl/StartTraining.h"
#include "snake_rl/TrainingStatus.h"

namespace
{
const char* const kSmallPpo =
    "trainer: {eval_every: 0, eval_episodes: 2}\n"
    "env_options: {max_episode_steps: 100}\n"
    "agent: {n_steps: 128, minibatch_size: 64, n_epochs: 2, actor_hidden_sizes: [16, 16], "
    "critic_hidden_sizes: [16, 16]}\n";

class PolicyServicesTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    for (const char* name :
         {"start", "pause", "resume", "stop", "save_checkpoint", "load_checkpoint", "evaluate", "get_status"})
      ASSERT_TRUE(ros::service::waitForService(std::string("/snake_policy/") + name, ros::Duration(30.0))) << name;
  }

  bool trigger(const std::string& name, std::string* message = nullptr)
  {
    std_srvs::Trigger srv;
    EXPECT_TRUE(ros::service::call("/snake_policy/" + name, srv)) << name;
    if (message)
      *message = srv.response.message;
    return srv.response.success;
  }

  snake_rl::TrainingStatus status()
  {
    snake_rl::GetStatus srv;
    EXPECT_TRUE(ros::service::call("/snake_policy/get_status", srv));
    return srv.response.status;
  }

  snake_rl::Evaluate::Response evaluate(uint32_t episodes)
  {
    snake_rl::Evaluate srv;
    srv.request.episodes = episodes;
    srv.request.deterministic = true;
    EXPECT_TRUE(ros::service::call("/snake_policy/evaluate", srv));
    EXPECT_TRUE(srv.response.success) << srv.response.message;
    return srv.response;
  }

  bool waitForState(const std::string& state, double timeout)
  {
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
    while (ros::WallTime::now() < end)
    {
      if (status().state == state)
        return true;
      ros::WallDuration(0.05).sleep();
    }
    return false;
  }
};

TEST_F(PolicyServicesTest, LifecycleThroughServices)
{
  ros::NodeHandle nh;
  std::atomic<int> episodes{0};
  std::atomic<int> statuses{0};
  ros::Subscriber episode_sub = nh.subscribe<snake_rl::EpisodeStats>("/snake_policy/episode", 100,
                                                                     [&](const snake_rl::EpisodeStats::ConstPtr& m)
                                                                     {
                                                                       EXPECT_EQ(m->length, 100u);
                                                                       ++episodes;
                                                                     });
  ros::Subscriber status_sub = nh.subscribe<snake_rl::TrainingStatus>(
      "/snake_policy/status", 10, [&](const snake_rl::TrainingStatus::ConstPtr&) { ++statuses; });
  // Messages published before the connection is up are lost: wait for it before any episode can end.
  for (int i = 0; i < 200 && (episode_sub.getNumPublishers() == 0 || status_sub.getNumPublishers() == 0); ++i)
    ros::WallDuration(0.05).sleep();
  ASSERT_GT(episode_sub.getNumPublishers(), 0u) << "no connection to /snake_policy/episode";

  // idle: everything but start is refused with the reason
  std::string message;
  EXPECT_EQ(status().state, "idle");
  EXPECT_FALSE(trigger("pause", &message));
  EXPECT_NE(message.find("while idle"), std::string::npos) << message;
  EXPECT_FALSE(trigger("resume"));
  EXPECT_FALSE(trigger("stop"));
  {
    snake_rl::Evaluate srv;
    srv.request.episodes = 1;
    ASSERT_TRUE(ros::service::call("/snake_policy/evaluate", srv));
    EXPECT_FALSE(srv.response.success);
  }
  EXPECT_EQ(status().state, "idle");

  // a bad config is refused and leaves idle
  snake_rl::StartTraining start;
  start.request.algorithm = "ppo";
  start.request.config = "agent: {no_such_key: 1}";
  start.request.total_steps = 5000;  // seconds of training: still running when the next calls come
  start.request.seed = 2;
  ASSERT_TRUE(ros::service::call("/snake_policy/start", start));
  EXPECT_FALSE(start.response.success);
  EXPECT_NE(start.response.message.find("no_such_key"), std::string::npos) << start.response.message;
  EXPECT_EQ(status().state, "idle");

  start.request.config = kSmallPpo;
  ASSERT_TRUE(ros::service::call("/snake_policy/start", start));
  ASSERT_TRUE(start.response.success) << start.response.message;
  EXPECT_EQ(start.response.run_id.rfind("ppo_", 0), 0u) << start.response.run_id;
  EXPECT_EQ(start.response.run_dir, "/tmp/snake_rl_policy_services_test/" + start.response.run_id);
  const std::string run_dir = start.response.run_dir;
  ASSERT_TRUE(ros::service::call("/snake_policy/start", start));
  EXPECT_FALSE(start.response.success);  // already training
  EXPECT_NE(start.response.message.find("while training"), std::string::npos) << start.response.message;

  // pause (the timer may have trained a little), checkpoint by name, evaluate
  ASSERT_TRUE(trigger("pause"));
  EXPECT_FALSE(trigger("pause"));
  EXPECT_EQ(status().state, "paused");
  const uint64_t paused_step = status().step;
  ros::WallDuration(0.3).sleep();
  EXPECT_EQ(status().step, paused_step);  // paused means paused

  for (const std::string bad : {"../evil", "a/b", ".."})
  {
    snake_rl::SaveCheckpoint save;
    save.request.name = bad;
    ASSERT_TRUE(ros::service::call("/snake_policy/save_checkpoint", save));
    EXPECT_FALSE(save.response.success) << bad;
    EXPECT_TRUE(save.response.path.empty());
  }
  snake_rl::SaveCheckpoint save;
  save.request.name = "best";
  ASSERT_TRUE(ros::service::call("/snake_policy/save_checkpoint", save));
  ASSERT_TRUE(save.response.success) << save.response.message;
  EXPECT_EQ(save.response.path, run_dir + "/checkpoints/best.ckpt");
  const snake_rl::Evaluate::Response before = evaluate(2);
  EXPECT_EQ(before.returns.size(), 2u);
  EXPECT_EQ(status().state, "paused");

  // train to done
  ASSERT_TRUE(trigger("resume"));
  EXPECT_FALSE(trigger("resume"));
  ASSERT_TRUE(waitForState("done", 120.0));
  const snake_rl::TrainingStatus done = status();
  EXPECT_EQ(done.step, 5000u);
  EXPECT_EQ(done.episode, 50u);
  EXPECT_FALSE(done.loss_names.empty());
  EXPECT_FALSE(trigger("pause"));

  // back to the checkpoint: the same evaluation as when it was saved
  snake_rl::LoadCheckpoint load;
  load.request.path = "/nonexistent/best.ckpt";
  ASSERT_TRUE(ros::service::call("/snake_policy/load_checkpoint", load));
  EXPECT_FALSE(load.response.success);
  load.request.path = save.response.path;
  ASSERT_TRUE(ros::service::call("/snake_policy/load_checkpoint", load));
  ASSERT_TRUE(load.response.success) << load.response.message;
  EXPECT_EQ(status().step, paused_step);
  const snake_rl::Evaluate::Response after = evaluate(2);
  EXPECT_DOUBLE_EQ(after.mean_return, before.mean_return);
  EXPECT_EQ(after.returns, before.returns);

  ros::WallDuration(1.2).sleep();  // one more ~status period
  EXPECT_EQ(episodes.load(), 50);  // every training episode, before and after the pause
  EXPECT_GT(statuses.load(), 0);

  ASSERT_TRUE(trigger("stop"));
  EXPECT_TRUE(waitForState("idle", 10.0)) << status().state;  // the reply may come before the save ends
  EXPECT_FALSE(trigger("stop"));
  std::error_code ec;
  std::filesystem::remove_all(run_dir, ec);
}

TEST_F(PolicyServicesTest, GetStatusPauseAndStopAnswerWhileAnEvaluationRunsAndStopAbortsIt)
{
  snake_rl::StartTraining start;
  start.request.algorithm = "ppo";
  start.request.config = kSmallPpo;
  start.request.total_steps = 1000000;
  start.request.seed = 4;
  ASSERT_TRUE(ros::service::call("/snake_policy/start", start));
  ASSERT_TRUE(start.response.success) << start.response.message;
  const std::string run_dir = start.response.run_dir;
  ASSERT_TRUE(waitForState("training", 10.0));

  // 10000 episodes of 100 steps: minutes, unless the stop below aborts them.
  snake_rl::Evaluate eval;
  eval.request.episodes = 10000;
  eval.request.deterministic = true;
  std::atomic<bool> eval_called{false};
  std::thread evaluator([&] { eval_called = ros::service::call("/snake_policy/evaluate", eval); });
  ASSERT_TRUE(waitForState("evaluating", 10.0));

  // Each answer timed from the call to the reply (a new connection each time, as rosservice makes).
  std::vector<double> status_ms;
  for (int k = 0; k < 10; ++k)
  {
    const ros::WallTime t0 = ros::WallTime::now();
    const snake_rl::TrainingStatus s = status();
    status_ms.push_back((ros::WallTime::now() - t0).toSec() * 1e3);
    EXPECT_EQ(s.state, "evaluating");
    EXPECT_EQ(s.run_id, start.response.run_id);
  }
  std::sort(status_ms.begin(), status_ms.end());
  std::cout << "get_status during an evaluation: median " << status_ms[5] << " ms, max " << status_ms.back() << " ms\n";
  EXPECT_LT(status_ms[5], 100.0);

  // pause: the evaluation is not cut short by it, so the run pauses once the evaluation ends
  std::string message;
  ros::WallTime t0 = ros::WallTime::now();
  EXPECT_TRUE(trigger("pause", &message));
  const double pause_ms = (ros::WallTime::now() - t0).toSec() * 1e3;
  EXPECT_NE(message.find("an evaluation in progress ends first"), std::string::npos) << message;
  EXPECT_EQ(status().state, "pausing");

  // stop: aborts the evaluation, then saves the run and goes idle
  t0 = ros::WallTime::now();
  EXPECT_TRUE(trigger("stop", &message));
  const double stop_ms = (ros::WallTime::now() - t0).toSec() * 1e3;
  std::cout << "pause answered in " << pause_ms << " ms, stop (with its checkpoint) in " << stop_ms << " ms\n";
  EXPECT_LT(pause_ms, 1000.0);  // loose bounds for a loaded machine; the medians are a few ms
  EXPECT_LT(stop_ms, 1000.0);
  // The reply is the stop's result if its save ends within 50 ms (a few ms here), else that it is being saved.
  EXPECT_TRUE(message.find("stopped.ckpt") != std::string::npos || message.find("being saved") != std::string::npos)
      << message;
  evaluator.join();
  EXPECT_TRUE(eval_called.load());
  EXPECT_FALSE(eval.response.success);
  EXPECT_NE(eval.response.message.find("evaluation aborted"), std::string::npos) << eval.response.message;
  EXPECT_TRUE(waitForState("idle", 10.0)) << status().state;
  EXPECT_TRUE(std::filesystem::is_regular_file(run_dir + "/checkpoints/stopped.ckpt"));
  std::error_code ec;
  std::filesystem::remove_all(run_dir, ec);
}

TEST(PolicyNodeSignals, SigintDuringAnEvaluationEndsItSavesTheRunAndExitsCleanly)
{
  // A second node of our own (the launch file's stays up for the other tests), training at once.
  const std::string root = "/tmp/snake_rl_policy_signal_test_" + std::to_string(::getpid());
  std::filesystem::remove_all(root);
  snake_rl::test::ChildProcess node;
  ASSERT_TRUE(node.start({SNAKE_POLICY_BIN, "__name:=snake_policy_signal", "_algorithm:=ppo", "_env:=inprocess",
                          "_run_dir:=" + root, "_autostart:=true", "_total_steps:=1000000",
                          std::string("_config_overrides:=") + kSmallPpo}));
  const std::string ns = "/snake_policy_signal/";
  ASSERT_TRUE(ros::service::waitForService(ns + "evaluate", ros::Duration(30.0)));
  const auto state = [&]
  {
    snake_rl::GetStatus srv;
    return ros::service::call(ns + "get_status", srv) ? srv.response.status.state : std::string("(no answer)");
  };
  ASSERT_TRUE(snake_rl::test::waitFor([&] { return state() == "training"; }, 10.0)) << state();
  std::thread evaluator(
      [&]
      {
        snake_rl::Evaluate eval;
        eval.request.episodes = 10000;              // minutes
        ros::service::call(ns + "evaluate", eval);  // the node goes: the answer is an abort or none
      });
  // No ASSERT from here to the join: the thread must be joined whatever happens.
  EXPECT_TRUE(snake_rl::test::waitFor([&] { return state() == "evaluating"; }, 10.0)) << state();
  int status = 0;
  const ros::WallTime t0 = ros::WallTime::now();
  const bool exited = node.signalAndWait(SIGINT, 20.0, &status);
  evaluator.join();
  ASSERT_TRUE(exited) << "SIGINT did not end snake_policy within 20 s of an evaluation";
  std::cout << "SIGINT during a 10000-episode evaluation: snake_policy exited after "
            << (ros::WallTime::now() - t0).toSec() << " s\n";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "wait status " << status;
  // Its one run: interrupted.ckpt and result.yaml saying so.
  std::vector<std::filesystem::path> runs;
  for (const auto& e : std::filesystem::directory_iterator(root))
    runs.push_back(e.path());
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_TRUE(std::filesystem::is_regular_file(runs[0] / "checkpoints" / "interrupted.ckpt"));
  const std::string result = snake_rl::test::tail(runs[0] / "result.yaml");
  EXPECT_NE(result.find("state: interrupted"), std::string::npos) << result;
  EXPECT_NE(result.find("signal: SIGINT"), std::string::npos) << result;
  std::filesystem::remove_all(root);
}

/// Runs `node` once per case (its args, under its own node name, so its private params stay its own) and expects
/// exit code 1 with output that contains the case's text.
void expectExitOneNaming(const std::string& node, const std::string& name_prefix,
                         const std::vector<std::pair<std::string, std::string>>& cases)
{
  for (size_t i = 0; i < cases.size(); ++i)
  {
    const std::string cmd =
        "timeout 20 " + node + " __name:=" + name_prefix + std::to_string(i) + " " + cases[i].first + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string output;
    char buffer[512];
    while (fgets(buffer, sizeof(buffer), pipe))
      output += buffer;
    const int status = pclose(pipe);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1)
        << cases[i].first << ": status " << status << ": " << output;
    EXPECT_NE(output.find(cases[i].second), std::string::npos) << cases[i].first << ": " << output;
  }
}

TEST(PolicyNodeParams, BadParamsMakeTheNodeExitNonZeroNamingTheParam)
{
  // (args, what the fatal message must name); each run has its own node name, so its private params stay its own.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"_mode:=fly", "~mode"},
      {"_env:=gazebo", "~env"},
      {"_slice:=-1", "~slice"},
      {"_slice:=fast", "~slice"},
      {"_seed:=-2", "~seed"},
      {"_total_steps:=-5", "~total_steps"},
      {"_num_envs:=1000", "~num_envs"},
      {"_progress_every:=-1", "~progress_every"},
      {"_mode:=deploy", "snake_deploy"},  // deploying is the other node's job, and the message says so
      {"_autostart:=true _algorithm:=nonsense", "nonsense"},
  };
  expectExitOneNaming(std::string(SNAKE_POLICY_BIN) + " _run_dir:=/tmp/snake_rl_bad_policy_params", "bad_policy_",
                      cases);
  std::filesystem::remove_all("/tmp/snake_rl_bad_policy_params");
}

TEST(DeployNodeParams, BadParamsAndAMissingRobotMakeTheNodeExitNonZeroSayingWhy)
{
  // /etc/hostname stands for a checkpoint file: every case fails before the file is read.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "~checkpoint"},
      {"_checkpoint:=/nonexistent.ckpt", "~checkpoint"},
      {"_checkpoint:=/etc/hostname _cmd_timeout:=0", "~cmd_timeout"},
      {"_checkpoint:=/etc/hostname _cmd_timeout:=soon", "~cmd_timeout"},
      {"_checkpoint:=/etc/hostname _sim_connect_timeout:=-1", "~sim_connect_timeout"},
      // no robot in that namespace: the wait for its get_info ends at its deadline
      {"_checkpoint:=/etc/hostname _sim_ns:=nowhere _sim_connect_timeout:=1", "did not come up within"},
  };
  expectExitOneNaming(SNAKE_DEPLOY_BIN, "bad_deploy_", cases);
}

}  // namespace

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "policy_services_test");
  ros::AsyncSpinner spinner(1);  // the topic callbacks run while the test blocks in service calls
  spinner.start();
  return RUN_ALL_TESTS();
}
