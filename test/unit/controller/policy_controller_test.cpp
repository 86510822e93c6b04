// PolicyController without a master: every refusal, a short PPO run to done, and checkpoint round trips that
// evaluate to the same numbers.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "snake_rl/common/error.h"
#include "snake_rl/env/wrapper.h"
#include "snake_rl/train/policy_controller.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::train
{
namespace
{
namespace fs = std::filesystem;

// Small networks, short rollouts and 100-step episodes keep a run well under a second of CPU.
const char* const kSmallPpo =
    "trainer: {eval_every: 0, eval_episodes: 2, num_envs: 1}\n"
    "env_options: {max_episode_steps: 100}\n"
    "agent: {n_steps: 128, minibatch_size: 64, n_epochs: 2, actor_hidden_sizes: [16, 16], "
    "critic_hidden_sizes: [16, 16]}\n";

class PolicyControllerTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    root_ = fs::temp_directory_path() / ("snake_rl_policy_controller_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
    ControllerOptions o;
    o.run_dir_root = root_.string();
    o.algorithm = "ppo";
    o.total_steps = 300;
    o.seed = 1;
    controller_ = std::make_unique<PolicyController>(o);
  }
  void TearDown() override
  {
    controller_.reset();
    fs::remove_all(root_);
  }

  StartRequest smallRun(uint64_t steps = 300) const
  {
    StartRequest r;
    r.algorithm = "ppo";
    r.config_text = kSmallPpo;
    r.total_steps = steps;
    r.seed = 3;
    return r;
  }

  /// Steps until done (or a bound), in slices like the node's timer.
  void runToDone()
  {
    for (int k = 0; k < 1000 && controller_->state() == PolicyState::Training; ++k)
      ASSERT_TRUE(controller_->stepFor(50, 1.0).success);
    ASSERT_EQ(controller_->state(), PolicyState::Done);
  }

  /// Waits (from this thread) until the worker's state is `state`, or 60 s.
  bool waitForState(PolicyState state) const
  {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < end)
    {
      if (controller_->state() == state)
        return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }

  fs::path root_;
  std::unique_ptr<PolicyController> controller_;
};

TEST_F(PolicyControllerTest, IdleRefusesEverythingButStartAndChangesNothing)
{
  PolicyController& c = *controller_;
  EXPECT_EQ(c.status().state, "idle");
  for (const ControlResult& r : {c.pause(), c.resume(), c.stop(), c.saveCheckpoint("a"),
                                 c.loadCheckpoint("/nonexistent"), c.evaluate(1, true), c.stepFor(10, 1.0)})
  {
    EXPECT_FALSE(r.success);
    EXPECT_NE(r.message.find("while idle"), std::string::npos) << r.message;
  }
  EXPECT_EQ(c.state(), PolicyState::Idle);
  EXPECT_TRUE(fs::is_empty(root_));
}

TEST_F(PolicyControllerTest, BadStartLeavesIdleAndNoDirectory)
{
  StartRequest r = smallRun();
  r.algorithm = "nonsense";
  ControlResult res = controller_->start(r);
  EXPECT_FALSE(res.success);
  EXPECT_NE(res.message.find("nonsense"), std::string::npos) << res.message;

  r = smallRun();
  r.config_text = "agent: {no_such_key: 1}";
  res = controller_->start(r);
  EXPECT_FALSE(res.success);
  EXPECT_NE(res.message.find("no_such_key"), std::string::npos) << res.message;

  r = smallRun();
  r.resume_checkpoint = (root_ / "missing.ckpt").string();
  EXPECT_FALSE(controller_->start(r).success);

  EXPECT_EQ(controller_->state(), PolicyState::Idle);
  EXPECT_TRUE(fs::is_empty(root_));
}

TEST_F(PolicyControllerTest, RosEnvWithoutAFactoryIsRefused)
{
  ControllerOptions o;
  o.run_dir_root = root_.string();
  o.env = "ros";
  PolicyController c(o);
  const ControlResult r = c.start(smallRun());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("env factory"), std::string::npos) << r.message;
  EXPECT_EQ(c.state(), PolicyState::Idle);
}

