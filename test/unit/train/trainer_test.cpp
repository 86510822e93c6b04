// The trainer state machine, run directories, checkpoint files and sessions, driven by the random agent
// (the learning agents have their own resume tests in session_resume_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>
#include <vector>

#include "snake_rl/common/file_io.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/env/wrapper.h"
#include "snake_rl/rl/random_agent.h"
#include "snake_rl/train/checkpoint.h"
#include "snake_rl/train/session.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;
using namespace snake_rl::train;
namespace fs = std::filesystem;

namespace
{
std::string tempDir(const std::string& name)
{
  const fs::path p = fs::path(::testing::TempDir()) / ("snake_rl_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

std::vector<std::string> csvRowsWithoutWall(const std::string& path)
{
  std::ifstream in(path);
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line))
    rows.push_back(line.substr(0, line.rfind(',')));  // drop wall_s, the last column
  return rows;
}

// A deterministic policy: constant action 1 (push right on CartPole, torque 1 on Pendulum).
class PushRight : public rl::RandomAgent
{
public:
  PushRight() : rl::RandomAgent(env::Space::discrete(2), 0) {}

protected:
  void actOne(const Column& /*obs*/, bool /*explore*/, bool /*training*/, ColumnOut action) override
  {
    action.setOnes();
  }
};

SessionOptions randomCartPole(const std::string& out, uint64_t steps)
{
  SessionOptions o;
  o.algorithm = "random";
  o.env = "cartpole";
  o.total_steps = steps;
  o.seed = 7;
  o.out = out;
  o.overrides = {"trainer.eval_every=500", "trainer.eval_episodes=3"};
  return o;
}
}  // namespace

TEST(Trainer, CountsStepsAndEpisodesAndStopsAtTheBudget)
{
  TrainerConfig cfg;
  cfg.total_steps = 1000;
  cfg.eval_every = 0;
  const env::Space actions = env::Space::discrete(2);
  Trainer t(env::makeCartPoleV0(), env::makeCartPoleV0(), std::make_unique<rl::RandomAgent>(actions, 1), cfg, 3, 99);
  uint64_t episodes = 0;
  uint64_t steps_in_episodes = 0;
  t.on_episode = [&](const EpisodeRecord& r)
  {
    ++episodes;
    steps_in_episodes += r.length;
    EXPECT_EQ(r.episode, episodes);
    EXPECT_TRUE(r.terminated || r.truncated);
  };
  t.run();
  EXPECT_EQ(t.state().step, 1000u);
  EXPECT_EQ(t.state().episode, episodes);
  EXPECT_GT(episodes, 10u);  // a random CartPole policy lasts ~20 steps
  EXPECT_EQ(steps_in_episodes + (t.state().envs[0].need_reset ? 0 : t.state().envs[0].episode_length), 1000u);
  EXPECT_FALSE(t.step());
}

TEST(Trainer, EvaluationUsesFixedSeedsAndLeavesTrainingUntouched)
{
  TrainerConfig cfg;
  cfg.total_steps = 300;
  cfg.eval_every = 0;
  const env::Space actions = env::Space::discrete(2);
  Trainer a(env::makeCartPoleV0(), env::makeCartPoleV0(), std::make_unique<rl::RandomAgent>(actions, 1), cfg, 3, 99);
  Trainer b(env::makeCartPoleV0(), env::makeCartPoleV0(), std::make_unique<rl::RandomAgent>(actions, 1), cfg, 3, 99);
  for (int i = 0; i < 100; ++i)
  {
    a.step();
    b.step();
  }
  const EvalResult e1 = a.evaluate(5);
  EXPECT_EQ(e1.returns.size(), 5u);
  a.run();
  b.run();
  EXPECT_EQ(a.state().episode, b.state().episode) << "evaluating must not disturb the training streams";
  EXPECT_EQ(a.state().envs[0].episode_return, b.state().envs[0].episode_return);
  EXPECT_THROW(a.evaluate(0), InvalidArgument);
}

TEST(Trainer, EvaluationEpisodeKStartsFromSeedEvalSeedPlusK)
{
  TrainerConfig cfg;
  cfg.total_steps = 100;
  // Pendulum: the return of a constant torque depends continuously on the initial state, so equal returns
  // mean equal start seeds.
  Trainer a(env::makePendulumV0(), env::makePendulumV0(), std::make_unique<PushRight>(), cfg, 3, 99);
  Trainer b(env::makePendulumV0(), env::makePendulumV0(), std::make_unique<PushRight>(), cfg, 3, 98);
  const EvalResult e1 = a.evaluate(6);
  a.run();
  const EvalResult e2 = a.evaluate(6);
  EXPECT_EQ(e1.returns, e2.returns);
  // Seeds 98..104 overlap 99..104 shifted by one episode.
  const EvalResult e3 = b.evaluate(7);
  EXPECT_EQ(std::vector<double>(e3.returns.begin() + 1, e3.returns.end()), e1.returns);
  EXPECT_NE(e3.returns[0], e1.returns[0]);
}

