// The tasks: forward stays the default, velocity commands and their low-passed measures, goal targets and
// their reaching, metrics against hand-computed values, seeds, save/load and bad params.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/goal_task.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/env/swimmer_task.h"
#include "snake_rl/env/velocity_task.h"
#include "swimmer_test_util.h"

using namespace snake_rl::env;
using snake_rl::BinaryReader;
using snake_rl::BinaryWriter;
using snake_rl::InvalidArgument;
using snake_rl::env::test::contains;
using snake_rl::env::test::travellingWave;
using snake_rl::env::test::urdfPath;

namespace
{
SwimmerParams velocityParams()
{
  SwimmerParams p;
  p.task = "velocity";
  return p;
}

SwimmerParams goalParams()
{
  SwimmerParams p;
  p.task = "goal";
  return p;
}

/// qpos/qvel of a 2-joint swimmer (nq = nv = 5) at head pose (x, y, yaw), joints straight, moving with world
/// velocity (vx, vy) and yaw rate w.
struct State
{
  std::vector<double> qpos{0, 0, 0, 0, 0};
  std::vector<double> qvel{0, 0, 0, 0, 0};
  State(double x, double y, double yaw, double vx = 0, double vy = 0, double w = 0)
  {
    qpos[0] = x;
    qpos[1] = y;
    qpos[2] = yaw;
    qvel[0] = vx;
    qvel[1] = vy;
    qvel[2] = w;
  }
};
}  // namespace

TEST(Tasks, ForwardIsTheDefaultWithGymsLayout)
{
  const SwimmerParams p;
  EXPECT_EQ(p.task, "forward");
  const TaskPtr task = makeTask(2, p);
  EXPECT_EQ(task->name(), "forward");
  EXPECT_EQ(task->observationSize(), 8);
  EXPECT_EQ(task->commandSize(), 0);
  EXPECT_THROW(task->setCommand(Eigen::Vector2d(0.1, 0.0)), InvalidArgument);
  EXPECT_EQ(taskObservationSize("forward", 2), 8);
  EXPECT_EQ(taskObservationSize("velocity", 2), 11);
  EXPECT_EQ(taskObservationSize("goal", 2), 10);
  EXPECT_EQ(makeTask(4, velocityParams())->observationSize(), taskObservationSize("velocity", 4));
  EXPECT_EQ(makeTask(4, goalParams())->observationSize(), taskObservationSize("goal", 4));
}

TEST(Tasks, ForwardSinCosHeadingIsPeriodicAndKeepsTheRest)
{
  SwimmerParams raw_params;
  SwimmerParams sc_params;
  sc_params.heading_observation = "sincos";
  const TaskPtr raw = makeTask(2, raw_params);
  const TaskPtr sc = makeTask(2, sc_params);
  EXPECT_EQ(sc->observationSize(), 9);
  EXPECT_EQ(taskObservationSize("forward", 2, "sincos"), 9);
  EXPECT_EQ(taskObservationSize("forward", 2, "raw"), 8);

  State s(1.0, -2.0, 0.7, 0.3, 0.1, 0.2);
  s.qpos[3] = 0.4;
  s.qpos[4] = -0.5;
  s.qvel[3] = 1.5;
  s.qvel[4] = -2.5;
  double r[8], c[9];
  raw->observe(s.qpos.data(), s.qvel.data(), r);
  sc->observe(s.qpos.data(), s.qvel.data(), c);
  EXPECT_EQ(r[0], 0.7);  // gym's raw angle
  EXPECT_EQ(c[0], std::cos(0.7));
  EXPECT_EQ(c[1], std::sin(0.7));
  for (int i = 1; i < 8; ++i)
    EXPECT_EQ(c[i + 1], r[i]) << i;

  // A full turn later the raw angle reads 2 pi more; the sincos observation is the same pose's.
  State turned = s;
  turned.qpos[2] += 2.0 * M_PI;
  double r2[8], c2[9];
  raw->observe(turned.qpos.data(), turned.qvel.data(), r2);
  sc->observe(turned.qpos.data(), turned.qvel.data(), c2);
  EXPECT_NEAR(r2[0] - r[0], 2.0 * M_PI, 1e-12);
  for (int i = 0; i < 9; ++i)
    EXPECT_NEAR(c2[i], c[i], 1e-12) << i;

  // The reward does not depend on the layout.
  const Eigen::VectorXd action = Eigen::Vector2d(0.3, -0.7);
  State after = s;
  after.qpos[0] += 0.01;
  EXPECT_EQ(raw->advance(s.qpos.data(), after.qpos.data(), after.qvel.data(), action),
            sc->advance(s.qpos.data(), after.qpos.data(), after.qvel.data(), action));
}