namespace
{
/// A backend that dies at its `fail_step`-th step and refuses `down_resets` resets before it is back, as a
/// RosSwimmerEnv does when its sim is killed and respawned.
class FlakyEnv : public env::Wrapper
{
public:
  FlakyEnv(env::EnvPtr inner, uint64_t fail_step, int down_resets)
    : Wrapper(std::move(inner)), fail_step_(fail_step), down_resets_(down_resets)
  {
  }
  Eigen::VectorXd reset(std::optional<uint64_t> seed) override
  {
    if (down_ && down_resets_-- > 0)
      throw EnvUnavailable("flaky: the sim is not back yet");
    down_ = false;
    return inner_->reset(seed);
  }
  env::StepResult step(const Eigen::VectorXd& action) override
  {
    if (++steps_ == fail_step_)
    {
      down_ = true;
      throw EnvUnavailable("flaky: lost the sim");
    }
    return inner_->step(action);
  }

private:
  uint64_t fail_step_;
  int down_resets_;
  uint64_t steps_ = 0;
  bool down_ = false;
};
}  // namespace

TEST_F(PolicyControllerTest, ALostEnvMeansWaitingForSimUntilItIsBack)
{
  ControllerOptions o;
  o.run_dir_root = root_.string();
  o.env = "ros";
  o.num_envs = 2;
  o.env_factory = [](const RunConfig& config, int i) -> env::EnvPtr
  {
    env::EnvPtr e = makeEnv(config, 10 + static_cast<uint64_t>(i));
    if (i == 1)
      return std::make_unique<FlakyEnv>(std::move(e), 150, 3);  // dies 50 steps into its second episode
    return e;
  };
  PolicyController c(o);
  ASSERT_TRUE(c.start(smallRun(600)).success);
  std::vector<std::string> states;
  for (int k = 0; k < 1000 && c.state() != PolicyState::Done; ++k)
  {
    const ControlResult r = c.stepFor(20, 1.0);
    ASSERT_TRUE(r.success) << r.message;
    if (states.empty() || states.back() != toString(c.state()))
      states.push_back(toString(c.state()));
    if (c.state() == PolicyState::WaitingForSim)
    {
      EXPECT_NE(r.message.find("waiting for the simulator"), std::string::npos) << r.message;
      EXPECT_TRUE(c.saveCheckpoint("while_waiting").success);
      EXPECT_FALSE(c.resume().success);
    }
  }
  ASSERT_EQ(c.state(), PolicyState::Done);
  EXPECT_EQ(states, (std::vector<std::string>{"training", "waiting_for_sim", "training", "done"}));
  // Every logged episode is a whole one: the broken episode of env 1 is not among them.
  std::ifstream in(fs::path(c.runDir()) / "episodes.csv");
  std::string line;
  std::getline(in, line);
  int rows = 0;
  while (std::getline(in, line))
  {
    ++rows;
    EXPECT_NE(line.find(",100,"), std::string::npos) << line;
  }
  EXPECT_EQ(rows, 5);  // 600 steps of 100-step episodes, less the broken one
}