TEST(RunDirectory, RefusesANonEmptyDirectoryUnlessForcedAndRejectsEscapingNames)
{
  const std::string out = tempDir("rundir");
  {
    RunDirectory d(out, false);
    EXPECT_TRUE(fs::exists(out + "/checkpoints"));
    EXPECT_EQ(d.checkpointPath("best"), out + "/checkpoints/best.ckpt");
    EXPECT_THROW(d.checkpointPath("../x"), InvalidArgument);
    EXPECT_THROW(d.checkpointPath("/etc/passwd"), InvalidArgument);
    EXPECT_THROW(d.checkpointPath(".."), InvalidArgument);
    EXPECT_THROW(d.checkpointPath(""), InvalidArgument);
  }
  EXPECT_THROW(RunDirectory(out, false), IoError);
  EXPECT_NO_THROW(RunDirectory(out, true));
  fs::remove_all(out);
}

TEST(Session, WritesConfigCsvsAndCheckpointsAndResumesToTheSameEpisodes)
{
  const std::string out_a = tempDir("session_a");
  const std::string out_b = tempDir("session_b");
  {
    SessionOptions o = randomCartPole(out_a, 2000);
    o.checkpoint_every = 1000;
    Session s(o);
    s.trainer().run();
    s.finish();
  }
  EXPECT_TRUE(fs::exists(out_a + "/config.yaml"));
  EXPECT_TRUE(fs::exists(out_a + "/checkpoints/step_1000.ckpt"));
  EXPECT_TRUE(fs::exists(out_a + "/checkpoints/final.ckpt"));
  const auto rows_a = csvRowsWithoutWall(out_a + "/episodes.csv");
  ASSERT_GT(rows_a.size(), 20u);
  const auto evals = csvRowsWithoutWall(out_a + "/evaluations.csv");
  EXPECT_EQ(evals.size(), 5u);  // steps 500, 1000, 1500, 2000 and the final one

  {
    SessionOptions o;
    o.resume = out_a + "/checkpoints/step_1000.ckpt";
    o.total_steps = 2000;
    o.out = out_b;
    Session s(o);
    EXPECT_EQ(s.trainer().state().step, 1000u);
    s.trainer().run();
  }
  const auto rows_b = csvRowsWithoutWall(out_b + "/episodes.csv");
  // Run A's rows that ended after step 1000 must equal run B's rows exactly.
  std::vector<std::string> tail_a;
  for (const auto& r : rows_a)
  {
    std::stringstream ss(r);
    std::string episode, step;
    std::getline(ss, episode, ',');
    std::getline(ss, step, ',');
    if (std::stoull(step) > 1000)
      tail_a.push_back(r);
  }
  ASSERT_FALSE(rows_b.empty());
  EXPECT_EQ(rows_b, tail_a);
  fs::remove_all(out_a);
  fs::remove_all(out_b);
}