TEST(Tasks, TheBodyObservationIsRotationInvariant)
{
  // The same motion seen at two headings gives the same body observation: the head's own frame.
  double a[7], b[7];
  State s1(0, 0, 0.0, 0.3, 0.1, 0.2);
  const double yaw = 2.0;
  State s2(5, -3, yaw, 0.3 * std::cos(yaw) - 0.1 * std::sin(yaw), 0.3 * std::sin(yaw) + 0.1 * std::cos(yaw), 0.2);
  s1.qpos[3] = s2.qpos[3] = 0.4;
  s1.qvel[4] = s2.qvel[4] = -1.0;
  observeBody(2, s1.qpos.data(), s1.qvel.data(), a);
  observeBody(2, s2.qpos.data(), s2.qvel.data(), b);
  for (int i = 0; i < 7; ++i)
    EXPECT_NEAR(a[i], b[i], 1e-12) << i;
  EXPECT_DOUBLE_EQ(a[0], 0.4);   // joint 1
  EXPECT_DOUBLE_EQ(a[2], 0.3);   // forward speed
  EXPECT_DOUBLE_EQ(a[3], 0.1);   // lateral speed
  EXPECT_DOUBLE_EQ(a[4], 0.2);   // yaw rate
  EXPECT_DOUBLE_EQ(a[6], -1.0);  // joint 2 rate
}

TEST(VelocityTask, CommandsStayInRangeIncludeZeroAndChangeAtTheDrawnTimes)
{
  SwimmerParams p = velocityParams();
  p.cmd_resample_min = p.cmd_resample_max = 2.0;  // 50 control periods of 0.04 s
  p.cmd_zero_probability = 0.3;
  VelocityTask task(2, p);
  const State s(0, 0, 0);
  const Eigen::VectorXd action = Eigen::VectorXd::Zero(2);
  task.seed(3);
  task.reset(s.qpos.data(), s.qvel.data());
  int zeros = 0, changes = 0;
  Eigen::Vector2d last = task.command();
  for (int k = 1; k <= 50 * 200; ++k)
  {
    task.advance(s.qpos.data(), s.qpos.data(), s.qvel.data(), action);
    const Eigen::Vector2d c = task.command();
    if (k % 50 != 0)
    {
      ASSERT_EQ(c, last) << "the command changed at step " << k << ", between draws";
      continue;
    }
    ++changes;
    ASSERT_GE(c[0], p.cmd_speed_min);
    ASSERT_LE(c[0], p.cmd_speed_max);
    ASSERT_GE(c[1], p.cmd_yaw_rate_min);
    ASSERT_LE(c[1], p.cmd_yaw_rate_max);
    if (c.isZero())
      ++zeros;
    last = c;
  }
  EXPECT_EQ(changes, 200);
  EXPECT_GT(zeros, 40);  // 30% of 200 draws, give or take
  EXPECT_LT(zeros, 80);
}

