// The Swimmer env: gym's reward and observation, episodes, determinism, save/load, snakes, bad actions and
// divergence.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer.h"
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
/// A control sequence that exercises everything: a wave, a stretch pushing both joints into their limits
/// (the constraint solver and its warm start), and out-of-range values MuJoCo must clamp.
Eigen::VectorXd testAction(int nu, int k)
{
  if (k % 100 >= 60 && k % 100 < 80)
    return Eigen::VectorXd::Constant(nu, k % 200 < 100 ? 1.5 : -1.5);
  return travellingWave(nu, k, 0.04, 1.0, 0.7, 0.9);
}

/// Head x after `steps` steps of the travelling wave (f 0.5 Hz, phase lag 1 rad) from reset(seed).
double waveDistance(Swimmer& env, uint64_t seed, int steps, double amplitude)
{
  env.reset(seed);
  const double x0 = env.basePose().x();
  for (int k = 0; k < steps; ++k)
    env.step(travellingWave(env.numJoints(), k, env.controlPeriod(), amplitude, 0.5, 1.0));
  return env.basePose().x() - x0;
}

void expectBitEqual(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const std::string& what)
{
  ASSERT_EQ(a.size(), b.size()) << what;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    ASSERT_EQ(a[i], b[i]) << what << " at index " << i;
}
}  // namespace

TEST(Swimmer, SpacesAndAccessorsDescribeTheThreeLinkSwimmer)
{
  Swimmer env(urdfPath("swimmer3"));
  EXPECT_EQ(env.observationSpace().dim(), 8);
  EXPECT_EQ(env.actionSpace().dim(), 2);
  EXPECT_EQ(env.actionSpace().low, Eigen::VectorXd::Constant(2, -1.0));
  EXPECT_EQ(env.actionSpace().high, Eigen::VectorXd::Constant(2, 1.0));
  EXPECT_EQ(env.jointNames(), (std::vector<std::string>{"joint_1", "joint_2"}));
  EXPECT_EQ(env.jointLower(), Eigen::VectorXd::Constant(2, -1.7453292519943295));
  EXPECT_EQ(env.jointUpper(), Eigen::VectorXd::Constant(2, 1.7453292519943295));
  EXPECT_EQ(env.headBodyId(), 1);
  EXPECT_DOUBLE_EQ(env.controlPeriod(), 0.04);
  EXPECT_EQ(env.model()->nu, 2);
  env.reset(1);
  for (int k = 0; k < 10; ++k)
    env.step(Eigen::VectorXd::Zero(2));
  EXPECT_NEAR(env.simTime(), 0.4, 1e-12);
  EXPECT_EQ(env.stepCount(), 10);
}

TEST(Swimmer, RewardIsForwardVelocityMinusControlCostOfTheGivenAction)
{
  Swimmer env(urdfPath("swimmer3"));
  env.reset(3);
  for (int k = 0; k < 20; ++k)
    env.step(travellingWave(2, k, 0.04));
  // Out of range on purpose: MuJoCo clamps ctrl, the cost uses the action as given (gym).
  const Eigen::VectorXd action = (Eigen::VectorXd(2) << 2.0, -3.0).finished();
  const double x_before = env.data()->qpos[0];
  const StepResult r = env.step(action);
  const double x_after = env.data()->qpos[0];
  ASSERT_NE(x_after, x_before);
  EXPECT_DOUBLE_EQ(r.reward, (x_after - x_before) / 0.04 - 1e-4 * (4.0 + 9.0));
  EXPECT_EQ(env.appliedEffort(), (Eigen::VectorXd(2) << 150.0, -150.0).finished());
  EXPECT_FALSE(r.terminated);
}

TEST(Swimmer, ObservationIsQposWithoutXYThenQvel)
{
  Swimmer env(urdfPath("swimmer3"));
  const Eigen::VectorXd first = env.reset(4);
  ASSERT_EQ(first.size(), 8);
  StepResult r;
  for (int k = 0; k < 30; ++k)
    r = env.step(travellingWave(2, k, 0.04));
  const mjData* d = env.data();
  const double expected[8] = {d->qpos[2], d->qpos[3], d->qpos[4], d->qvel[0],
                              d->qvel[1], d->qvel[2], d->qvel[3], d->qvel[4]};
  ASSERT_EQ(r.observation.size(), 8);
  for (int i = 0; i < 8; ++i)
    EXPECT_EQ(r.observation[i], expected[i]) << "index " << i;
  EXPECT_EQ(env.jointPositions(), r.observation.segment(1, 2));
  EXPECT_EQ(env.jointVelocities(), r.observation.segment(6, 2));
}

TEST(Swimmer, TravellingWaveSwimsForwardAndZeroActionDoesNot)
{
  Swimmer env(urdfPath("swimmer3"));
  // Measured: 5.93 m in 1000 steps from reset(0) (4.1..6.2 over seeds 0..9); a zero action drifts at most
  // 1.15 m on the reset velocity noise alone.
  const double forward = waveDistance(env, 0, 1000, 1.0);
  EXPECT_GT(forward, 4.0);
  const double drift = waveDistance(env, 0, 1000, 0.0);
  EXPECT_LT(std::abs(drift), 1.5);

  SwimmerParams quiet;
  quiet.reset_noise_scale = 0.0;
  Swimmer at_rest(urdfPath("swimmer3"), quiet);
  EXPECT_EQ(waveDistance(at_rest, 0, 200, 0.0), 0.0) << "no noise, no action: nothing moves";
}

