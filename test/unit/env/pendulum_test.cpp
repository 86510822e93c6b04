// Pendulum (v1 step order) against gym's equations: single steps with torque and speed clipping,
// angle_normalize, the 200-step limit, reset distribution, seeding, save/load and action checks.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/env/time_limit.h"
#include "test_helpers.h"

using namespace snake_rl;
using namespace snake_rl::env;
using namespace snake_rl::env::test;

namespace
{
struct Transition
{
  double th, thdot, reward;
};

// Our own transcription of gym's pendulum.py (v1) step() with its literal constants. angle_normalize is
// written with floor instead of Python's % to stay independent of the env's version.
Transition referenceStep(double th, double thdot, double torque)
{
  const double u = std::min(std::max(torque, -2.0), 2.0);
  const double a = th - 2 * M_PI * std::floor((th + M_PI) / (2 * M_PI));
  const double cost = a * a + 0.1 * thdot * thdot + 0.001 * u * u;
  double newthdot = thdot + (3 * 10.0 / (2 * 1.0) * std::sin(th) + 3.0 / (1.0 * 1.0) * u) * 0.05;
  newthdot = std::min(std::max(newthdot, -8.0), 8.0);
  return {th + newthdot * 0.05, newthdot, -cost};
}
}  // namespace

TEST(Pendulum, SingleStepsMatchGymNumbers)
{
  // Literals printed by a pure-Python transcription of gym 0.26's PendulumEnv.step (float64).
  struct Case
  {
    double th, thdot, u;
    Transition next;
    const char* what;
  };
  const std::vector<Case> cases = {
      {0.5, 1.0, 0.7, {0.57322845769765762, 1.4645691539531522, -0.35048999999999997}, "plain step"},
      {-2.0, -3.0, 5.0, {-2.1690986535059631, -3.3819730701192614, -4.9039999999999999}, "torque 5 clipped to 2"},
      {3.0, 7.9, 2.0, {3.3999999999999999, 8.0, -15.244999999999999}, "speed clipped to +8"},
      {-1.0, -7.9, -3.0, {-1.3999999999999999, -8.0, -7.2450000000000001}, "torque and speed clipped, negative"},
      {1.0, -7.9, -3.0, {0.62155516193029614, -7.5688967613940781, -7.2450000000000001}, "no speed clip"},
      {3 * M_PI, 0.0, 0.0, {9.4247779607693793, 2.7554552980815448e-16, -9.869604401089358}, "th = 3 pi"},
      {-3.5, 2.0, -1.0, {-3.3943456289616392, 2.113087420767215, -8.1471204541003264}, "th < -pi"},
  };
  Pendulum env;
  for (const auto& c : cases)
  {
    SCOPED_TRACE(c.what);
    env.setState(c.th, c.thdot);
    const StepResult r = env.step(act(c.u));
    EXPECT_DOUBLE_EQ(env.state()[0], c.next.th);
    EXPECT_DOUBLE_EQ(env.state()[1], c.next.thdot);
    EXPECT_DOUBLE_EQ(r.reward, c.next.reward);
    ASSERT_EQ(r.observation.size(), 3);
    EXPECT_DOUBLE_EQ(r.observation[0], std::cos(c.next.th));
    EXPECT_DOUBLE_EQ(r.observation[1], std::sin(c.next.th));
    EXPECT_DOUBLE_EQ(r.observation[2], c.next.thdot);
    EXPECT_FALSE(r.terminated);
    EXPECT_FALSE(r.truncated);
  }
}

TEST(Pendulum, StepMatchesIndependentTranscriptionOverManyStates)
{
  Pendulum env;
  Rng rng(8);
  for (int i = 0; i < 300; ++i)
  {
    const double th = uniform(rng, -10, 10), thdot = uniform(rng, -9, 9), u = uniform(rng, -4, 4);
    SCOPED_TRACE(::testing::Message() << "th " << th << " thdot " << thdot << " u " << u);
    env.setState(th, thdot);
    const StepResult r = env.step(act(u));
    const Transition want = referenceStep(th, thdot, u);
    EXPECT_NEAR(env.state()[0], want.th, 1e-12);
    EXPECT_NEAR(env.state()[1], want.thdot, 1e-12);
    EXPECT_NEAR(r.reward, want.reward, 1e-12);
    EXPECT_LE(std::abs(env.state()[1]), 8.0);
  }
}