TEST(VelocityTask, MeasuresAreLowPassesAndMetricsTheirErrors)
{
  SwimmerParams p = velocityParams();
  VelocityTask task(2, p);
  task.clearMetrics();
  // Heading +y, moving along it at 0.2 m/s and turning at 0.05 rad/s; commanded 0.1 m/s and 0.
  const State s(1, 2, M_PI / 2, 0.0, 0.2, 0.05);
  task.setCommand(Eigen::Vector2d(0.1, 0.0));
  task.reset(s.qpos.data(), s.qvel.data());
  const double a = 1.0 - std::exp(-0.04 / p.velocity_filter_tau);
  double speed1 = 0, speed = 0, yaw1 = 0, yaw = 0, se = 0, ye = 0, reward = 0, speed_sum = 0, settled_se = 0;
  uint64_t settled = 0;
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(2, 0.5);
  for (int k = 0; k < 500; ++k)
  {
    reward = task.advance(s.qpos.data(), s.qpos.data(), s.qvel.data(), action);
    // Two cascaded exponential filters; the heading stays +y, so the speed is the filtered vy.
    speed1 += a * (0.2 - speed1);
    speed += a * (speed1 - speed);
    yaw1 += a * (0.05 - yaw1);
    yaw += a * (yaw1 - yaw);
    se += (speed - 0.1) * (speed - 0.1);
    speed_sum += speed;
    if ((k + 1) * 0.04 >= p.tracking_settle_time - 1e-9)  // settled: 5 s after the command came
    {
      ++settled;
      settled_se += (speed - 0.1) * (speed - 0.1);
    }
    ye += yaw * yaw;
    ASSERT_NEAR(task.measured()[0], speed, 1e-12);
    ASSERT_NEAR(task.measured()[1], yaw, 1e-12);
  }
  const TaskMetrics& m = task.metrics();
  EXPECT_EQ(m.task, "velocity");
  EXPECT_EQ(m.tracking_steps, 500u);
  EXPECT_NEAR(m.trackingRmseSpeed(), std::sqrt(se / 500), 1e-12);
  EXPECT_NEAR(m.trackingRmseYawRate(), std::sqrt(ye / 500), 1e-12);
  EXPECT_NEAR(m.meanSpeed(), speed_sum / 500, 1e-12);
  EXPECT_EQ(m.settled_steps, 376u);
  EXPECT_EQ(m.settled_steps, settled);
  EXPECT_NEAR(m.settledRmseSpeed(), std::sqrt(settled_se / 376), 1e-12);
  const double expected = p.tracking_weight_speed * std::exp(-std::pow((speed - 0.1) / p.tracking_sigma_speed, 2)) +
                          p.tracking_weight_yaw_rate * std::exp(-std::pow(yaw / p.tracking_sigma_yaw_rate, 2)) -
                          1e-4 * 0.5;
  EXPECT_NEAR(reward, expected, 1e-12);
  // The observation ends with command and measures.
  std::vector<double> obs(task.observationSize());
  task.observe(s.qpos.data(), s.qvel.data(), obs.data());
  EXPECT_DOUBLE_EQ(obs[7], 0.1);
  EXPECT_DOUBLE_EQ(obs[8], 0.0);
  EXPECT_DOUBLE_EQ(obs[9], task.measured()[0]);
  EXPECT_DOUBLE_EQ(obs[10], task.measured()[1]);
}

TEST(VelocityTask, SetCommandClampsToTheTrainedRangeAndStopsTheDraws)
{
  SwimmerParams p = velocityParams();
  p.cmd_resample_min = p.cmd_resample_max = 0.04;
  VelocityTask task(2, p);
  const State s(0, 0, 0);
  EXPECT_TRUE(task.setCommand(Eigen::Vector2d(1.0, -1.0)));
  EXPECT_EQ(task.command(), Eigen::Vector2d(p.cmd_speed_max, p.cmd_yaw_rate_min));
  EXPECT_FALSE(task.setCommand(Eigen::Vector2d(0.1, 0.05)));
  task.reset(s.qpos.data(), s.qvel.data());
  for (int k = 0; k < 20; ++k)
    task.advance(s.qpos.data(), s.qpos.data(), s.qvel.data(), Eigen::VectorXd::Zero(2));
  EXPECT_EQ(task.command(), Eigen::Vector2d(0.1, 0.05));
  EXPECT_THROW(task.setCommand(Eigen::Vector2d(NAN, 0.0)), InvalidArgument);
}

TEST(GoalTask, TargetsLieWithinTheDistanceRangeInEveryDirection)
{
  SwimmerParams p = goalParams();
  GoalTask task(2, p);
  const State s(3, -1, 0.7);
  int left = 0, right = 0;
  for (int k = 0; k < 400; ++k)
  {
    task.reset(s.qpos.data(), s.qvel.data());
    const double d = task.distance(s.qpos.data());
    ASSERT_GE(d, p.goal_distance_min - 1e-12);
    ASSERT_LE(d, p.goal_distance_max + 1e-12);
    (task.command()[0] < 3 ? left : right)++;
  }
  EXPECT_GT(left, 150);
  EXPECT_GT(right, 150);
}

