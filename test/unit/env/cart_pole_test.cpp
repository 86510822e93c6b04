// CartPole-v0 against gym's equations: single steps, termination thresholds, the 200-step limit, reset
// distribution, seeding, state save/load and action checks.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/env/time_limit.h"
#include "test_helpers.h"

using namespace snake_rl;
using namespace snake_rl::env;
using namespace snake_rl::env::test;

namespace
{
// Our own transcription of gym's cartpole.py step() with its literal constants, deliberately not sharing
// code or constants with the env under test.
Eigen::Vector4d referenceStep(const Eigen::Vector4d& s, int action)
{
  const double gravity = 9.8, masspole = 0.1, total_mass = 0.1 + 1.0, length = 0.5, polemass_length = 0.1 * 0.5;
  const double tau = 0.02;
  const double force = action == 1 ? 10.0 : -10.0;
  const double c = std::cos(s[2]), sn = std::sin(s[2]);
  const double temp = (force + polemass_length * s[3] * s[3] * sn) / total_mass;
  const double thetaacc = (gravity * sn - c * temp) / (length * (4.0 / 3.0 - masspole * c * c / total_mass));
  const double xacc = temp - polemass_length * thetaacc * c / total_mass;
  return Eigen::Vector4d(s[0] + tau * s[1], s[1] + tau * xacc, s[2] + tau * s[3], s[3] + tau * thetaacc);
}

// Within 4 ulps (gtest's DOUBLE_EQ) when `tol` is 0, else within `tol`.
void expectStateEq(const Eigen::VectorXd& got, const Eigen::Vector4d& want, double tol = 0.0)
{
  ASSERT_EQ(got.size(), 4);
  for (int i = 0; i < 4; ++i)
    if (tol == 0.0)
      EXPECT_DOUBLE_EQ(got[i], want[i]) << "component " << i;
    else
      EXPECT_NEAR(got[i], want[i], tol) << "component " << i;
}

}  // namespace

TEST(CartPole, SingleStepsMatchGymNumbers)
{
  // Literals printed by a pure-Python transcription of gym 0.26's CartPoleEnv.step (float64, Euler).
  struct Case
  {
    Eigen::Vector4d s;
    int action;
    Eigen::Vector4d next;
  };
  const std::vector<Case> cases = {
      {{0.0, 0.0, 0.0, 0.0}, 0, {0, -0.1951219512195122, 0, 0.29268292682926828}},
      {{0.0, 0.0, 0.0, 0.0}, 1, {0, 0.1951219512195122, 0, -0.29268292682926828}},
      {{0.1, -0.5, 0.15, 1.2},
       0,
       {0.090000000000000011, -0.69670967529866468, 0.17399999999999999, 1.5356860674755026}},
      {{0.1, -0.5, 0.15, 1.2},
       1,
       {0.090000000000000011, -0.30710240317556281, 0.17399999999999999, 0.95783746383218182}},
      {{-1.3, 0.8, -0.19, -0.7}, 0, {-1.284, 0.60794875735947562, -0.20400000000000001, -0.47263181467429688}},
      {{-1.3, 0.8, -0.19, -0.7}, 1, {-1.284, 0.99717684051232069, -0.20400000000000001, -1.0459672537983034}},
  };
  CartPole env;
  for (const auto& c : cases)
  {
    SCOPED_TRACE(::testing::Message() << "state " << c.s.transpose() << " action " << c.action);
    env.setState(c.s[0], c.s[1], c.s[2], c.s[3]);
    const StepResult r = env.step(act(c.action));
    expectStateEq(r.observation, c.next);
    expectStateEq(env.state(), c.next);
    EXPECT_EQ(r.reward, 1.0);
    EXPECT_FALSE(r.terminated);
    EXPECT_FALSE(r.truncated);
  }
}

TEST(CartPole, StepMatchesIndependentTranscriptionOverManyStates)
{
  CartPole env;
  Rng rng(5);
  for (int i = 0; i < 200; ++i)
  {
    const Eigen::Vector4d s(uniform(rng, -2, 2), uniform(rng, -3, 3), uniform(rng, -0.18, 0.18), uniform(rng, -3, 3));
    const int a = static_cast<int>(uniformIndex(rng, 2));
    env.setState(s[0], s[1], s[2], s[3]);
    SCOPED_TRACE(::testing::Message() << "state " << s.transpose() << " action " << a);
    // The transcription groups some products differently from gym, hence a tolerance, not ulps.
    expectStateEq(env.step(act(a)).observation, referenceStep(s, a), 1e-13);
  }
}