TEST(Checkpoint, CorruptTruncatedAndForeignFilesAreRejectedAndTheRunningTrainerKeepsItsState)
{
  const std::string out = tempDir("ckpt");
  Session s(randomCartPole(out, 600));
  for (int i = 0; i < 300; ++i)
    s.trainer().step();
  const std::string good = s.saveCheckpoint("good");
  const std::string bytes = readFile(good);

  auto write_variant = [&](const std::string& name, const std::string& content)
  {
    std::string p = out + "/" + name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  std::string wrong_version = bytes;
  wrong_version[8] = 99;
  const std::vector<std::string> bad = {
      write_variant("truncated.ckpt", bytes.substr(0, bytes.size() - 17)),
      write_variant("flipped.ckpt", flipped),
      write_variant("version.ckpt", wrong_version),
      write_variant("empty.ckpt", ""),
      write_variant("text.ckpt", "algorithm: ppo\n"),
      out + "/missing.ckpt",
  };
  const uint64_t step_before = s.trainer().state().step;
  for (const auto& path : bad)
  {
    try
    {
      s.loadCheckpoint(path);
      ADD_FAILURE() << path << " was accepted";
    }
    catch (const Error& e)
    {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << "message should name the file: " << e.what();
    }
    EXPECT_EQ(s.trainer().state().step, step_before);
  }
  s.trainer().step();
  s.loadCheckpoint(good);
  EXPECT_EQ(s.trainer().state().step, 300u);
  fs::remove_all(out);
}

TEST(Session, RefusesAnExistingOutputAndBadOptions)
{
  const std::string out = tempDir("session_refuse");
  fs::create_directories(out);
  std::ofstream(out + "/keep.txt") << "precious";
  // Each refusal is of its own type and says what to change.
  const auto refusal = [](const SessionOptions& options, auto error_type) -> std::string
  {
    using Error = decltype(error_type);
    try
    {
      Session s(options);
    }
    catch (const Error& e)
    {
      return e.what();
    }
    catch (const std::exception& e)
    {
      return std::string("wrong exception type: ") + e.what();
    }
    return "no exception";
  };
  const std::string existing = refusal(randomCartPole(out, 10), IoError(""));
  EXPECT_NE(existing.find(out), std::string::npos) << existing;
  EXPECT_NE(existing.find("--force"), std::string::npos) << existing;
  EXPECT_EQ(readFile(out + "/keep.txt"), "precious");
  SessionOptions o = randomCartPole(out + "_x", 10);
  o.env = "marsrover";
  const std::string env = refusal(o, InvalidArgument(""));
  EXPECT_NE(env.find("marsrover"), std::string::npos) << env;
  EXPECT_NE(env.find("cartpole"), std::string::npos) << env;  // the known names are listed
  o = randomCartPole(out + "_y", 10);
  o.overrides.emplace_back("trainer.nope=1");
  const std::string key = refusal(o, ConfigError(""));
  EXPECT_NE(key.find("nope"), std::string::npos) << key;
  EXPECT_FALSE(fs::exists(out + "_x")) << "a refused session left a run directory";
  fs::remove_all(out);
  fs::remove_all(out + "_x");
  fs::remove_all(out + "_y");
}

TEST(Session, ASnakeUrdfRunsOnTheSwimmerConfigAndOtherMismatchesAreRefused)
{
  const std::string out = tempDir("urdf_env");
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/snake5.urdf";
  o.total_steps = 10;
  o.out = out;
  {
    Session s(o);  // config/ppo_swimmer.yaml says env: swimmer
    EXPECT_EQ(s.spec().env, o.env);
    EXPECT_EQ(s.spec().action_dim, 4);  // five links, four joints
  }
  fs::remove_all(out);
  o.env = "pendulum";
  o.config_path = std::string(SNAKE_RL_SOURCE_DIR) + "/config/ppo_swimmer.yaml";
  EXPECT_THROW(Session{o}, ConfigError);
  fs::remove_all(out);
}

TEST(Trainer, EvaluationInAnEnvWithoutTimeLimitIsCutAtTheCap)
{
  // Pendulum never terminates: without its 200-step limit an evaluation episode would run forever.
  const std::string out = tempDir("no_time_limit");
  SessionOptions o;
  o.algorithm = "random";
  o.env = "pendulum";
  o.total_steps = 50;
  o.overrides = {"env_options.max_episode_steps=0", "trainer.eval_max_episode_steps=300", "trainer.eval_episodes=2"};
  o.out = out;
  Session s(o);
  s.trainer().run();
  const EvalResult r = s.finish();
  ASSERT_EQ(r.lengths.size(), 2u);
  for (uint64_t length : r.lengths)
    EXPECT_EQ(length, 300u);
  EXPECT_EQ(r.cut_episodes, 2u);
  o.overrides = {"trainer.eval_max_episode_steps=0"};
  o.out = out + "_zero";
  EXPECT_THROW(Session{o}, ConfigError);
  fs::remove_all(out);
  fs::remove_all(out + "_zero");
}

TEST(Session, OversizedNetworksAndBuffersAreConfigErrorsNamingTheKey)
{
  // Checked against stated limits before anything is allocated: no std::bad_alloc.
  const std::string out = tempDir("oversized");
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {"ppo", "swimmer", "agent.actor_hidden_sizes=[2000000000,10]"},
      {"ppo", "swimmer", "agent.n_steps=2000000000"},
      {"ppo", "swimmer", "agent.minibatch_size=2000000000"},
      {"ddpg", "pendulum", "agent.buffer_size=9000000000"},
      {"ddpg", "pendulum", "agent.critic_hidden=[64,64,64,64,64,64,64,64,64,64,64,64,64,64,64,64,64]"},
      {"dqn", "cartpole", "agent.hidden_sizes=[100000]"},
      {"dqn", "cartpole", "agent.batch_size=2000000000"}};
  for (const auto& [algorithm, env, set] : cases)
  {
    SessionOptions o;
    o.algorithm = algorithm;
    o.env = env;
    o.total_steps = 10;
    o.out = out;
    o.overrides = {set};
    const std::string key = set.substr(0, set.find('='));
    try
    {
      Session s(o);
      ADD_FAILURE() << set << " was accepted";
    }
    catch (const ConfigError& e)
    {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << set << ": " << e.what();
    }
    fs::remove_all(out);
  }
}

