// rostest (ros_training.test): PPO trained by snake_policy through two swimmer_sim nodes (~env ros,
// ~num_envs 2). The run must (1) improve the return, (2) give exactly the episodes of the same run with
// in-process envs (the sims run the same core code, and the doubles travel unrounded), and (3) survive a sim
// killed mid-training: the learner goes to waiting_for_sim, roslaunch respawns the sim, the broken episode is
// dropped and the run finishes with only whole episodes logged; and (4) survive a sim frozen (SIGSTOP) for 30 s:
// the node answers get_status and a pause at once meanwhile, and the run, resumed, finishes; and a stop while a
// sim is frozen is answered at once, its save waits for that sim's deadline, and the saved run resumes.
// ros_training_hosts.test runs (1) with the sims on other loopback addresses, as if on other machines.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <algorithm>
#include <csignal>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "node_pid.h"
#include "snake_rl/GetStatus.h"
#include "snake_rl/StartTraining.h"
#include "snake_rl/train/session.h"

namespace fs = std::filesystem;

namespace
{
// Small and quick, with 250-step episodes as the sims in ros_training.test run them.
const char* const kConfig =
    "trainer: {eval_every: 0, eval_episodes: 4}\n"
    "env_options: {max_episode_steps: 250}\n"
    "agent: {n_steps: 1000, minibatch_size: 100, n_epochs: 5, actor_hidden_sizes: [32, 32], "
    "critic_hidden_sizes: [32, 32]}\n";

struct Row
{
  std::string text;  // without wall_s
  uint64_t length = 0;
  double episode_return = 0.0;
};

std::vector<Row> episodes(const std::string& csv)
{
  std::ifstream in(csv);
  std::vector<Row> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line))
  {
    Row r;
    r.text = line.substr(0, line.rfind(','));
    std::stringstream ss(line);
    std::string field;
    std::getline(ss, field, ',');  // episode
    std::getline(ss, field, ',');  // step
    std::getline(ss, field, ',');
    r.episode_return = std::stod(field);
    std::getline(ss, field, ',');
    r.length = std::stoull(field);
    rows.push_back(r);
  }
  return rows;
}

/// The final evaluation's mean: the last row of evaluations.csv.
double finalEvaluation(const std::string& csv)
{
  std::ifstream in(csv);
  std::string line, last;
  while (std::getline(in, line))
    last = line;
  std::stringstream ss(last);
  std::string step, mean;
  std::getline(ss, step, ',');
  std::getline(ss, mean, ',');
  return std::stod(mean);
}

snake_rl::TrainingStatus status()
{
  snake_rl::GetStatus srv;
  EXPECT_TRUE(ros::service::call("/snake_policy/get_status", srv));
  return srv.response.status;
}

std::string start(uint64_t steps, int64_t seed)
{
  snake_rl::StartTraining srv;
  srv.request.algorithm = "ppo";
  srv.request.config = kConfig;
  srv.request.total_steps = steps;
  srv.request.seed = seed;
  EXPECT_TRUE(ros::service::call("/snake_policy/start", srv));
  EXPECT_TRUE(srv.response.success) << srv.response.message;
  return srv.response.run_dir;
}

/// Polls get_status until `done`; records every state seen, and how long each reply took while the learner
/// waited for a lost sim (s).
bool waitUntilDone(double timeout, std::vector<std::string>* seen = nullptr,
                   std::vector<double>* waiting_replies = nullptr)
{
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(timeout);
  while (ros::WallTime::now() < end)
  {
    const ros::WallTime asked = ros::WallTime::now();
    const std::string s = status().state;
    if (waiting_replies && s == "waiting_for_sim")
      waiting_replies->push_back((ros::WallTime::now() - asked).toSec());
    if (seen && (seen->empty() || seen->back() != s))
      seen->push_back(s);
    if (s == "done")
      return true;
    if (s == "error")
      return false;
    ros::WallDuration(0.05).sleep();
  }
  return false;
}

class RosTrainingTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    for (const char* s : {"/snake_policy/start", "/snake_policy/get_status", "/swimmer_0/swimmer_sim/get_info",
                          "/swimmer_1/swimmer_sim/get_info"})
      ASSERT_TRUE(ros::service::waitForService(s, ros::Duration(60.0))) << s;
  }
};
}  // namespace