TEST(CartPole, TerminatesExactlyPastTheXThreshold)
{
  CartPole env;
  // Zero velocity keeps x where it is for one step, so the post-step x is the one we set.
  for (const double sign : {1.0, -1.0})
  {
    env.setState(sign * 2.4, 0.0, 0.0, 0.0);
    EXPECT_FALSE(env.step(act(0)).terminated) << "x = " << sign * 2.4 << " is on the boundary, still inside";
    env.setState(std::nextafter(sign * 2.4, sign * 3.0), 0.0, 0.0, 0.0);
    EXPECT_TRUE(env.step(act(0)).terminated) << "one ulp past " << sign * 2.4;
    env.setState(sign * 2.39, 0.0, 0.0, 0.0);
    EXPECT_FALSE(env.step(act(1)).terminated);
    env.setState(sign * 2.41, 0.0, 0.0, 0.0);
    EXPECT_TRUE(env.step(act(1)).terminated);
  }
  // Moving across the threshold during the step counts (post-step check): 2.39 + 0.02 * 1 = 2.41.
  env.setState(2.39, 1.0, 0.0, 0.0);
  EXPECT_TRUE(env.step(act(1)).terminated);
}

TEST(CartPole, TerminatesExactlyPastTheThetaThreshold)
{
  const double threshold = 12 * 2 * M_PI / 360;
  EXPECT_NEAR(threshold, 0.20943951023931953, 1e-17);
  CartPole env;
  for (const double sign : {1.0, -1.0})
  {
    env.setState(0.0, 0.0, sign * threshold, 0.0);
    EXPECT_FALSE(env.step(act(0)).terminated) << "on the boundary is inside";
    env.setState(0.0, 0.0, std::nextafter(sign * threshold, sign * 1.0), 0.0);
    EXPECT_TRUE(env.step(act(0)).terminated) << "one ulp past the boundary";
    env.setState(0.0, 0.0, sign * 0.2094, 0.0);
    EXPECT_FALSE(env.step(act(1)).terminated);
    env.setState(0.0, 0.0, sign * 0.2095, 0.0);
    EXPECT_TRUE(env.step(act(1)).terminated);
  }
}

TEST(CartPole, TerminatingStepRewardsOneAndSteppingOnThrows)
{
  CartPole env;
  env.setState(2.4, 1.0, 0.0, 0.0);
  const StepResult r = env.step(act(1));
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 1.0);
  EXPECT_TRUE(env.terminated());
  const std::string msg = invalidArgumentMessage([&] { env.step(act(0)); });
  EXPECT_NE(msg.find("terminated"), std::string::npos) << msg;
  EXPECT_NE(msg.find("reset"), std::string::npos) << msg;
  env.reset();
  EXPECT_NO_THROW(env.step(act(0)));
}

TEST(CartPole, StepBeforeResetThrows)
{
  CartPole env;
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(0)); }).find("before reset"), std::string::npos);
}

TEST(CartPole, EveryStepOfAnEpisodeRewardsOne)
{
  CartPole env(3);
  env.reset();
  Rng rng(11);
  int steps = 0;
  for (bool done = false; !done; ++steps)
  {
    const StepResult r = env.step(act(static_cast<double>(uniformIndex(rng, 2))));
    EXPECT_EQ(r.reward, 1.0);
    done = r.terminated;
    ASSERT_LT(steps, 10000);
  }
  // Random pushes topple the pole in a few dozen steps (gym: about 22 on average).
  EXPECT_GT(steps, 5);
  EXPECT_LT(steps, 200);
}

TEST(CartPole, SpacesMatchGym)
{
  CartPole env;
  EXPECT_EQ(env.name(), "CartPole-v0");
  ASSERT_TRUE(env.actionSpace().isDiscrete());
  EXPECT_EQ(env.actionSpace().n, 2);
  const Space& obs = env.observationSpace();
  ASSERT_FALSE(obs.isDiscrete());
  ASSERT_EQ(obs.dim(), 4);
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector4d high(4.8, inf, 0.41887902047863906, inf);
  for (int i = 0; i < 4; ++i)
  {
    EXPECT_DOUBLE_EQ(obs.high[i], high[i]);
    EXPECT_DOUBLE_EQ(obs.low[i], -high[i]);
  }
}