TEST(GoalTask, ObservationIsTheTargetInTheHeadFrame)
{
  GoalTask task(2, goalParams());
  task.setCommand(Eigen::Vector2d(1, 3));
  const State s(1, 1, M_PI / 2);  // heading +y: the target lies straight ahead, 2 m away
  std::vector<double> obs(task.observationSize());
  task.observe(s.qpos.data(), s.qvel.data(), obs.data());
  EXPECT_NEAR(obs[7], 1.0, 1e-12);
  EXPECT_NEAR(obs[8], 0.0, 1e-12);
  EXPECT_NEAR(obs[9], 2.0, 1e-12);
  const State t(1, 1, M_PI);  // heading -x: the target is to the right
  task.observe(t.qpos.data(), t.qvel.data(), obs.data());
  EXPECT_NEAR(obs[7], 0.0, 1e-12);
  EXPECT_NEAR(obs[8], -1.0, 1e-12);
}

TEST(GoalTask, TheObservedDistanceSaturatesAtItsCapAndTheBearingStays)
{
  SwimmerParams p = goalParams();
  p.goal_observe_distance_max = 6.0;
  GoalTask task(2, p);
  const State s(0, 0, 0);
  std::vector<double> obs(task.observationSize());
  task.setCommand(Eigen::Vector2d(0, 4));  // inside the cap: the distance as it is
  task.observe(s.qpos.data(), s.qvel.data(), obs.data());
  EXPECT_NEAR(obs[9], 4.0, 1e-12);
  task.setCommand(Eigen::Vector2d(-9, 12));  // 15 m away: observed as 6 m, in the true direction
  task.observe(s.qpos.data(), s.qvel.data(), obs.data());
  EXPECT_NEAR(obs[7], -0.6, 1e-12);
  EXPECT_NEAR(obs[8], 0.8, 1e-12);
  EXPECT_NEAR(obs[9], 6.0, 1e-12);
  EXPECT_NEAR(task.distance(s.qpos.data()), 15.0, 1e-12);  // the reward and "reached" use the true distance
  p.goal_observe_distance_max = 0.0;                       // no cap
  GoalTask uncapped(2, p);
  uncapped.setCommand(Eigen::Vector2d(-9, 12));
  uncapped.observe(s.qpos.data(), s.qvel.data(), obs.data());
  EXPECT_NEAR(obs[9], 15.0, 1e-12);
}

TEST(GoalTask, TheClockRunsFromTheEpisodesStartAtItsRate)
{
  SwimmerParams p = goalParams();
  p.goal_phase_hz = 0.5;  // a turn every 2 s: 50 control periods of 0.04 s
  GoalTask task(2, p);
  ASSERT_EQ(task.observationSize(), GoalTask::observationSizeFor(2) + 2);
  EXPECT_EQ(taskObservationSize("goal", 2, "raw", true), task.observationSize());
  task.seed(3);
  const State s(0, 0, 0);
  std::vector<double> obs(task.observationSize());
  std::vector<double> without(GoalTask::observationSizeFor(2));
  GoalTask plain(2, goalParams());
  plain.seed(3);
  const Eigen::VectorXd action = Eigen::VectorXd::Zero(2);
  for (int round = 0; round < 2; ++round)  // a reset restarts the clock
  {
    task.reset(s.qpos.data(), s.qvel.data());
    plain.reset(s.qpos.data(), s.qvel.data());
    for (int k = 0; k <= 60; ++k)
    {
      task.observe(s.qpos.data(), s.qvel.data(), obs.data());
      const double phase = 2 * M_PI * 0.5 * 0.04 * k;
      ASSERT_NEAR(obs[10], std::cos(phase), 1e-9) << "step " << k;
      ASSERT_NEAR(obs[11], std::sin(phase), 1e-9) << "step " << k;
      // The rest of the observation is the plain task's, entry for entry.
      plain.observe(s.qpos.data(), s.qvel.data(), without.data());
      for (size_t i = 0; i < without.size(); ++i)
        ASSERT_EQ(obs[i], without[i]) << "entry " << i;
      task.advance(s.qpos.data(), s.qpos.data(), s.qvel.data(), action);
      plain.advance(s.qpos.data(), s.qpos.data(), s.qvel.data(), action);
    }
  }
}