TEST_F(RosTrainingTest, TrainsThroughTwoSimsExactlyAsInProcessAndImproves)
{
  const uint64_t steps = 30000;
  const std::string run_dir = start(steps, 3);
  ASSERT_TRUE(waitUntilDone(200.0)) << "state " << status().state;
  const auto ros_rows = episodes(run_dir + "/episodes.csv");
  ASSERT_EQ(ros_rows.size(), steps / 250);

  // The same run with in-process envs.
  const std::string out =
      (fs::temp_directory_path() / ("snake_rl_ros_training_inproc_" + std::to_string(getpid()))).string();
  fs::remove_all(out);
  {
    snake_rl::train::SessionOptions o;
    o.algorithm = "ppo";
    o.env = "swimmer";
    o.config_text = kConfig;
    o.overrides = {"trainer.num_envs=2"};
    o.total_steps = steps;
    o.seed = 3;
    o.out = out;
    snake_rl::train::Session s(o);
    s.trainer().run();
    s.finish();
  }
  const auto local_rows = episodes(out + "/episodes.csv");
  ASSERT_EQ(local_rows.size(), ros_rows.size());
  for (size_t k = 0; k < ros_rows.size(); ++k)
    ASSERT_EQ(ros_rows[k].text, local_rows[k].text) << "episode " << k + 1;
  EXPECT_EQ(finalEvaluation(run_dir + "/evaluations.csv"), finalEvaluation(out + "/evaluations.csv"));

  // Learning: the first episodes swim nowhere (~0 to 5 in 250 steps); the trained policy clearly forward.
  double first = 0.0;
  for (size_t k = 0; k < 8; ++k)
    first += ros_rows[k].episode_return / 8.0;
  const double final_eval = finalEvaluation(run_dir + "/evaluations.csv");
  EXPECT_GT(final_eval, first + 10.0) << "first episodes " << first << ", final evaluation " << final_eval;
  fs::remove_all(out);
}

TEST_F(RosTrainingTest, ASimKilledMidTrainingIsRespawnedAndTheRunFinishes)
{
  const uint64_t steps = 30000;
  const std::string run_dir = start(steps, 4);
  // Kill swimmer_1's sim (SIGKILL: a crash) a third into the run, mid-episode.
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(120.0);
  while (status().step < 10100 && ros::WallTime::now() < end)
    ros::WallDuration(0.01).sleep();
  ASSERT_LT(status().step, steps) << "the run ended before the sim could be killed";
  const int pid = snake_rl_test::nodePid("/swimmer_1/swimmer_sim");
  ASSERT_GT(pid, 0);
  ASSERT_EQ(kill(pid, SIGKILL), 0);

  std::vector<std::string> seen;
  std::vector<double> replies;
  ASSERT_TRUE(waitUntilDone(200.0, &seen, &replies)) << "state " << status().state;
  EXPECT_NE(std::find(seen.begin(), seen.end(), "waiting_for_sim"), seen.end())
      << "the learner never reported waiting_for_sim";
  // get_status is served by the control threads while the worker waits for the sim: it answers at once.
  ASSERT_FALSE(replies.empty());
  std::sort(replies.begin(), replies.end());
  std::cout << "get_status while waiting for the sim: " << replies.size() << " replies, median "
            << replies[replies.size() / 2] * 1e3 << " ms, max " << replies.back() * 1e3 << " ms\n";
  EXPECT_LT(replies[replies.size() / 2], 0.1);
  EXPECT_LT(replies.back(), 1.0);
  const int respawned = snake_rl_test::nodePid("/swimmer_1/swimmer_sim");
  EXPECT_GT(respawned, 0);
  EXPECT_NE(respawned, pid);

  const snake_rl::TrainingStatus s = status();
  EXPECT_GE(s.step, steps);
  const auto rows = episodes(run_dir + "/episodes.csv");
  for (const auto& r : rows)
    EXPECT_EQ(r.length, 250u) << "a broken episode was logged: " << r.text;
  // The broken episode is missing: fewer whole episodes than steps / 250.
  EXPECT_LT(rows.size(), steps / 250);
  EXPECT_GE(rows.size(), steps / 250 - 2);
}

/// SIGSTOPs a process now and SIGCONTs it when thaw() is called or the guard goes (a failed assertion included).
class Freeze
{
public:
  explicit Freeze(int pid) : pid_(pid), frozen_(kill(pid, SIGSTOP) == 0) {}
  ~Freeze() { thaw(); }
  Freeze(const Freeze&) = delete;
  Freeze& operator=(const Freeze&) = delete;
  bool frozen() const { return frozen_; }
  void thaw()
  {
    if (frozen_)
      kill(pid_, SIGCONT);
    frozen_ = false;
  }

private:
  int pid_;
  bool frozen_;
};

