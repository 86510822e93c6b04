// The steered-wave baseline of the command tasks: its gait reads the task's command, its search learns to
// follow it, its checkpoint continues exactly, and it refuses what it cannot drive.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/rl/steer_wave_agent.h"
#include "snake_rl/train/trainer.h"

using namespace snake_rl;

namespace
{
std::string swimmerUrdf()
{
  return std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/swimmer3.urdf";
}

env::SwimmerParams taskParams(const std::string& task)
{
  env::SwimmerParams p;
  p.task = task;
  return p;
}
}  // namespace

TEST(SteerWaveAgent, GaitScalesWithTheCommandedSpeedAndSteersWithTheYawRateOrBearing)
{
  env::Swimmer sw(swimmerUrdf(), taskParams("velocity"));
  rl::SteerWaveAgent agent(rl::SteerWaveConfig{}, "velocity", sw.observationSpace(), sw.actionSpace(), 1);
  rl::SteerWaveAgent::Params p;
  p << 0.2, 2.0, 0.5, 1.0, 3.0;  // A0, A1, f, phi, k
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(11);
  obs[7] = 0.1;                                      // commanded speed
  obs[8] = -0.1;                                     // commanded yaw rate
  const Eigen::VectorXd a = agent.gait(p, obs, 10);  // t = 0.4 s
  const double amplitude = 0.2 + 2.0 * 0.1;
  // Near, not equal: -0.3 + 0.4 sin(..) cancels to 0.08, so a compiler's other rounding of the same formula
  // (clang's, measured: 5 ulps) shows up relative to the result.
  EXPECT_NEAR(a[0], -0.3 + amplitude * std::sin(2 * M_PI * 0.5 * 0.4), 1e-12);
  EXPECT_NEAR(a[1], -0.3 + amplitude * std::sin(2 * M_PI * 0.5 * 0.4 - 1.0), 1e-12);

  env::Swimmer goal(swimmerUrdf(), taskParams("goal"));
  rl::SteerWaveAgent g(rl::SteerWaveConfig{}, "goal", goal.observationSpace(), goal.actionSpace(), 1);
  Eigen::VectorXd gobs = Eigen::VectorXd::Zero(10);
  gobs[7] = 0.0;  // the target straight to the left: bearing +pi/2
  gobs[8] = 1.0;
  p[4] = 0.5;
  EXPECT_NEAR(g.gait(p, gobs, 0)[0], std::clamp(0.5 * M_PI / 2, -1.0, 1.0), 1e-12);

  // With the goal task's clock (two more entries) the wave steers the same: it keeps its own clock.
  env::SwimmerParams clock_params = taskParams("goal");
  clock_params.goal_phase_hz = 0.7;
  env::Swimmer clocked(swimmerUrdf(), clock_params);
  ASSERT_EQ(clocked.observationSpace().dim(), 12);
  rl::SteerWaveAgent gc(rl::SteerWaveConfig{}, "goal", clocked.observationSpace(), clocked.actionSpace(), 1);
  Eigen::VectorXd cobs = Eigen::VectorXd::Zero(12);
  cobs.head(10) = gobs;
  cobs[10] = -0.3;
  cobs[11] = 0.9;
  EXPECT_EQ(gc.gait(p, cobs, 0), g.gait(p, gobs, 0));
  // And it acts on that observation (act() once refused every size but the clock-free one).
  EXPECT_EQ(gc.predict(cobs, false), g.predict(gobs, false));
  EXPECT_THROW(gc.predict(gobs, false), ShapeError);
}