TEST(Swimmer, TruncatesExactlyAtStep1000WithoutTerminating)
{
  Swimmer env(urdfPath("swimmer3"));
  env.reset(0);
  for (int k = 1; k <= 1000; ++k)
  {
    const StepResult r = env.step(travellingWave(2, k, 0.04));
    ASSERT_FALSE(r.terminated);
    ASSERT_EQ(r.truncated, k == 1000) << "step " << k;
  }
  env.reset();
  EXPECT_FALSE(env.step(Eigen::VectorXd::Zero(2)).truncated);
  EXPECT_EQ(env.stepCount(), 1);
}

TEST(Swimmer, ResetNoiseStaysWithinScale)
{
  Swimmer env(urdfPath("swimmer3"));
  double largest = 0.0;
  for (uint64_t seed = 0; seed < 20; ++seed)
  {
    env.reset(seed);
    const mjData* d = env.data();
    for (int i = 0; i < env.model()->nq; ++i)
    {
      const double noise = d->qpos[i] - env.model()->qpos0[i];
      ASSERT_LT(std::abs(noise), 0.1);
      largest = std::max(largest, std::abs(noise));
    }
    for (int i = 0; i < env.model()->nv; ++i)
    {
      ASSERT_LT(std::abs(d->qvel[i]), 0.1);
      largest = std::max(largest, std::abs(d->qvel[i]));
    }
    EXPECT_EQ(d->time, 0.0);
  }
  EXPECT_GT(largest, 0.09) << "the noise should fill its range";
}

TEST(Swimmer, SameSeedSameTrajectoryBitForBitAndDifferentSeedsDiffer)
{
  Swimmer a(urdfPath("swimmer3"));
  Swimmer b(urdfPath("swimmer3"));
  expectBitEqual(a.reset(11), b.reset(11), "reset");
  for (int k = 0; k < 200; ++k)
  {
    const StepResult ra = a.step(testAction(2, k));
    const StepResult rb = b.step(testAction(2, k));
    expectBitEqual(ra.observation, rb.observation, "step " + std::to_string(k));
    ASSERT_EQ(ra.reward, rb.reward);
  }
  // reset() without a seed continues the stream, identically in both.
  expectBitEqual(a.reset(), b.reset(), "unseeded reset");
  EXPECT_NE(a.reset(11), b.reset(12));
}