TEST(CartPoleV0, TruncatesAtExactlyStep200WithoutTerminating)
{
  EnvPtr env = makeCartPoleV0(1);
  auto& limit = dynamic_cast<TimeLimit&>(*env);
  auto& cart = dynamic_cast<CartPole&>(limit.unwrapped());
  EXPECT_EQ(env->name(), "CartPole-v0");
  for (int episode = 0; episode < 2; ++episode)
  {
    env->reset();
    EXPECT_EQ(limit.elapsedSteps(), 0);
    for (int t = 1; t <= 200; ++t)
    {
      // Hold the pole upright so only the time limit can end the episode.
      cart.setState(0.0, 0.0, 0.0, 0.0);
      const StepResult r = env->step(act(t % 2));
      EXPECT_FALSE(r.terminated) << "step " << t;
      EXPECT_EQ(r.truncated, t == 200) << "step " << t;
      EXPECT_EQ(r.reward, 1.0);
      EXPECT_EQ(limit.elapsedSteps(), t);
    }
    const std::string msg = invalidArgumentMessage([&] { env->step(act(0)); });
    EXPECT_NE(msg.find("truncated at step 200"), std::string::npos) << msg;
  }
}

TEST(CartPoleV0, RandomEpisodesTerminateBeforeTheLimitWithoutTruncation)
{
  EnvPtr env = makeCartPoleV0(2);
  Rng rng(3);
  for (int episode = 0; episode < 20; ++episode)
  {
    env->reset();
    StepResult r;
    int t = 0;
    do
    {
      r = env->step(act(static_cast<double>(uniformIndex(rng, 2))));
      ++t;
    } while (!r.terminated && !r.truncated);
    EXPECT_TRUE(r.terminated);
    EXPECT_FALSE(r.truncated);
    EXPECT_LT(t, 200);
  }
}

TEST(CartPole, ResetDrawsEveryStateFromTheDocumentedRange)
{
  CartPole env(9);
  Eigen::Vector4d lo = Eigen::Vector4d::Constant(1.0), hi = Eigen::Vector4d::Constant(-1.0);
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  const int n = 5000;
  for (int i = 0; i < n; ++i)
  {
    const Eigen::VectorXd obs = env.reset();
    ASSERT_EQ(obs.size(), 4);
    EXPECT_TRUE((obs.array() >= -0.05).all() && (obs.array() < 0.05).all()) << obs.transpose();
    EXPECT_TRUE(obs == Eigen::VectorXd(env.state()));
    lo = lo.cwiseMin(Eigen::Vector4d(obs));
    hi = hi.cwiseMax(Eigen::Vector4d(obs));
    sum += obs;
  }
  // Uniform on (-0.05, 0.05): the extremes come close to the bounds and the mean is near 0
  // (standard error 0.0289 / sqrt(5000) = 4e-4).
  EXPECT_TRUE((lo.array() < -0.049).all()) << lo.transpose();
  EXPECT_TRUE((hi.array() > 0.049).all()) << hi.transpose();
  EXPECT_LT((sum / n).cwiseAbs().maxCoeff(), 0.002);
}

namespace
{
// Observations of `episodes` episodes under a fixed action sequence; the first reset takes `seed`.
std::vector<Eigen::VectorXd> rollout(Env& env, std::optional<uint64_t> seed, int episodes)
{
  std::vector<Eigen::VectorXd> out;
  for (int e = 0; e < episodes; ++e)
  {
    out.push_back(env.reset(e == 0 ? seed : std::nullopt));
    for (int t = 0;; ++t)
    {
      const StepResult r = env.step(act((t * 7 + e) % 3 == 0 ? 1 : 0));
      out.push_back(r.observation);
      if (r.terminated || r.truncated)
        break;
    }
  }
  return out;
}

}  // namespace