TEST(SteerWaveAgent, SearchLearnsToFollowTheCommandedSpeed)
{
  env::SwimmerParams params = taskParams("velocity");
  params.max_episode_steps = 500;
  params.cmd_yaw_rate_min = params.cmd_yaw_rate_max = 0.0;  // speed only, to keep the search short
  params.tracking_weight_yaw_rate = 0.0;
  train::TrainerConfig tc;
  tc.total_steps = 10 * 24 * 500;  // 10 generations of 24 episodes
  tc.eval_every = 0;
  env::Swimmer probe(swimmerUrdf(), params);
  auto agent = std::make_unique<rl::SteerWaveAgent>(rl::SteerWaveConfig{}, "velocity", probe.observationSpace(),
                                                    probe.actionSpace(), 3);
  train::Trainer t(std::make_unique<env::Swimmer>(swimmerUrdf(), params),
                   std::make_unique<env::Swimmer>(swimmerUrdf(), params), std::move(agent), tc, 3, 1000);
  const train::EvalResult start = t.evaluate(5);
  t.run();
  const train::EvalResult end = t.evaluate(5);
  const env::TaskMetrics& before = start.task;
  const env::TaskMetrics& after = end.task;
  EXPECT_GT(end.mean_return, start.mean_return);
  // The mean-of-the-box gait the search starts from tracks badly; ten generations must improve on it (an
  // open-loop wave tracks poorly at best: measured 0.140 -> 0.124 m/s here, see docs/RESULTS.md).
  EXPECT_LT(after.trackingRmseSpeed(), before.trackingRmseSpeed())
      << "best " << dynamic_cast<rl::SteerWaveAgent&>(t.agent()).best().transpose();
  std::printf("steer_wave speed-only search: return %.1f -> %.1f, tracking RMSE %.4f -> %.4f m/s\n", start.mean_return,
              end.mean_return, before.trackingRmseSpeed(), after.trackingRmseSpeed());
}

TEST(SteerWaveAgent, SaveLoadContinuesTheSearchExactly)
{
  env::Swimmer sw(swimmerUrdf(), taskParams("velocity"));
  rl::SteerWaveConfig cfg;
  cfg.population = 4;
  cfg.elites = 2;
  rl::SteerWaveAgent a(cfg, "velocity", sw.observationSpace(), sw.actionSpace(), 9);
  rl::SteerWaveAgent b(cfg, "velocity", sw.observationSpace(), sw.actionSpace(), 1);
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(11);
  obs[7] = 0.1;
  auto episode = [&](rl::SteerWaveAgent& agent, int n)
  {
    for (int e = 0; e < n; ++e)
    {
      agent.episodeStart(0);
      for (int k = 0; k < 5; ++k)
      {
        const auto act = agent.act(obs);
        agent.observe(rl::singleEnvStep(obs, act, act.sum(), obs, false, k == 4));
      }
    }
  };
  episode(a, 6);
  BinaryWriter w;
  a.save(w, {});
  BinaryReader r(w.buffer(), "test");
  b.load(r);
  episode(a, 7);
  episode(b, 7);
  EXPECT_EQ(a.best(), b.best());
  EXPECT_EQ(a.act(obs), b.act(obs));
  // A goal agent does not take a velocity agent's state.
  env::Swimmer goal(swimmerUrdf(), taskParams("goal"));
  rl::SteerWaveAgent g(cfg, "goal", goal.observationSpace(), goal.actionSpace(), 1);
  BinaryReader r2(w.buffer(), "test");
  EXPECT_THROW(g.load(r2), SerializationError);
}

TEST(SteerWaveAgent, RefusesTheForwardTaskOtherObservationsAndBadConfigs)
{
  env::Swimmer forward(swimmerUrdf());
  EXPECT_THROW(
      rl::SteerWaveAgent(rl::SteerWaveConfig{}, "forward", forward.observationSpace(), forward.actionSpace(), 1),
      InvalidArgument);
  EXPECT_THROW(
      rl::SteerWaveAgent(rl::SteerWaveConfig{}, "velocity", forward.observationSpace(), forward.actionSpace(), 1),
      InvalidArgument);
  rl::SteerWaveConfig cfg;
  cfg.steer_gain_low = 1;
  cfg.steer_gain_high = -1;
  EXPECT_THROW(cfg.validate(), ConfigError);
}