TEST(Swimmer, SaveLoadMidEpisodeContinuesBitForBit)
{
  Swimmer env(urdfPath("swimmer3"));
  env.reset(5);
  for (int k = 0; k < 80; ++k)
    env.step(testAction(2, k));
  // Saved while the actions push the joints into their limits: the constraint solver is active.
  EXPECT_GT(env.data()->nefc, 0);
  BinaryWriter w;
  env.saveState(w);

  std::vector<StepResult> expected;
  for (int k = 80; k < 300; ++k)
    expected.push_back(env.step(testAction(2, k)));
  const Eigen::VectorXd expected_reset = env.reset();

  // Another env, elsewhere in its own episode, picks up the saved one.
  Swimmer other(urdfPath("swimmer3"));
  other.reset(99);
  other.step(Eigen::VectorXd::Ones(2));
  BinaryReader r(w.buffer(), "swimmer state");
  other.loadState(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_EQ(other.stepCount(), 80);
  for (int k = 80; k < 300; ++k)
  {
    const StepResult got = other.step(testAction(2, k));
    expectBitEqual(got.observation, expected[k - 80].observation, "step " + std::to_string(k));
    ASSERT_EQ(got.reward, expected[k - 80].reward) << "step " << k;
  }
  expectBitEqual(other.reset(), expected_reset, "reset after load (RNG restored)");
}

TEST(Swimmer, LoadingAnotherModelsStateThrows)
{
  Swimmer snake(urdfPath("snake6"));
  BinaryWriter w;
  snake.saveState(w);
  Swimmer swimmer(urdfPath("swimmer3"));
  BinaryReader r(w.buffer(), "snake6 state");
  EXPECT_THROW(swimmer.loadState(r), snake_rl::SerializationError);
  const std::string cut = w.buffer().substr(0, w.buffer().size() / 2);
  Swimmer snake2(urdfPath("snake6"));
  BinaryReader rc(cut, "cut");
  EXPECT_THROW(snake2.loadState(rc), snake_rl::SerializationError);
}

TEST(Swimmer, SnakesHaveOneActuatorPerJointAndSwimForward)
{
  for (int n : {5, 6})
  {
    Swimmer env(urdfPath("snake" + std::to_string(n)));
    EXPECT_EQ(env.actionSpace().dim(), n - 1);
    EXPECT_EQ(env.observationSpace().dim(), 2 * n + 2);
    EXPECT_EQ(env.reset(0).size(), 2 * n + 2);
    EXPECT_EQ(static_cast<int>(env.jointNames().size()), n - 1);
    // Measured from reset(0): snake5 7.24 m, snake6 6.29 m (above 6.2 over seeds 0..9).
    EXPECT_GT(waveDistance(env, 0, 1000, 1.0), 4.0) << "snake" << n;
  }
}

TEST(Swimmer, BadActionsThrowNamingTheIndexAndChangeNothing)
{
  Swimmer env(urdfPath("swimmer3"));
  env.reset(0);
  env.step(Eigen::VectorXd::Zero(2));
  const double time = env.simTime();
  auto message = [&](const Eigen::VectorXd& a) -> std::string
  {
    try
    {
      env.step(a);
    }
    catch (const InvalidArgument& e)
    {
      return e.what();
    }
    return "";
  };
  const std::string wrong_size = message(Eigen::VectorXd::Zero(3));
  EXPECT_TRUE(contains(wrong_size, "3 entries")) << wrong_size;
  EXPECT_TRUE(contains(wrong_size, "expected 2")) << wrong_size;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::string with_nan = message((Eigen::VectorXd(2) << 0.0, nan).finished());
  EXPECT_TRUE(contains(with_nan, "action[1]")) << with_nan;
  EXPECT_TRUE(contains(with_nan, "NaN")) << with_nan;
  const std::string with_inf = message((Eigen::VectorXd(2) << -inf, 0.0).finished());
  EXPECT_TRUE(contains(with_inf, "action[0]")) << with_inf;
  EXPECT_TRUE(contains(with_inf, "Inf")) << with_inf;
  EXPECT_EQ(env.simTime(), time);
  EXPECT_EQ(env.stepCount(), 1);
}

TEST(Swimmer, DivergenceTruncatesIsCountedAndResetRecovers)
{
  SwimmerParams params;
  params.gear = 1e6;  // 10^6 N m on 36 kg links: qacc beyond MuJoCo's 1e10 bound in the first step
  Swimmer env(urdfPath("swimmer3"), params);
  env.reset(0);
  const StepResult r = env.step(Eigen::VectorXd::Ones(2));
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_TRUE(r.observation.allFinite());
  EXPECT_EQ(env.divergences(), 1);

  // A fresh episode with bounded torques runs normally.
  env.reset(1);
  for (int k = 0; k < 50; ++k)
  {
    const StepResult ok = env.step(Eigen::VectorXd::Constant(2, 1e-9));
    ASSERT_FALSE(ok.truncated) << "step " << k;
    ASSERT_TRUE(ok.observation.allFinite());
  }
  EXPECT_EQ(env.divergences(), 1);
  EXPECT_TRUE(env.step(Eigen::VectorXd::Ones(2)).truncated);
  EXPECT_EQ(env.divergences(), 2);
}

TEST(Swimmer, SetFluidTakesEffectAtRunTime)
{
  // Without fluid nothing pushes on the snake, so its centre of mass stays put however it wriggles (up to
  // RK4's error at dt 0.01: measured 0.023 m after 300 steps); in the fluid the same gait carries it metres.
  SwimmerParams quiet;
  quiet.reset_noise_scale = 0.0;
  Swimmer env(urdfPath("swimmer3"), quiet);
  const mjModel* m = env.model();
  auto com_x = [&]
  {
    // subtree_com in env.data() is one substep old; recompute it for the current qpos.
    mjData* d = mj_makeData(m);
    std::copy(env.data()->qpos, env.data()->qpos + m->nq, d->qpos);
    mj_forward(m, d);
    const double x = d->subtree_com[3 * env.headBodyId()];
    mj_deleteData(d);
    return x;
  };
  env.setFluid(0.0, 0.0);
  EXPECT_EQ(m->opt.viscosity, 0.0);
  EXPECT_EQ(m->opt.density, 0.0);
  env.reset(0);
  for (int k = 0; k < 300; ++k)
    env.step(travellingWave(2, k, 0.04));
  EXPECT_GT(std::abs(env.basePose().x()), 0.05) << "the head does move";
  EXPECT_LT(std::abs(com_x()), 0.05);

  env.setFluid(0.1, 4000.0);
  env.reset(0);
  for (int k = 0; k < 300; ++k)
    env.step(travellingWave(2, k, 0.04));
  EXPECT_GT(com_x(), 1.0);
  EXPECT_THROW(env.setFluid(-1.0, 4000.0), InvalidArgument);
  EXPECT_EQ(m->opt.density, 4000.0) << "a rejected setFluid changes nothing";
}

TEST(Swimmer, BadParamsNameTheField)
{
  SwimmerParams p;
  p.frame_skip = 0;
  try
  {
    Swimmer env(urdfPath("swimmer3"), p);
    FAIL() << "no throw";
  }
  catch (const InvalidArgument& e)
  {
    EXPECT_TRUE(contains(e.what(), "frame_skip")) << e.what();
  }
  EXPECT_THROW(Swimmer env(urdfPath("no_such_robot")), snake_rl::ModelError);
}