TEST(Pendulum, AngleNormalizeFollowsPythonsFlooredModulo)
{
  // Literals from Python: ((x + pi) % (2 pi)) - pi.
  EXPECT_EQ(angleNormalize(3 * M_PI), -M_PI);
  EXPECT_EQ(angleNormalize(M_PI), -M_PI);
  EXPECT_EQ(angleNormalize(-M_PI), -M_PI);
  EXPECT_EQ(angleNormalize(-3 * M_PI), -M_PI);
  EXPECT_EQ(angleNormalize(0.0), 0.0);
  EXPECT_DOUBLE_EQ(angleNormalize(7.0), 0.71681469282041377);
  EXPECT_DOUBLE_EQ(angleNormalize(-7.0), -0.71681469282041377);
  EXPECT_DOUBLE_EQ(angleNormalize(5 * M_PI / 2), 1.5707963267948966);
  Rng rng(4);
  for (int i = 0; i < 1000; ++i)
  {
    const double x = uniform(rng, -100, 100);
    const double y = angleNormalize(x);
    EXPECT_GE(y, -M_PI);
    EXPECT_LT(y, M_PI);
    // Same angle: differs from x by a whole number of turns.
    const double turns = (x - y) / (2 * M_PI);
    EXPECT_NEAR(turns, std::round(turns), 1e-12);
  }
}

TEST(Pendulum, CostUsesTheNormalizedAngle)
{
  Pendulum env;
  // 3 pi and pi are the same (hanging) angle: same cost pi^2, although 3 pi squared is 9 pi^2.
  env.setState(3 * M_PI, 0.0);
  const double r3 = env.step(act(0.0)).reward;
  env.setState(M_PI, 0.0);
  const double r1 = env.step(act(0.0)).reward;
  EXPECT_DOUBLE_EQ(r3, -M_PI * M_PI);
  EXPECT_DOUBLE_EQ(r1, -M_PI * M_PI);
  env.setState(2 * M_PI, 0.0);
  EXPECT_NEAR(env.step(act(0.0)).reward, 0.0, 1e-24);
}

TEST(Pendulum, TorqueBeyondTheBoundIsClippedNotRejected)
{
  Pendulum a, b;
  a.setState(0.3, -0.4);
  b.setState(0.3, -0.4);
  const StepResult ra = a.step(act(100.0));
  const StepResult rb = b.step(act(2.0));
  EXPECT_TRUE(bitIdentical(ra.observation, rb.observation));
  EXPECT_EQ(ra.reward, rb.reward);  // the control cost uses the clipped torque: 0.001 * 4, not 0.001 * 1e4
  a.setState(0.3, -0.4);
  b.setState(0.3, -0.4);
  EXPECT_TRUE(bitIdentical(a.step(act(-7.5)).observation, b.step(act(-2.0)).observation));
}

TEST(Pendulum, SpacesMatchGym)
{
  Pendulum env;
  EXPECT_EQ(env.name(), "Pendulum-v1");
  const Space& a = env.actionSpace();
  ASSERT_FALSE(a.isDiscrete());
  ASSERT_EQ(a.dim(), 1);
  EXPECT_EQ(a.low[0], -2.0);
  EXPECT_EQ(a.high[0], 2.0);
  const Space& o = env.observationSpace();
  ASSERT_EQ(o.dim(), 3);
  EXPECT_TRUE(o.high == Eigen::Vector3d(1, 1, 8));
  EXPECT_TRUE(o.low == Eigen::Vector3d(-1, -1, -8));
}

TEST(PendulumV0, TruncatesAtExactlyStep200AndNeverTerminates)
{
  EnvPtr env = makePendulumV0(3);
  auto& limit = dynamic_cast<TimeLimit&>(*env);
  Rng rng(1);
  for (int episode = 0; episode < 3; ++episode)
  {
    env->reset();
    for (int t = 1; t <= 200; ++t)
    {
      const StepResult r = env->step(act(uniform(rng, -3, 3)));
      ASSERT_FALSE(r.terminated) << "step " << t;
      ASSERT_EQ(r.truncated, t == 200) << "step " << t;
      ASSERT_LE(r.reward, 0.0);
      ASSERT_TRUE(env->observationSpace().contains(r.observation)) << r.observation.transpose();
    }
    EXPECT_EQ(limit.elapsedSteps(), 200);
    EXPECT_THROW(env->step(act(0.0)), InvalidArgument);
  }
}