TEST_F(PolicyControllerTest, LifecycleRefusalsWhileTrainingAndPaused)
{
  PolicyController& c = *controller_;
  const ControlResult started = c.start(smallRun());
  ASSERT_TRUE(started.success) << started.message;
  EXPECT_EQ(c.state(), PolicyState::Training);
  // run_id: <algorithm>_<YYYYmmdd_HHMMSS>_seed<S>, inside the root
  EXPECT_EQ(c.runId().rfind("ppo_", 0), 0u);
  EXPECT_NE(c.runId().find("_seed3"), std::string::npos);
  EXPECT_EQ(fs::path(c.runDir()).parent_path(), root_);
  EXPECT_TRUE(fs::exists(fs::path(c.runDir()) / "config.yaml"));

  EXPECT_FALSE(c.start(smallRun()).success);
  EXPECT_FALSE(c.resume().success);
  EXPECT_EQ(c.state(), PolicyState::Training);

  ASSERT_TRUE(c.stepFor(20, 1.0).success);
  EXPECT_EQ(c.status().step, 20u);

  ASSERT_TRUE(c.pause().success);
  EXPECT_EQ(c.state(), PolicyState::Paused);
  EXPECT_FALSE(c.pause().success);
  EXPECT_FALSE(c.start(smallRun()).success);
  const ControlResult stepped = c.stepFor(10, 1.0);
  EXPECT_FALSE(stepped.success);
  EXPECT_NE(stepped.message.find("while paused"), std::string::npos) << stepped.message;
  EXPECT_EQ(c.status().step, 20u);
  EXPECT_EQ(c.state(), PolicyState::Paused);

  // names that would leave the run directory, and load paths that are not files
  for (const std::string name : {"..", "../x", "a/b", "/tmp/x", "", "."})
  {
    std::string path;
    EXPECT_FALSE(c.saveCheckpoint(name, &path).success) << name;
    EXPECT_TRUE(path.empty());
  }
  EXPECT_FALSE(c.loadCheckpoint((root_ / "missing.ckpt").string()).success);
  EXPECT_FALSE(c.loadCheckpoint(root_.string()).success);  // a directory
  EXPECT_FALSE(c.loadCheckpoint("").success);
  // an existing file that is not a checkpoint: refused with the reason, the run untouched
  const fs::path junk = root_ / "junk.ckpt";
  std::ofstream(junk) << "not a checkpoint";
  EXPECT_FALSE(c.loadCheckpoint(junk.string()).success);
  EXPECT_EQ(c.status().step, 20u);
  EXPECT_EQ(c.state(), PolicyState::Paused);

  ASSERT_TRUE(c.resume().success);
  EXPECT_EQ(c.state(), PolicyState::Training);
  EXPECT_FALSE(c.evaluate(-1, true).success);

  const ControlResult stopped = c.stop();
  ASSERT_TRUE(stopped.success) << stopped.message;
  EXPECT_EQ(c.state(), PolicyState::Idle);
  EXPECT_TRUE(fs::exists(fs::path(c.runDir()) / "checkpoints" / "stopped.ckpt"));
  EXPECT_FALSE(c.stop().success);
}

TEST_F(PolicyControllerTest, ShortRunReachesDoneWithEpisodesAndFinalCheckpoint)
{
  PolicyController& c = *controller_;
  int episodes = 0;
  int done_calls = 0;
  c.on_episode = [&](const EpisodeRecord& rec)
  {
    ++episodes;
    EXPECT_EQ(rec.length, 100u);
  };
  RunSummary summary;
  c.on_done = [&](const RunSummary& s)
  {
    ++done_calls;
    summary = s;
  };
  ASSERT_TRUE(c.start(smallRun(300)).success);
  runToDone();
  EXPECT_EQ(episodes, 3);
  EXPECT_EQ(done_calls, 1);
  EXPECT_EQ(summary.evaluation.returns.size(), 2u);
  EXPECT_TRUE(fs::is_regular_file(summary.checkpoint));
  EXPECT_EQ(summary.run_dir, c.runDir());

  const PolicyStatus s = c.status();
  EXPECT_EQ(s.state, "done");
  EXPECT_EQ(s.algorithm, "ppo");
  EXPECT_EQ(s.step, 300u);
  EXPECT_EQ(s.total_steps, 300u);
  EXPECT_EQ(s.episode, 3u);
  EXPECT_GT(s.steps_per_second, 0.0);
  EXPECT_FALSE(s.loss_names.empty());  // two PPO updates happened
  EXPECT_EQ(s.loss_names.size(), s.loss_values.size());

  // done: no more training, but pause/resume do not fit either; a new start does
  EXPECT_FALSE(c.stepFor(10, 1.0).success);
  EXPECT_FALSE(c.pause().success);
  EXPECT_FALSE(c.resume().success);
  const std::string first_dir = c.runDir();
  ASSERT_TRUE(c.start(smallRun(300)).success);
  EXPECT_NE(c.runDir(), first_dir);  // same second, other directory
}