bool callTrigger(const std::string& service, std::string* message, double* seconds)
{
  std_srvs::Trigger srv;
  const ros::WallTime asked = ros::WallTime::now();
  const bool called = ros::service::call(service, srv);
  *seconds = (ros::WallTime::now() - asked).toSec();
  *message = srv.response.message;
  return called && srv.response.success;
}

TEST_F(RosTrainingTest, ASimFrozenFor30SecondsLeavesTheNodeAnsweringAndTheRunThenContinues)
{
  const uint64_t steps = 30000;
  const std::string run_dir = start(steps, 5);
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(120.0);
  while (status().step < 10100 && ros::WallTime::now() < end)
    ros::WallDuration(0.01).sleep();
  ASSERT_LT(status().step, steps) << "the run ended before the sim could be frozen";
  const int pid = snake_rl_test::nodePid("/swimmer_1/swimmer_sim");
  ASSERT_GT(pid, 0);

  // Frozen, not dead: its connections stay open, so only the step's deadline (~sim_step_timeout, 5 s) can tell.
  Freeze freeze(pid);
  ASSERT_TRUE(freeze.frozen());
  const ros::WallTime frozen_at = ros::WallTime::now();
  auto frozen_for = [&] { return (ros::WallTime::now() - frozen_at).toSec(); };
  std::vector<std::string> seen;
  std::vector<double> replies;
  while (frozen_for() < 10.0)
  {
    const ros::WallTime asked = ros::WallTime::now();
    const std::string s = status().state;
    replies.push_back((ros::WallTime::now() - asked).toSec());
    if (seen.empty() || seen.back() != s)
      seen.push_back(s);
    ros::WallDuration(0.05).sleep();
  }
  EXPECT_NE(std::find(seen.begin(), seen.end(), "waiting_for_sim"), seen.end())
      << "the learner never reported waiting_for_sim in 10 s of a frozen sim";
  std::sort(replies.begin(), replies.end());
  std::cout << "get_status during the freeze: " << replies.size() << " replies, median "
            << replies[replies.size() / 2] * 1e3 << " ms, max " << replies.back() * 1e3 << " ms\n";
  EXPECT_LT(replies[replies.size() / 2], 0.1);
  EXPECT_LT(replies.back(), 1.0);

  // A pause while the sim is still frozen is answered at once ("pausing" while the worker's slice ends, at its
  // next look at the request) and carried out.
  std::string message;
  double seconds = 0.0;
  EXPECT_TRUE(callTrigger("/snake_policy/pause", &message, &seconds)) << message;
  EXPECT_LT(seconds, 0.1) << message;
  const ros::WallTime asked = ros::WallTime::now();
  while (status().state != "paused" && (ros::WallTime::now() - asked).toSec() < 5.0)
    ros::WallDuration(0.01).sleep();
  std::cout << "pause during the freeze: answered in " << seconds * 1e3 << " ms (" << message << "), paused after "
            << (ros::WallTime::now() - asked).toSec() * 1e3 << " ms more\n";
  ASSERT_EQ(status().state, "paused");
  const uint64_t paused_at = status().step;

  // The rest of the 30 s; the paused run stays where it is, and the node keeps answering.
  while (frozen_for() < 30.0)
  {
    EXPECT_EQ(status().state, "paused");
    ros::WallDuration(0.2).sleep();
  }
  EXPECT_EQ(status().step, paused_at);
  freeze.thaw();

  // Thawed: the same process (no respawn), and the run resumes and finishes with whole episodes only.
  EXPECT_EQ(snake_rl_test::nodePid("/swimmer_1/swimmer_sim"), pid);
  EXPECT_TRUE(callTrigger("/snake_policy/resume", &message, &seconds)) << message;
  ASSERT_TRUE(waitUntilDone(200.0)) << "state " << status().state;
  EXPECT_GE(status().step, steps);
  const auto rows = episodes(run_dir + "/episodes.csv");
  for (const auto& r : rows)
    EXPECT_EQ(r.length, 250u) << "a broken episode was logged: " << r.text;
  EXPECT_LT(rows.size(), steps / 250);
  EXPECT_GE(rows.size(), steps / 250 - 2);
}