TEST(CartPole, SameSeedGivesBitIdenticalTrajectoriesAndOtherSeedsDiffer)
{
  EnvPtr a = makeCartPoleV0(100);
  EnvPtr b = makeCartPoleV0(200);  // the constructor seed is overridden by reset(seed)
  const auto ta = rollout(*a, 42, 5);
  const auto tb = rollout(*b, 42, 5);
  EXPECT_TRUE(bitIdentical(ta, tb));
  EnvPtr c = makeCartPoleV0(100);
  EXPECT_FALSE(bitIdentical(ta, rollout(*c, 43, 5)));
  // Reseeding an env that has been used restarts the same stream.
  EXPECT_TRUE(bitIdentical(ta, rollout(*a, 42, 5)));
  // Without a seed the stream continues: the next episodes are new ones.
  EXPECT_FALSE(bitIdentical(ta, rollout(*a, std::nullopt, 5)));
}

TEST(CartPole, SaveLoadMidEpisodeContinuesBitIdenticallyIncludingTheRng)
{
  EnvPtr env = makeCartPoleV0(7);
  env->reset();
  for (int t = 0; t < 9; ++t)
    env->step(act(t % 2));
  BinaryWriter w;
  env->saveState(w);

  // Finish the episode, then two more episodes whose resets draw from the RNG.
  std::vector<Eigen::VectorXd> expected;
  for (int t = 0;; ++t)
  {
    const StepResult r = env->step(act(t % 3 == 0 ? 1 : 0));
    expected.push_back(r.observation);
    if (r.terminated || r.truncated)
      break;
  }
  const auto expected_more = rollout(*env, std::nullopt, 2);

  EnvPtr other = makeCartPoleV0(12345);
  other->reset();
  BinaryReader rd(w.buffer(), "cartpole state");
  other->loadState(rd);
  EXPECT_TRUE(rd.atEnd());
  std::vector<Eigen::VectorXd> got;
  for (int t = 0;; ++t)
  {
    const StepResult r = other->step(act(t % 3 == 0 ? 1 : 0));
    got.push_back(r.observation);
    if (r.terminated || r.truncated)
      break;
  }
  EXPECT_TRUE(bitIdentical(expected, got));
  EXPECT_TRUE(bitIdentical(expected_more, rollout(*other, std::nullopt, 2)));
  EXPECT_EQ(dynamic_cast<TimeLimit&>(*other).elapsedSteps(), dynamic_cast<TimeLimit&>(*env).elapsedSteps());
}

TEST(CartPole, LoadingForeignOrTruncatedStateThrowsAndLeavesTheEnvUntouched)
{
  CartPole env(1);
  env.setState(0.1, 0.2, 0.03, 0.4);
  Pendulum pendulum;
  BinaryWriter wp;
  pendulum.saveState(wp);
  BinaryReader rp(wp.buffer(), "pendulum state");
  EXPECT_THROW(env.loadState(rp), SerializationError);

  CartPole source(2);
  source.reset();
  BinaryWriter w;
  source.saveState(w);
  const std::string cut = w.buffer().substr(0, w.buffer().size() - 5);
  BinaryReader rc(cut, "truncated");
  EXPECT_THROW(env.loadState(rc), SerializationError);
  EXPECT_TRUE(env.state() == Eigen::Vector4d(0.1, 0.2, 0.03, 0.4));
}

TEST(CartPole, RejectsMalformedActionsNamingTheProblem)
{
  CartPole env;
  env.reset(0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NE(invalidArgumentMessage([&] { env.step(Eigen::VectorXd()); }).find("0 entries, expected 1"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(Eigen::Vector2d(0, 1)); }).find("2 entries, expected 1"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(nan)); }).find("NaN"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(inf)); }).find("Inf"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(-inf)); }).find("Inf"), std::string::npos);
  for (const double bad : {-1.0, 2.0, 0.5, 1e9})
    EXPECT_NE(invalidArgumentMessage([&] { env.step(act(bad)); }).find("not an index in [0, 2)"), std::string::npos)
        << bad;
  for (const std::string& m :
       {invalidArgumentMessage([&] { env.step(act(nan)); }), invalidArgumentMessage([&] { env.step(act(7)); })})
    EXPECT_NE(m.find("CartPole-v0"), std::string::npos) << m;
  // A rejected action leaves the state as it was.
  const Eigen::Vector4d before = env.state();
  EXPECT_THROW(env.step(act(3)), InvalidArgument);
  EXPECT_TRUE(env.state() == before);
}