TEST_F(PolicyControllerTest, SaveLoadEvaluateGivesTheSameResult)
{
  PolicyController& c = *controller_;
  ASSERT_TRUE(c.start(smallRun(600)).success);
  ASSERT_TRUE(c.stepFor(300, 10.0).success);
  ASSERT_TRUE(c.pause().success);

  std::string path;
  ASSERT_TRUE(c.saveCheckpoint("best", &path).success);
  EXPECT_EQ(fs::path(path), fs::path(c.runDir()) / "checkpoints" / "best.ckpt");
  EvalResult before;
  ASSERT_TRUE(c.evaluate(2, true, &before).success);
  EXPECT_EQ(c.state(), PolicyState::Paused);

  // train on (the policy changes), then go back to the checkpoint
  ASSERT_TRUE(c.resume().success);
  runToDone();
  EvalResult later;
  ASSERT_TRUE(c.evaluate(2, true, &later).success);
  EXPECT_NE(later.mean_return, before.mean_return);

  const ControlResult loaded = c.loadCheckpoint(path);
  ASSERT_TRUE(loaded.success) << loaded.message;
  EXPECT_EQ(c.state(), PolicyState::Paused);  // the loaded state has budget left
  EXPECT_EQ(c.status().step, 300u);
  EvalResult after;
  ASSERT_TRUE(c.evaluate(2, true, &after).success);
  EXPECT_DOUBLE_EQ(after.mean_return, before.mean_return);
  EXPECT_DOUBLE_EQ(after.std_return, before.std_return);
  EXPECT_EQ(after.returns, before.returns);

  // evaluating while training pauses it for the call and goes back to training
  ASSERT_TRUE(c.resume().success);
  ASSERT_TRUE(c.evaluate(1, true).success);
  EXPECT_EQ(c.state(), PolicyState::Training);
  EXPECT_EQ(c.status().step, 300u);
  runToDone();
  EXPECT_EQ(c.status().step, 600u);
}

TEST_F(PolicyControllerTest, AnInterruptSavesTheRunInProgressAndSaysSoInResultYaml)
{
  PolicyController& c = *controller_;
  // Nothing to save while idle.
  std::string path;
  EXPECT_TRUE(c.interrupt("SIGINT", &path).success);
  EXPECT_TRUE(path.empty());

  ASSERT_TRUE(c.start(smallRun(300)).success);
  ASSERT_TRUE(c.stepFor(150, 5.0).success);
  const uint64_t step = c.status().step;
  ASSERT_GT(step, 0u);
  ASSERT_TRUE(c.interrupt("SIGTERM", &path).success);
  EXPECT_EQ(path, (fs::path(c.runDir()) / "checkpoints" / "interrupted.ckpt").string());
  ASSERT_TRUE(fs::is_regular_file(path));
  std::ifstream in(fs::path(c.runDir()) / "result.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_NE(ss.str().find("state: interrupted"), std::string::npos) << ss.str();
  EXPECT_NE(ss.str().find("signal: SIGTERM"), std::string::npos) << ss.str();
  EXPECT_NE(ss.str().find("checkpoint: " + path), std::string::npos) << ss.str();

  // The saved run continues where it stopped.
  StartRequest r;
  r.resume_checkpoint = path;
  ControllerOptions o;
  o.run_dir_root = (root_ / "resumed").string();
  PolicyController resumed(o);
  ASSERT_TRUE(resumed.start(r).success);
  EXPECT_EQ(resumed.status().step, step);
}

}  // namespace
}  // namespace snake_rl::train