namespace
{
/// A training env whose saved state no in-process env reads, as a RosSwimmerEnv's (a sim's state over ROS).
class ForeignStateEnv : public snake_rl::env::Wrapper
{
public:
  using Wrapper::Wrapper;
  void saveState(snake_rl::BinaryWriter& out) const override
  {
    out.writeTag("test.ForeignState/1");
    inner_->saveState(out);
  }
  void loadState(snake_rl::BinaryReader& in) override
  {
    in.expectTag("test.ForeignState/1");
    inner_->loadState(in);
  }
};
}  // namespace

TEST(Checkpoint, ARunTrainedOnAnotherEnvKindEvaluatesOnTheInProcessEnv)
{
  // Evaluation and deploy need the agent only: the training envs' states are skipped, so a checkpoint of a run
  // trained through sims over ROS evaluates on the in-process swimmer.
  const std::string out = tempDir("foreign_env");
  SessionOptions o;
  o.algorithm = "ppo";
  o.env = "pendulum";
  o.total_steps = 300;
  o.out = out;
  o.overrides = {"agent.n_steps=100", "agent.minibatch_size=50"};
  o.env_factory = [](const snake_rl::train::RunConfig& config, int i) -> snake_rl::env::EnvPtr
  { return std::make_unique<ForeignStateEnv>(snake_rl::train::makeEnv(config, static_cast<uint64_t>(i))); };
  std::string path;
  snake_rl::train::EvalResult trained;
  {
    Session s(o);
    s.trainer().run();
    path = s.saveCheckpoint("foreign");
    s.trainer().setEvalSeed(7);
    trained = s.trainer().evaluate(3);
  }
  const auto trainer = snake_rl::train::loadTrainerForEvaluation(path, "", 7);
  const snake_rl::train::EvalResult again = trainer->evaluate(3);
  EXPECT_EQ(again.returns, trained.returns);  // the same agent, the same evaluation episodes
  // Resuming needs the envs' states: on plain envs that is refused, naming the section.
  SessionOptions resume;
  resume.resume = path;
  resume.out = out + "_resumed";
  try
  {
    Session s(resume);
    ADD_FAILURE() << "a resume on envs that cannot read the saved states was accepted";
  }
  catch (const snake_rl::SerializationError& e)
  {
    EXPECT_NE(std::string(e.what()).find("test.ForeignState/1"), std::string::npos) << e.what();
  }
  fs::remove_all(out);
  fs::remove_all(out + "_resumed");
}

TEST(Trainer, AnExploringEvaluationWorksForEveryAgentWithSeveralTrainingEnvs)
{
  // The ~evaluate service's deterministic: false. PPO with 2 training envs acts on them through act(); an
  // exploring evaluation is predict(obs, true), which leaves their pending step alone.
  for (const std::string algorithm : {"ppo", "ddpg", "dqn", "random"})
  {
    const std::string out = tempDir("explore_eval_" + algorithm);
    SessionOptions o;
    o.algorithm = algorithm;
    o.env = algorithm == "dqn" ? "cartpole" : "pendulum";
    o.total_steps = 300;
    o.seed = 5;
    o.out = out;
    o.overrides = {"trainer.num_envs=2", "trainer.eval_every=0", "trainer.eval_episodes=2"};
    if (algorithm == "ppo")
      o.overrides.insert(o.overrides.end(), {"agent.n_steps=64", "agent.minibatch_size=32"});
    Session s(o);
    s.trainer().run();
    const EvalResult exploring = s.trainer().evaluate(3, false);
    ASSERT_EQ(exploring.returns.size(), 3u) << algorithm;
    EXPECT_FALSE(exploring.interrupted);
    for (double r : exploring.returns)
      EXPECT_TRUE(std::isfinite(r)) << algorithm;
    if (algorithm != "random")
    {
      // Exploring, so not the deterministic policy's returns (its episodes start from the same seeds).
      const EvalResult greedy = s.trainer().evaluate(3, true);
      EXPECT_NE(exploring.returns, greedy.returns) << algorithm;
    }
    fs::remove_all(out);
  }
}