TEST(GoalTask, ReachingPaysTheBonusCountsTheTimeAndDrawsTheNext)
{
  SwimmerParams p = goalParams();
  GoalTask task(2, p);
  task.seed(1);
  task.clearMetrics();
  State s(0, 0, 0);
  task.reset(s.qpos.data(), s.qvel.data());
  const Eigen::Vector2d target = task.command();
  EXPECT_EQ(task.metrics().goals_given, 1u);
  // Walk straight to the target in 0.1 m steps.
  const Eigen::VectorXd action = Eigen::VectorXd::Zero(2);
  const double d0 = target.norm();
  int steps = 0;
  double reward = 0;
  for (;;)
  {
    State next = s;
    const Eigen::Vector2d dir = (target - Eigen::Vector2d(s.qpos[0], s.qpos[1])).normalized();
    next.qpos[0] += 0.1 * dir[0];
    next.qpos[1] += 0.1 * dir[1];
    reward = task.advance(s.qpos.data(), next.qpos.data(), next.qvel.data(), action);
    s = next;
    ++steps;
    if (task.metrics().goals_reached > 0)
      break;
    ASSERT_NEAR(reward, 0.1 / 0.04, 1e-9) << "progress reward at step " << steps;
    ASSERT_LT(steps, 1000);
  }
  EXPECT_EQ(steps, static_cast<int>(std::ceil((d0 - p.goal_radius) / 0.1 - 1e-9)));
  EXPECT_NEAR(reward, 0.1 / 0.04 + p.goal_bonus, 1e-9);
  EXPECT_NEAR(task.metrics().time_to_goal_sum, steps * 0.04, 1e-9);
  EXPECT_EQ(task.metrics().goals_given, 2u);
  EXPECT_NE(task.command(), target);
  const double d = task.distance(s.qpos.data());
  EXPECT_GE(d, p.goal_distance_min - 1e-12);
  EXPECT_LE(d, p.goal_distance_max + 1e-12);
  EXPECT_FALSE(task.terminated());
  EXPECT_DOUBLE_EQ(task.metrics().successRate(), 0.5);
}

TEST(GoalTask, GoalCountEndsTheEpisodeAndAnOperatorsTargetPaysOnce)
{
  SwimmerParams p = goalParams();
  p.goal_count = 1;
  GoalTask task(2, p);
  const State far(0, 0, 0);
  task.setCommand(Eigen::Vector2d(0.3, 0));  // within the radius of the next state
  task.reset(far.qpos.data(), far.qvel.data());
  const State near(0.1, 0, 0);
  const Eigen::VectorXd action = Eigen::VectorXd::Zero(2);
  const double r = task.advance(far.qpos.data(), near.qpos.data(), near.qvel.data(), action);
  EXPECT_NEAR(r, 0.1 / 0.04 + p.goal_bonus, 1e-9);
  EXPECT_TRUE(task.terminated());
  EXPECT_TRUE(task.reached());
  EXPECT_EQ(task.command(), Eigen::Vector2d(0.3, 0));  // an operator's target: no new draw
  EXPECT_DOUBLE_EQ(task.advance(near.qpos.data(), far.qpos.data(), far.qvel.data(), action), 0.0);
  task.setCommand(Eigen::Vector2d(5, 5));
  EXPECT_FALSE(task.reached());
  EXPECT_FALSE(task.terminated());
}

TEST(Tasks, SameSeedSameCommandsAndTheResetNoiseOfTheForwardTask)
{
  for (const SwimmerParams& p : {velocityParams(), goalParams()})
  {
    Swimmer a(urdfPath("swimmer3"), p), b(urdfPath("swimmer3"), p), forward(urdfPath("swimmer3"));
    a.reset(17);
    b.reset(17);
    forward.reset(17);
    EXPECT_EQ(a.task().command(), b.task().command()) << p.task;
    // The task draws from its own stream: the body starts exactly where the forward task's does.
    for (int i = 0; i < a.model()->nq; ++i)
      EXPECT_EQ(a.data()->qpos[i], forward.data()->qpos[i]) << p.task << " qpos " << i;
    a.reset(18);
    EXPECT_NE(a.task().command(), b.task().command()) << p.task;
  }
}

