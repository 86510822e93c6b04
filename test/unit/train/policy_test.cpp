// train::Policy, the deploy loop's ROS-free core: fed the robot's state only, it acts exactly as the evaluation
// of the same checkpoint acts on the env's observations (with and without an observation history, across
// episodes and stops), and it refuses checkpoints and robots it cannot drive.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/train/policy.h"
#include "snake_rl/train/session.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;
using namespace snake_rl::train;
namespace fs = std::filesystem;

namespace
{
std::string trainShort(const std::string& name, const std::string& env, const std::vector<std::string>& sets,
                       const std::string& algorithm = "")
{
  const std::string out = ::testing::TempDir() + "snake_rl_policy_" + name;
  fs::remove_all(out);
  SessionOptions o;
  o.algorithm = !algorithm.empty() ? algorithm : env == "pendulum" ? "ddpg" : "ppo";
  o.env = env;
  o.total_steps = 600;
  o.seed = 5;
  o.out = out;
  o.overrides = sets;
  o.overrides.insert(o.overrides.end(), {"trainer.eval_every=0", "trainer.eval_episodes=1"});
  if (o.algorithm == "ppo")
    o.overrides.insert(o.overrides.end(), {"agent.n_steps=200", "agent.minibatch_size=50"});
  Session s(o);
  s.trainer().run();
  s.finish();
  return out + "/checkpoints/final.ckpt";
}

Eigen::VectorXd stateOf(const double* x, int n)
{
  return Eigen::Map<const Eigen::VectorXd>(x, n);
}
}  // namespace

TEST(Policy, FedTheRobotsStateItActsAsTheEvaluationActsOnTheEnvsObservations)
{
  // PPO without and with a history, and with a critic that saw the (randomized) fluid; the open-loop wave, whose
  // action is a function of the time since the episode started, not of the observation.
  struct Case
  {
    std::string algorithm;
    int history;
    bool privileged;
  };
  for (const auto& [algorithm, history, privileged] :
       {Case{"ppo", 0, false}, Case{"ppo", 2, false}, Case{"ppo", 1, true}, Case{"wave", 0, false}})
  {
    SCOPED_TRACE(algorithm + ", history " + std::to_string(history) + (privileged ? ", privileged fluid" : ""));
    std::vector<std::string> sets = {"env_options.history=" + std::to_string(history),
                                     "env_options.max_episode_steps=40"};
    if (privileged)
      sets.insert(sets.end(),
                  {"env_options.privileged_fluid=true", "env_options.dr_viscosity_min=0.25",
                   "env_options.dr_viscosity_max=4", "env_options.dr_density_min=0.5", "env_options.dr_density_max=2"});
    const std::string ckpt =
        trainShort(algorithm + "_h" + std::to_string(history) + (privileged ? "_p" : ""), "swimmer", sets, algorithm);
    Policy policy(ckpt, 2);
    EXPECT_EQ(policy.spec().algorithm, algorithm);
    EXPECT_EQ(policy.task().name(), "forward");
    // The reference: the checkpoint's agent as an evaluation runs it, on the env stack it trained on.
    const auto trainer = loadTrainerForEvaluation(ckpt, "", 0);
    const RunConfig& run = policy.runConfig();
    const env::EnvPtr reference = makeEnv(run, 11);
    // The robot: the same swimmer (the same fluid draws) without the policy's wrappers, whose state alone the
    // policy sees.
    RunConfig bare = run;
    bare.env_options.history = 0;
    bare.env_options.swimmer.privileged_fluid = false;
    const env::EnvPtr robot_env = makeEnv(bare, 11);
    auto* robot = dynamic_cast<env::Swimmer*>(robot_env.get());
    ASSERT_NE(robot, nullptr);
    const int nq = robot->model()->nq;
    ASSERT_EQ(nq, 5);

    Eigen::VectorXd obs = reference->reset(3);
    robot->reset(3);
    trainer->agent().evaluationEpisodeStart();
    bool episode_start = true;
    int episodes = 0;
    for (int t = 0; t < 100; ++t)
    {
      // Steps 20-29 stopped: both robots get zero effort, and the history remembers it.
      const bool drive = t < 20 || t >= 30;
      const Eigen::VectorXd expected =
          drive ? Eigen::VectorXd(trainer->agent().predict(obs, false)) : Eigen::VectorXd::Zero(2);
      const Eigen::VectorXd& got =
          policy.step(stateOf(robot->data()->qpos, nq), stateOf(robot->data()->qvel, nq), episode_start, drive);
      // The privileged tail is the critic's: the env's holds the fluid, the deployed policy's zeros.
      const Eigen::Index tail = privileged ? 2 : 0;
      ASSERT_EQ(policy.lastObservation().size(), obs.size());
      ASSERT_EQ(policy.lastObservation().head(obs.size() - tail), obs.head(obs.size() - tail)) << "step " << t;
      ASSERT_TRUE(policy.lastObservation().tail(tail).isZero(0.0));
      if (privileged && t == 0)
      {
        ASSERT_FALSE(obs.tail(tail).isZero(0.0));  // a drawn fluid, not the nominal one
      }
      ASSERT_EQ(got, expected) << "step " << t;
      const env::StepResult r = reference->step(expected);
      const env::StepResult rr = robot->step(expected);
      ASSERT_EQ(r.truncated, rr.truncated);
      obs = r.observation;
      episode_start = r.terminated || r.truncated;
      if (episode_start)
      {
        obs = reference->reset();
        robot->reset();
        trainer->agent().evaluationEpisodeStart();
        ++episodes;
      }
    }
    EXPECT_EQ(episodes, 2);  // 40-step episodes: the restart path ran
  }
}

TEST(Policy, RefusesWhatItCannotDrive)
{
  const std::string ckpt = trainShort("refuse", "swimmer", {"env_options.max_episode_steps=40"});
  try
  {
    Policy policy(ckpt, 4);
    FAIL() << "a 2-joint policy took a 4-joint robot";
  }
  catch (const ConfigError& e)
  {
    EXPECT_NE(std::string(e.what()).find("4 actuated joints"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Policy(ckpt, 0), InvalidArgument);
  EXPECT_THROW(Policy(ckpt + ".missing", 2), IoError);
  const std::string pendulum = trainShort("pendulum", "pendulum", {});
  EXPECT_THROW(Policy(pendulum, 1), ConfigError);

  Policy policy(ckpt, 2);
  EXPECT_THROW(policy.step(Eigen::VectorXd::Zero(4), Eigen::VectorXd::Zero(5), true, true), ShapeError);
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(5);
  bad[2] = std::nan("");
  EXPECT_THROW(policy.step(bad, Eigen::VectorXd::Zero(5), true, true), InvalidArgument);
  // A refused state changes nothing: the policy still acts.
  EXPECT_EQ(policy.step(Eigen::VectorXd::Zero(5), Eigen::VectorXd::Zero(5), true, true).size(), 2);
}