namespace snake_rl::train
{
namespace
{
// The threads of the node: a worker makes the lifecycle calls, another thread asks for the status, a pause or a
// stop meanwhile (the node's control services).

TEST_F(PolicyControllerTest, StatusAnswersFromAnotherThreadWhileTheWorkerEvaluates)
{
  PolicyController& c = *controller_;
  ASSERT_TRUE(c.start(smallRun(600)).success);
  ASSERT_TRUE(c.stepFor(200, 10.0).success);
  const uint64_t step = c.status().step;
  std::atomic<bool> finished{false};
  ControlResult evaluated;
  // 400 episodes of 100 steps: far longer than the status calls below take.
  std::thread worker(
      [&]
      {
        evaluated = c.evaluate(400, true);
        finished = true;
      });
  ASSERT_TRUE(waitForState(PolicyState::Evaluating));
  int answered_while_evaluating = 0;
  for (int k = 0; k < 20; ++k)
  {
    const PolicyStatus s = c.status();
    if (!finished)
    {
      EXPECT_EQ(s.state, "evaluating");
      EXPECT_EQ(s.step, step);
      EXPECT_EQ(s.run_dir, c.runDir());
      ++answered_while_evaluating;
    }
  }
  ASSERT_TRUE(c.requestStop().success);  // ends the 400 episodes early
  worker.join();
  EXPECT_GE(answered_while_evaluating, 10) << "status() waited for the evaluation";
  EXPECT_FALSE(evaluated.success);
  EXPECT_NE(evaluated.message.find("evaluation aborted"), std::string::npos) << evaluated.message;
  EXPECT_EQ(c.status().state, "stopping");
  const ControlResult stopped = c.applyPendingRequest();
  ASSERT_TRUE(stopped.success) << stopped.message;
  EXPECT_EQ(c.state(), PolicyState::Idle);
  EXPECT_EQ(c.status().state, "idle");
  EXPECT_EQ(c.pendingRequest(), PolicyController::Request::None);
}

TEST_F(PolicyControllerTest, StatusAndStopAnswerFromAnotherThreadWhileTheWorkerSavesAndLoads)
{
  // Networks of 384 x 384: the checkpoint holds about 0.9M floats (weights and Adam's moments), a save or load of a
  // few MB, far longer than the status calls below take (and small enough for the qemu runs of CI).
  PolicyController& c = *controller_;
  StartRequest big = smallRun(256);
  big.config_text =
      "trainer: {eval_every: 0, eval_episodes: 1, num_envs: 1}\n"
      "env_options: {max_episode_steps: 100}\n"
      "agent: {n_steps: 128, minibatch_size: 64, n_epochs: 1, actor_hidden_sizes: [384, 384], "
      "critic_hidden_sizes: [384, 384]}\n";
  ASSERT_TRUE(c.start(big).success);
  ASSERT_TRUE(c.stepFor(128, 30.0).success);
  ASSERT_TRUE(c.pause().success);
  const uint64_t step = c.status().step;
  std::string path;
  for (const char* what : {"save", "load"})
  {
    SCOPED_TRACE(what);
    std::atomic<bool> inside{false};
    std::atomic<bool> finished{false};
    ControlResult result;
    std::thread worker(
        [&]
        {
          inside = true;
          result = std::string(what) == "save" ? c.saveCheckpoint("big", &path) : c.loadCheckpoint(path);
          finished = true;
        });
    while (!inside)
      std::this_thread::yield();
    const bool ask_stop = std::string(what) == "load";
    bool stop_taken_inside = false;
    int answered_inside = 0;
    while (!finished)
    {
      const PolicyStatus s = c.status();
      EXPECT_EQ(s.step, step);
      if (!finished)
        ++answered_inside;
      // During the load, a stop request from this thread: taken at once, while the worker still loads.
      if (ask_stop && answered_inside == 5)
      {
        ASSERT_TRUE(c.requestStop().success);
        stop_taken_inside = !finished;
      }
      // Nor does a look at the pending request wait.
      EXPECT_EQ(c.pendingRequest(),
                ask_stop && answered_inside >= 5 ? PolicyController::Request::Stop : PolicyController::Request::None);
    }
    worker.join();
    ASSERT_TRUE(result.success) << result.message;
    EXPECT_GE(answered_inside, 10) << "status() waited for the " << what;
    if (ask_stop)
    {
      EXPECT_TRUE(stop_taken_inside) << "the load ended before the stop request was made";
    }
  }
  EXPECT_EQ(c.state(), PolicyState::Paused);
  // The stop taken while the worker loaded is carried out by it afterwards, as during an evaluation.
  EXPECT_EQ(c.pendingRequest(), PolicyController::Request::Stop);
  const ControlResult stopped = c.applyPendingRequest();
  ASSERT_TRUE(stopped.success) << stopped.message;
  EXPECT_EQ(c.state(), PolicyState::Idle);
}

TEST_F(PolicyControllerTest, AStopRequestAbortsAnEvaluationAndTheStopSavesTheRun)
{
  PolicyController& c = *controller_;
  ASSERT_TRUE(c.start(smallRun(600)).success);
  ASSERT_TRUE(c.stepFor(250, 10.0).success);
  ControlResult evaluated;
  // 10000 episodes (the most it takes) would run for minutes.
  std::thread worker([&] { evaluated = c.evaluate(10000, true); });
  ASSERT_TRUE(waitForState(PolicyState::Evaluating));
  const auto asked = std::chrono::steady_clock::now();
  ASSERT_TRUE(c.requestStop().success);
  worker.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
  EXPECT_LT(seconds, 30.0);  // a loose bound: the abort comes within one env step, the whole run takes minutes
  EXPECT_FALSE(evaluated.success);
  EXPECT_NE(evaluated.message.find("a stop was requested"), std::string::npos) << evaluated.message;
  EXPECT_EQ(c.state(), PolicyState::Training);  // as before the evaluation; the stop is the worker's next call
  const std::string run_dir = c.runDir();
  const ControlResult stopped = c.applyPendingRequest();
  ASSERT_TRUE(stopped.success) << stopped.message;
  EXPECT_NE(stopped.message.find("stopped.ckpt"), std::string::npos) << stopped.message;
  EXPECT_EQ(c.state(), PolicyState::Idle);
  EXPECT_TRUE(fs::is_regular_file(fs::path(run_dir) / "checkpoints" / "stopped.ckpt"));
  // An aborted evaluation is not logged as one.
  std::ifstream evaluations(fs::path(run_dir) / "evaluations.csv");
  std::string line;
  int rows = 0;
  while (std::getline(evaluations, line))
    ++rows;
  EXPECT_LE(rows, 1);  // the header at most
}

TEST_F(PolicyControllerTest, APauseRequestLetsTheEvaluationFinishThenPauses)
{
  PolicyController& c = *controller_;
  ASSERT_TRUE(c.start(smallRun(600)).success);
  ASSERT_TRUE(c.stepFor(150, 10.0).success);
  EvalResult result;
  ControlResult evaluated;
  std::thread worker([&] { evaluated = c.evaluate(30, true, &result); });
  ASSERT_TRUE(waitForState(PolicyState::Evaluating));
  const ControlResult requested = c.requestPause();
  worker.join();
  ASSERT_TRUE(requested.success) << requested.message;
  ASSERT_TRUE(evaluated.success) << evaluated.message;
  EXPECT_EQ(result.returns.size(), 30u);
  EXPECT_EQ(c.state(), PolicyState::Training);
  EXPECT_EQ(c.status().state, "pausing");
  // A pending pause ends a slice before its first step.
  const uint64_t step = c.status().step;
  ASSERT_TRUE(c.stepFor(1000, 10.0).success);
  EXPECT_EQ(c.status().step, step);
  const ControlResult paused = c.applyPendingRequest();
  ASSERT_TRUE(paused.success) << paused.message;
  EXPECT_EQ(c.state(), PolicyState::Paused);
  EXPECT_EQ(c.status().state, "paused");
  // Nothing pending now: applying is a no-op.
  const ControlResult nothing = c.applyPendingRequest();
  EXPECT_TRUE(nothing.success);
  EXPECT_TRUE(nothing.message.empty());
  EXPECT_EQ(c.state(), PolicyState::Paused);
}

TEST_F(PolicyControllerTest, RequestsAreRefusedWhereTheirCallIsAndAStopOutranksAPause)
{
  PolicyController& c = *controller_;
  EXPECT_FALSE(c.requestPause().success);  // idle
  EXPECT_FALSE(c.requestStop().success);
  EXPECT_EQ(c.pendingRequest(), PolicyController::Request::None);
  ASSERT_TRUE(c.start(smallRun(600)).success);
  ASSERT_TRUE(c.pause().success);
  EXPECT_FALSE(c.requestPause().success);  // paused already
  EXPECT_EQ(c.pendingRequest(), PolicyController::Request::None);
  ASSERT_TRUE(c.resume().success);
  ASSERT_TRUE(c.requestStop().success);
  const ControlResult pause = c.requestPause();
  EXPECT_TRUE(pause.success);
  EXPECT_NE(pause.message.find("stop is pending"), std::string::npos) << pause.message;
  EXPECT_EQ(c.pendingRequest(), PolicyController::Request::Stop);
  ASSERT_TRUE(c.applyPendingRequest().success);
  EXPECT_EQ(c.state(), PolicyState::Idle);
}

TEST_F(PolicyControllerTest, AStopRequestDuringTheFinalEvaluationStopsWithoutAFinalCheckpoint)
{
  PolicyController& c = *controller_;
  StartRequest r = smallRun(200);
  // The final evaluation of 10000 episodes would run for minutes.
  r.config_text =
      "trainer: {eval_every: 0, eval_episodes: 10000, num_envs: 1}\n"
      "env_options: {max_episode_steps: 100}\n"
      "agent: {n_steps: 128, minibatch_size: 64, n_epochs: 2, actor_hidden_sizes: [16, 16], "
      "critic_hidden_sizes: [16, 16]}\n";
  ASSERT_TRUE(c.start(r).success);
  ControlResult last;
  std::thread worker(
      [&]
      {
        for (int k = 0;
             k < 1000 && c.state() == PolicyState::Training && c.pendingRequest() == PolicyController::Request::None;
             ++k)
          last = c.stepFor(1000, 10.0);
      });
  ASSERT_TRUE(waitForState(PolicyState::Evaluating));  // the budget is spent: the final evaluation runs
  ASSERT_TRUE(c.requestStop().success);
  worker.join();
  EXPECT_TRUE(last.success) << last.message;
  EXPECT_NE(last.message.find("final evaluation was interrupted"), std::string::npos) << last.message;
  EXPECT_EQ(c.state(), PolicyState::Training);
  const std::string run_dir = c.runDir();
  ASSERT_TRUE(c.applyPendingRequest().success);
  EXPECT_EQ(c.state(), PolicyState::Idle);
  EXPECT_FALSE(fs::exists(fs::path(run_dir) / "checkpoints" / "final.ckpt"));
  EXPECT_TRUE(fs::is_regular_file(fs::path(run_dir) / "checkpoints" / "stopped.ckpt"));
}

TEST_F(PolicyControllerTest, TheAbortPredicateEndsAnEvaluationAndASliceAndTheInterruptSaves)
{
  PolicyController& c = *controller_;
  std::atomic<bool> signalled{false};
  c.setAbortPredicate([&] { return signalled.load(); });
  ASSERT_TRUE(c.start(smallRun(600)).success);
  ControlResult evaluated;
  std::thread worker([&] { evaluated = c.evaluate(10000, true); });
  ASSERT_TRUE(waitForState(PolicyState::Evaluating));
  signalled = true;
  worker.join();
  EXPECT_FALSE(evaluated.success);
  EXPECT_NE(evaluated.message.find("shutting down"), std::string::npos) << evaluated.message;
  const uint64_t step = c.status().step;
  ASSERT_TRUE(c.stepFor(1000, 10.0).success);
  EXPECT_EQ(c.status().step, step);  // the slice ended before its first step
  std::string path;
  ASSERT_TRUE(c.interrupt("SIGINT", &path).success);
  EXPECT_TRUE(fs::is_regular_file(path));
}

}  // namespace
}  // namespace snake_rl::train