TEST_F(RosTrainingTest, AStopWhileASimIsFrozenIsAnsweredAtOnceAndTheRunIsSavedAndResumes)
{
  const std::string run_dir = start(12000, 6);
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(60.0);
  while (status().step < 3000 && ros::WallTime::now() < end)
    ros::WallDuration(0.01).sleep();
  std::string message;
  double seconds = 0.0;
  ASSERT_TRUE(callTrigger("/snake_policy/pause", &message, &seconds)) << message;
  ros::WallTime asked = ros::WallTime::now();
  while (status().state != "paused" && (ros::WallTime::now() - asked).toSec() < 5.0)
    ros::WallDuration(0.01).sleep();
  ASSERT_EQ(status().state, "paused");
  const int pid = snake_rl_test::nodePid("/swimmer_1/swimmer_sim");
  ASSERT_GT(pid, 0);

  // Paused, the learner has not stepped the frozen sim, so only the stop's save (~save_state, with a step's
  // deadline) meets it: the stop answers at once and the save goes on in the worker.
  Freeze freeze(pid);
  ASSERT_TRUE(freeze.frozen());
  EXPECT_TRUE(callTrigger("/snake_policy/stop", &message, &seconds)) << message;
  EXPECT_LT(seconds, 0.1) << message;
  EXPECT_NE(message.find("being saved"), std::string::npos) << message;
  std::vector<double> replies;
  std::vector<std::string> seen;
  asked = ros::WallTime::now();
  while ((ros::WallTime::now() - asked).toSec() < 15.0)
  {
    const ros::WallTime t0 = ros::WallTime::now();
    const std::string s = status().state;
    replies.push_back((ros::WallTime::now() - t0).toSec());
    if (seen.empty() || seen.back() != s)
      seen.push_back(s);
    if (s == "idle")
      break;
    ros::WallDuration(0.02).sleep();
  }
  const double save_s = (ros::WallTime::now() - asked).toSec();
  std::sort(replies.begin(), replies.end());
  std::cout << "stop during a freeze: answered in " << seconds * 1e3 << " ms (" << message << "); idle after " << save_s
            << " s; get_status meanwhile median " << replies[replies.size() / 2] * 1e3 << " ms, max "
            << replies.back() * 1e3 << " ms over " << replies.size() << " calls\n";
  ASSERT_EQ(seen.back(), "idle");
  EXPECT_EQ(seen.front(), "stopping") << "get_status did not say stopping while the save ran";
  EXPECT_EQ(std::count(seen.begin(), seen.end(), "paused"), 0) << "get_status went back to paused during the stop";
  EXPECT_GT(save_s, 1.0) << "the save did not wait for the frozen sim: was it frozen?";
  EXPECT_LT(replies[replies.size() / 2], 0.1);
  EXPECT_LT(replies.back(), 1.0);
  const std::string checkpoint = run_dir + "/checkpoints/stopped.ckpt";
  ASSERT_TRUE(fs::is_regular_file(checkpoint));
  freeze.thaw();

  // The checkpoint holds the frozen sim as lost: the resumed run starts that sim's episode afresh and finishes.
  snake_rl::StartTraining resume;
  resume.request.resume_checkpoint = checkpoint;
  ASSERT_TRUE(ros::service::call("/snake_policy/start", resume));
  ASSERT_TRUE(resume.response.success) << resume.response.message;
  ASSERT_TRUE(waitUntilDone(120.0)) << "state " << status().state;
  EXPECT_GE(status().step, 12000u);
  EXPECT_TRUE(callTrigger("/snake_policy/stop", &message, &seconds)) << message;
}

// ros_training_hosts.test: the sims serve on other loopback addresses (ROS_IP 127.0.0.2 and 127.0.0.3), which
// ROS treats as other hosts, and the learner on 127.0.0.1; the episodes must still be the in-process ones.
TEST_F(RosTrainingTest, SimsServeOnTheHostsTheLaunchGaveThem)
{
  std::vector<std::string> hosts;
  ros::NodeHandle pnh("~");
  if (!pnh.getParam("sim_hosts", hosts))
    GTEST_SKIP() << "no ~sim_hosts: the sims share this machine's default address";
  ASSERT_EQ(hosts.size(), 2u);
  for (size_t i = 0; i < hosts.size(); ++i)
    EXPECT_EQ(snake_rl_test::nodeHost("/swimmer_" + std::to_string(i) + "/swimmer_sim"), hosts[i]) << "sim " << i;
  std::string learner_host;
  if (pnh.getParam("learner_host", learner_host))
  {
    EXPECT_EQ(snake_rl_test::nodeHost("/snake_policy"), learner_host);
  }
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "ros_training_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