TEST(Tasks, SaveLoadMidEpisodeContinuesBitForBit)
{
  SwimmerParams goal_clock = goalParams();
  goal_clock.goal_phase_hz = 0.7;
  for (SwimmerParams p : {velocityParams(), goalParams(), goal_clock})
  {
    p.cmd_resample_min = 0.5;  // several command changes within the steps below
    p.cmd_resample_max = 1.5;
    p.goal_distance_min = 0.6;  // targets close enough to be reached by a wave now and then
    p.goal_distance_max = 1.0;
    p.goal_radius = 0.8;
    Swimmer env(urdfPath("swimmer3"), p);
    env.reset(5);
    for (int k = 0; k < 150; ++k)
      env.step(travellingWave(2, k, 0.04));
    BinaryWriter w;
    env.saveState(w);
    std::vector<StepResult> expected;
    for (int k = 150; k < 600; ++k)
      expected.push_back(env.step(travellingWave(2, k, 0.04)));
    const Eigen::VectorXd expected_reset = env.reset();

    Swimmer other(urdfPath("swimmer3"), p);
    other.reset(99);
    BinaryReader r(w.buffer(), "swimmer state");
    other.loadState(r);
    EXPECT_TRUE(r.atEnd()) << p.task;
    for (int k = 150; k < 600; ++k)
    {
      const StepResult got = other.step(travellingWave(2, k, 0.04));
      ASSERT_EQ(got.observation, expected[k - 150].observation) << p.task << " step " << k;
      ASSERT_EQ(got.reward, expected[k - 150].reward) << p.task << " step " << k;
    }
    EXPECT_EQ(other.reset(), expected_reset) << p.task;
  }
}

TEST(Tasks, AStateOfAnotherTaskIsRefused)
{
  Swimmer velocity(urdfPath("swimmer3"), velocityParams());
  Swimmer goal(urdfPath("swimmer3"), goalParams());
  BinaryWriter w;
  velocity.saveState(w);
  BinaryReader r(w.buffer(), "velocity state");
  EXPECT_THROW(goal.loadState(r), snake_rl::SerializationError);
}

TEST(Tasks, BadParamsNameTheField)
{
  const auto expect_field = [](const SwimmerParams& p, const std::string& field)
  {
    try
    {
      Swimmer env(urdfPath("swimmer3"), p);
      ADD_FAILURE() << field << " was accepted";
    }
    catch (const InvalidArgument& e)
    {
      EXPECT_TRUE(contains(e.what(), field)) << e.what();
    }
  };
  SwimmerParams p;
  p.task = "circle";
  expect_field(p, "task");
  p = SwimmerParams();
  p.heading_observation = "degrees";
  expect_field(p, "heading_observation");
  p = velocityParams();
  p.cmd_speed_min = 0.5;
  expect_field(p, "cmd_speed_min");
  p = velocityParams();
  p.cmd_yaw_rate_min = 0.5;
  expect_field(p, "cmd_yaw_rate_min");
  p = velocityParams();
  p.cmd_zero_probability = 1.5;
  expect_field(p, "cmd_zero_probability");
  p = velocityParams();
  p.velocity_filter_tau = 0;
  expect_field(p, "velocity_filter_tau");
  p = goalParams();
  p.goal_radius = -1;
  expect_field(p, "goal_radius");
  p = goalParams();
  p.goal_distance_max = 1.0;
  expect_field(p, "goal_distance_min");
  p = goalParams();
  p.goal_count = -2;
  expect_field(p, "goal_count");
  p = goalParams();
  p.goal_observe_distance_max = -1;
  expect_field(p, "goal_observe_distance_max");
  p = goalParams();
  p.goal_phase_hz = -0.5;
  expect_field(p, "goal_phase_hz");
  p.goal_phase_hz = 7.0;  // more than a quarter turn per 0.04 s period
  expect_field(p, "goal_phase_hz");
}

TEST(Tasks, AStepsObservationShowsTheTasksStateAfterTheStep)
{
  // The observation a step returns is what observe() gives afterwards: the updated filters, the new target.
  for (const SwimmerParams& p : {velocityParams(), goalParams()})
  {
    Swimmer env(urdfPath("swimmer3"), p);
    env.reset(4);
    for (int k = 0; k < 50; ++k)
    {
      const StepResult r = env.step(travellingWave(2, k, 0.04));
      const Eigen::Map<const Eigen::VectorXd> qpos(env.data()->qpos, env.model()->nq);
      const Eigen::Map<const Eigen::VectorXd> qvel(env.data()->qvel, env.model()->nv);
      ASSERT_EQ(r.observation, env.task().observation(qpos, qvel)) << p.task << " step " << k;
    }
  }
}