TEST(Pendulum, ResetDrawsFromTheDocumentedRanges)
{
  Pendulum env(5);
  double th_lo = 10, th_hi = -10, v_lo = 10, v_hi = -10;
  for (int i = 0; i < 5000; ++i)
  {
    const Eigen::VectorXd obs = env.reset();
    const Eigen::Vector2d s = env.state();
    ASSERT_EQ(obs.size(), 3);
    EXPECT_GE(s[0], -M_PI);
    EXPECT_LT(s[0], M_PI);
    EXPECT_GE(s[1], -1.0);
    EXPECT_LT(s[1], 1.0);
    EXPECT_EQ(obs[0], std::cos(s[0]));
    EXPECT_EQ(obs[1], std::sin(s[0]));
    EXPECT_EQ(obs[2], s[1]);
    th_lo = std::min(th_lo, s[0]);
    th_hi = std::max(th_hi, s[0]);
    v_lo = std::min(v_lo, s[1]);
    v_hi = std::max(v_hi, s[1]);
  }
  EXPECT_LT(th_lo, -0.99 * M_PI);
  EXPECT_GT(th_hi, 0.99 * M_PI);
  EXPECT_LT(v_lo, -0.99);
  EXPECT_GT(v_hi, 0.99);
}

namespace
{
std::vector<Eigen::VectorXd> rollout(Env& env, std::optional<uint64_t> seed, int episodes)
{
  std::vector<Eigen::VectorXd> out;
  for (int e = 0; e < episodes; ++e)
  {
    out.push_back(env.reset(e == 0 ? seed : std::nullopt));
    for (int t = 0;; ++t)
    {
      const StepResult r = env.step(act(std::sin(0.1 * t + e) * 2.5));
      out.push_back(r.observation);
      out.emplace_back(Eigen::VectorXd::Constant(1, r.reward));
      if (r.terminated || r.truncated)
        break;
    }
  }
  return out;
}
}  // namespace

TEST(Pendulum, SameSeedGivesBitIdenticalTrajectoriesAndOtherSeedsDiffer)
{
  EnvPtr a = makePendulumV0(1);
  EnvPtr b = makePendulumV0(2);
  const auto ta = rollout(*a, 77, 3);
  EXPECT_TRUE(bitIdentical(ta, rollout(*b, 77, 3)));
  EXPECT_FALSE(bitIdentical(ta, rollout(*b, 78, 3)));
  EXPECT_TRUE(bitIdentical(ta, rollout(*a, 77, 3)));
}

TEST(Pendulum, SaveLoadMidEpisodeContinuesBitIdenticallyIncludingTheRng)
{
  EnvPtr env = makePendulumV0(21);
  env->reset();
  for (int t = 0; t < 57; ++t)
    env->step(act(1.5));
  BinaryWriter w;
  env->saveState(w);
  auto finish = [](Env& e)
  {
    std::vector<Eigen::VectorXd> out;
    out.reserve(143);
    for (int t = 0; t < 143; ++t)
      out.push_back(e.step(act(std::cos(0.3 * t) * 2)).observation);
    return out;
  };
  const auto expected = finish(*env);
  const auto expected_next = rollout(*env, std::nullopt, 2);  // resets draw from the saved RNG

  EnvPtr other = makePendulumV0(999);
  BinaryReader r(w.buffer(), "pendulum state");
  other->loadState(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_TRUE(bitIdentical(expected, finish(*other)));
  EXPECT_TRUE(bitIdentical(expected_next, rollout(*other, std::nullopt, 2)));
}

TEST(Pendulum, RejectsMalformedActionsNamingTheProblem)
{
  Pendulum env;
  env.reset(0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NE(invalidArgumentMessage([&] { env.step(Eigen::VectorXd()); }).find("0 entries, expected 1"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(Eigen::Vector2d(0, 1)); }).find("2 entries, expected 1"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(nan)); }).find("action[0] is NaN"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(inf)); }).find("action[0] is Inf"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(-inf)); }).find("Pendulum-v1"), std::string::npos);
  const Eigen::Vector2d before = env.state();
  EXPECT_THROW(env.step(act(nan)), InvalidArgument);
  EXPECT_TRUE(env.state() == before);
  Pendulum fresh;
  EXPECT_NE(invalidArgumentMessage([&] { fresh.step(act(0.0)); }).find("before reset"), std::string::npos);
  EXPECT_THROW(fresh.setState(nan, 0.0), InvalidArgument);
}
