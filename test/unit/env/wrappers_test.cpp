// The env wrappers: TimeLimit counting and chaining, DiscretizeAction's bin map and index order,
// NormalizeObservation's convergence, freezing and state round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/discretize_action.h"
#include "snake_rl/env/normalize_observation.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/env/time_limit.h"
#include "test_helpers.h"

using namespace snake_rl;
using namespace snake_rl::env;
using namespace snake_rl::env::test;

namespace
{
/// A test env with a box action space that records the actions it receives and emits observations drawn
/// from N(mean, stddev) per dimension (from its own seeded Rng).
class GaussianEnv : public Env
{
public:
  GaussianEnv(Eigen::VectorXd mean, Eigen::VectorXd stddev, Space action_space)
    : mean_(std::move(mean)),
      stddev_(std::move(stddev)),
      obs_space_(Space::box(Eigen::VectorXd::Constant(mean_.size(), -std::numeric_limits<double>::infinity()),
                            Eigen::VectorXd::Constant(mean_.size(), std::numeric_limits<double>::infinity()))),
      action_space_(std::move(action_space))
  {
  }

  std::string name() const override { return "Gaussian"; }
  const Space& observationSpace() const override { return obs_space_; }
  const Space& actionSpace() const override { return action_space_; }
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override
  {
    if (seed)
      rng_.seed(*seed);
    return draw();
  }
  StepResult step(const Eigen::VectorXd& action) override
  {
    checkAction(action_space_, action, "Gaussian::step");
    last_action = action;
    StepResult r;
    r.observation = next_override.size() ? next_override : draw();
    return r;
  }
  void saveState(BinaryWriter& out) const override
  {
    out.writeTag("Gaussian");
    out.writeRng(rng_);
  }
  void loadState(BinaryReader& in) override
  {
    in.expectTag("Gaussian");
    in.readRng(rng_);
  }

  Eigen::VectorXd last_action;
  Eigen::VectorXd next_override;  // when set, step() returns it instead of a draw

private:
  Eigen::VectorXd draw()
  {
    Eigen::VectorXd x(mean_.size());
    for (Eigen::Index i = 0; i < x.size(); ++i)
      x[i] = normal(rng_, mean_[i], stddev_[i]);
    return x;
  }

  Eigen::VectorXd mean_, stddev_;
  Space obs_space_, action_space_;
  Rng rng_{0};
};

// A dynamic-size 3-vector: assigning a fixed Vector3d to a VectorXd trips GCC 12's -Warray-bounds false
// positive on Eigen's AVX-512 path.
Eigen::VectorXd vec3(double a, double b, double c)
{
  return (Eigen::VectorXd(3) << a, b, c).finished();
}

Space box2(double l0, double l1, double h0, double h1)
{
  return Space::box(Eigen::Vector2d(l0, l1), Eigen::Vector2d(h0, h1));
}

std::unique_ptr<GaussianEnv> makeGaussian()
{
  return std::make_unique<GaussianEnv>(Eigen::Vector3d(5.0, -100.0, 0.0), Eigen::Vector3d(2.0, 0.01, 30.0),
                                       Space::discrete(2));
}
}  // namespace

// ---- TimeLimit ----

TEST(TimeLimit, CountsFromResetAndTruncatesAtMaxSteps)
{
  TimeLimit env(makeGaussian(), 3);
  EXPECT_EQ(env.name(), "Gaussian");
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(0)); }).find("before reset"), std::string::npos);
  env.reset();
  EXPECT_FALSE(env.step(act(0)).truncated);
  // A reset mid-episode restarts the count.
  env.reset();
  EXPECT_FALSE(env.step(act(0)).truncated);
  EXPECT_FALSE(env.step(act(1)).truncated);
  const StepResult last = env.step(act(0));
  EXPECT_TRUE(last.truncated);
  EXPECT_FALSE(last.terminated);
  EXPECT_EQ(env.elapsedSteps(), 3);
  EXPECT_THROW(env.step(act(0)), InvalidArgument);
  env.reset();
  EXPECT_EQ(env.elapsedSteps(), 0);
  EXPECT_THROW(TimeLimit(makeGaussian(), 0), InvalidArgument);
  EXPECT_THROW(TimeLimit(nullptr, 5), InvalidArgument);
}

TEST(TimeLimit, SaveLoadKeepsTheCounterAndRejectsAnotherLimitOrEnv)
{
  TimeLimit env(std::make_unique<CartPole>(0), 200);
  env.reset(4);
  for (int i = 0; i < 5; ++i)
    env.step(act(i % 2));
  BinaryWriter w;
  env.saveState(w);

  TimeLimit same(std::make_unique<CartPole>(1), 200);
  BinaryReader r(w.buffer(), "state");
  same.loadState(r);
  EXPECT_EQ(same.elapsedSteps(), 5);

  TimeLimit shorter(std::make_unique<CartPole>(1), 100);
  BinaryReader r2(w.buffer(), "state");
  EXPECT_THROW(shorter.loadState(r2), SerializationError);

  TimeLimit pendulum(std::make_unique<Pendulum>(1), 200);
  pendulum.reset();
  pendulum.step(act(0.0));
  BinaryReader r3(w.buffer(), "state");
  EXPECT_THROW(pendulum.loadState(r3), SerializationError);
  EXPECT_EQ(pendulum.elapsedSteps(), 1) << "a failed load leaves the counter as it was";
}

TEST(Wrapper, UnwrappedReachesTheInnermostEnv)
{
  auto cart = std::make_unique<CartPole>(0);
  Env* raw = cart.get();
  TimeLimit env(std::make_unique<NormalizeObservation>(std::move(cart)), 10);
  EXPECT_EQ(&env.unwrapped(), raw);
  EXPECT_EQ(env.name(), "CartPole-v0");
}

// ---- DiscretizeAction ----

TEST(DiscretizeAction, MapsPendulumBinsToEvenlySpacedTorques)
{
  DiscretizeAction env(std::make_unique<Pendulum>(0), 5);
  ASSERT_TRUE(env.actionSpace().isDiscrete());
  EXPECT_EQ(env.actionSpace().n, 5);
  const std::vector<double> torques = {-2.0, -1.0, 0.0, 1.0, 2.0};
  auto& pendulum = dynamic_cast<Pendulum&>(env.unwrapped());
  Pendulum reference;
  for (int k = 0; k < 5; ++k)
  {
    const Eigen::VectorXd a = env.toContinuous(k);
    ASSERT_EQ(a.size(), 1);
    EXPECT_EQ(a[0], torques[k]) << "bin " << k;
    // Stepping with bin k is stepping the pendulum with torque k.
    pendulum.setState(0.4, -1.0);
    reference.setState(0.4, -1.0);
    const StepResult got = env.step(act(k));
    const StepResult want = reference.step(act(torques[k]));
    EXPECT_TRUE(bitIdentical(got.observation, want.observation)) << "bin " << k;
    EXPECT_EQ(got.reward, want.reward);
  }
  // Bins that do not divide the range evenly: low + k (high - low) / (n - 1), top bin exactly high.
  DiscretizeAction eleven(std::make_unique<Pendulum>(0), 11);
  for (int k = 0; k < 11; ++k)
    EXPECT_NEAR(eleven.toContinuous(k)[0], -2.0 + 0.4 * k, 1e-15) << k;
  EXPECT_EQ(eleven.toContinuous(10)[0], 2.0);
  EXPECT_EQ(eleven.toContinuous(0)[0], -2.0);
}

TEST(DiscretizeAction, MultiDimensionalIndexHasTheLastDimensionFastest)
{
  auto inner = std::make_unique<GaussianEnv>(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), box2(-1, 0, 1, 10));
  GaussianEnv* g = inner.get();
  DiscretizeAction env(std::move(inner), 3);
  EXPECT_EQ(env.actionSpace().n, 9);
  const std::vector<Eigen::Vector2d> want = {{-1, 0}, {-1, 5}, {-1, 10}, {0, 0}, {0, 5},
                                             {0, 10}, {1, 0},  {1, 5},   {1, 10}};
  env.reset(0);
  for (int i = 0; i < 9; ++i)
  {
    env.step(act(i));
    EXPECT_TRUE(g->last_action == Eigen::VectorXd(want[i])) << "index " << i << " gave " << g->last_action.transpose();
  }
}

TEST(DiscretizeAction, RejectsBadConstructionAndBadIndices)
{
  EXPECT_THROW(DiscretizeAction(std::make_unique<CartPole>(0), 3), InvalidArgument);  // already discrete
  EXPECT_THROW(DiscretizeAction(std::make_unique<Pendulum>(0), 1), InvalidArgument);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(
      DiscretizeAction(
          std::make_unique<GaussianEnv>(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), box2(-inf, 0, 1, 1)), 3),
      InvalidArgument);
  // 10 bins over 10 dimensions would be 1e10 actions.
  EXPECT_THROW(
      DiscretizeAction(std::make_unique<GaussianEnv>(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(),
                                                     Space::box(-Eigen::VectorXd::Ones(10), Eigen::VectorXd::Ones(10))),
                       10),
      InvalidArgument);

  DiscretizeAction env(std::make_unique<Pendulum>(0), 5);
  env.reset(0);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(5)); }).find("not an index in [0, 5)"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(-1)); }).find("not an index in [0, 5)"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(1.5)); }).find("not an index"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(std::nan(""))); }).find("NaN"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(inf)); }).find("Inf"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(Eigen::Vector2d(1, 2)); }).find("2 entries, expected 1"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { env.step(act(9)); }).find("DiscretizeAction(Pendulum-v1)"), std::string::npos);
  EXPECT_THROW(env.toContinuous(5), InvalidArgument);
}

// ---- NormalizeObservation ----

namespace
{
// Mean and variance of the normalized observations of `n` steps.
std::pair<Eigen::Vector3d, Eigen::Vector3d> normalizedMoments(Env& env, int n)
{
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sq = Eigen::Vector3d::Zero();
  for (int t = 0; t < n; ++t)
  {
    const Eigen::VectorXd z = env.step(act(0)).observation;
    sum += z;
    sq += z.cwiseProduct(z);
  }
  const Eigen::Vector3d mean = sum / n;
  return {mean, sq / n - mean.cwiseProduct(mean)};
}
}  // namespace

TEST(NormalizeObservation, ConvergesToZeroMeanUnitVarianceOnASyntheticStream)
{
  // Plain count: the statistics become the stream's sample moments.
  NormalizeObservation env(makeGaussian(), 10.0, 1e-8, true, 0.0);
  env.reset(3);
  for (int t = 0; t < 20000; ++t)
    env.step(act(0));
  const RunningMeanStd& s = env.statistics();
  EXPECT_NEAR(s.mean()[0], 5.0, 0.05);
  EXPECT_NEAR(s.mean()[1], -100.0, 0.001);
  EXPECT_NEAR(std::sqrt(s.var()[0]), 2.0, 0.05);
  EXPECT_NEAR(std::sqrt(s.var()[1]), 0.01, 0.0005);
  EXPECT_NEAR(std::sqrt(s.var()[2]), 30.0, 0.8);
  EXPECT_EQ(s.count(), 20001.0);  // the reset observation counts too

  const auto [mean, var] = normalizedMoments(env, 5000);
  for (int i = 0; i < 3; ++i)
  {
    EXPECT_NEAR(mean[i], 0.0, 0.05) << i;
    EXPECT_NEAR(var[i], 1.0, 0.06) << i;
  }
}

TEST(NormalizeObservation, Sb3PriorInflatesOnlyTinySpreadsAroundLargeMeans)
{
  NormalizeObservation env(makeGaussian());  // SB3's pseudo-count 1e-4
  env.reset(3);
  const int n = 20001;
  for (int t = 1; t < n; ++t)
    env.step(act(0));
  const RunningMeanStd& s = env.statistics();
  EXPECT_NEAR(s.count(), n + 1e-4, 1e-9);
  EXPECT_NEAR(std::sqrt(s.var()[0]), 2.0, 0.05);
  EXPECT_NEAR(std::sqrt(s.var()[2]), 30.0, 0.8);
  // Dimension 1 (mean -100, std 0.01): the prior's 1e-4 (1 + 100^2) of squared deviation stays in the sum.
  const double predicted = 0.01 * 0.01 + 1e-4 * (1 + 100.0 * 100.0) / n;
  EXPECT_NEAR(s.var()[1], predicted, 0.05 * predicted);
  const auto [mean, var] = normalizedMoments(env, 5000);
  for (int i : {0, 2})
  {
    EXPECT_NEAR(mean[i], 0.0, 0.05) << i;
    EXPECT_NEAR(var[i], 1.0, 0.06) << i;
  }
  EXPECT_NEAR(var[1], 0.01 * 0.01 / predicted, 0.05);
}

TEST(NormalizeObservation, FreezesWhenNotTrainingAndNormalizesWithTheFrozenStatistics)
{
  auto inner = makeGaussian();
  GaussianEnv* g = inner.get();
  NormalizeObservation env(std::move(inner));
  env.reset(1);
  for (int t = 0; t < 100; ++t)
    env.step(act(0));
  env.setTraining(false);
  EXPECT_FALSE(env.training());
  const Eigen::VectorXd mean = env.statistics().mean(), var = env.statistics().var();
  const double count = env.statistics().count();
  g->next_override = vec3(6.0, -100.02, 15.0);
  for (int t = 0; t < 50; ++t)
  {
    const Eigen::VectorXd z = env.step(act(0)).observation;
    // Recomputed here from the formula, not through the wrapper's own normalize().
    const Eigen::VectorXd want =
        ((g->next_override - mean).array() / (var.array() + 1e-8).sqrt()).max(-10.0).min(10.0).matrix();
    EXPECT_TRUE(z.isApprox(want, 1e-14)) << z.transpose() << " vs " << want.transpose();
  }
  EXPECT_TRUE(bitIdentical(env.statistics().mean(), mean));
  EXPECT_TRUE(bitIdentical(env.statistics().var(), var));
  EXPECT_EQ(env.statistics().count(), count);
  env.reset();
  EXPECT_EQ(env.statistics().count(), count) << "reset observations are frozen out too";
  env.setTraining(true);
  env.step(act(0));
  EXPECT_EQ(env.statistics().count(), count + 1);
}

TEST(NormalizeObservation, ClipsAndDeclaresTheClippedBox)
{
  auto inner = makeGaussian();
  GaussianEnv* g = inner.get();
  NormalizeObservation env(std::move(inner), 5.0);
  const Space& space = env.observationSpace();
  ASSERT_EQ(space.dim(), 3);
  EXPECT_TRUE((space.high.array() == 5.0).all() && (space.low.array() == -5.0).all());
  env.reset(0);
  for (int t = 0; t < 1000; ++t)
    env.step(act(0));
  g->next_override = vec3(1e6, -1e6, 0.0);
  const Eigen::VectorXd z = env.step(act(0)).observation;
  EXPECT_EQ(z[0], 5.0);
  EXPECT_EQ(z[1], -5.0);
  EXPECT_THROW(NormalizeObservation(makeGaussian(), 0.0), InvalidArgument);
  EXPECT_THROW(NormalizeObservation(makeGaussian(), 10.0, -1.0), InvalidArgument);
}

TEST(NormalizeObservation, NonFiniteObservationsPassThroughButStayOutOfTheStatistics)
{
  auto inner = makeGaussian();
  GaussianEnv* g = inner.get();
  NormalizeObservation env(std::move(inner));
  env.reset(0);
  env.step(act(0));
  const double count = env.statistics().count();
  g->next_override = vec3(std::nan(""), 1.0, 2.0);
  const Eigen::VectorXd z = env.step(act(0)).observation;
  EXPECT_TRUE(std::isnan(z[0]));
  EXPECT_EQ(env.statistics().count(), count);
  EXPECT_TRUE(env.statistics().mean().allFinite());
}

TEST(NormalizeObservation, StateRoundTripsAndContinuesBitIdentically)
{
  NormalizeObservation env(makeGaussian());
  env.reset(5);
  for (int t = 0; t < 300; ++t)
    env.step(act(0));
  BinaryWriter w;
  env.saveState(w);
  std::vector<Eigen::VectorXd> expected;
  expected.reserve(50);
  for (int t = 0; t < 50; ++t)
    expected.push_back(env.step(act(0)).observation);
  expected.push_back(env.statistics().mean());
  expected.push_back(env.statistics().var());

  NormalizeObservation other(makeGaussian());
  other.reset(77);
  BinaryReader r(w.buffer(), "normalize state");
  other.loadState(r);
  EXPECT_TRUE(r.atEnd());
  std::vector<Eigen::VectorXd> got;
  got.reserve(50);
  for (int t = 0; t < 50; ++t)
    got.push_back(other.step(act(0)).observation);
  got.push_back(other.statistics().mean());
  got.push_back(other.statistics().var());
  EXPECT_TRUE(bitIdentical(expected, got));
  EXPECT_EQ(other.statistics().count(), env.statistics().count());

  // A chain of another shape refuses the data and keeps its statistics.
  NormalizeObservation cart(std::make_unique<CartPole>(0));
  cart.reset(0);
  const Eigen::VectorXd before = cart.statistics().mean();
  BinaryReader r2(w.buffer(), "normalize state");
  EXPECT_THROW(cart.loadState(r2), SerializationError);
  EXPECT_TRUE(bitIdentical(cart.statistics().mean(), before));
}

TEST(Wrappers, StackedChainSavesAndLoadsEveryLayer)
{
  auto make = [](uint64_t seed)
  {
    return std::make_unique<TimeLimit>(
        std::make_unique<NormalizeObservation>(std::make_unique<DiscretizeAction>(std::make_unique<Pendulum>(seed), 7)),
        200);
  };
  auto env = make(1);
  env->reset(10);
  for (int t = 0; t < 120; ++t)
    env->step(act(t % 7));
  BinaryWriter w;
  env->saveState(w);
  auto other = make(2);
  BinaryReader r(w.buffer(), "chain");
  other->loadState(r);
  EXPECT_TRUE(r.atEnd());
  for (int t = 120; t < 200; ++t)
  {
    const StepResult a = env->step(act(t % 5));
    const StepResult b = other->step(act(t % 5));
    ASSERT_TRUE(bitIdentical(a.observation, b.observation)) << t;
    ASSERT_EQ(a.reward, b.reward);
    ASSERT_EQ(a.truncated, b.truncated);
    ASSERT_EQ(a.truncated, t == 199);
  }
  EXPECT_TRUE(bitIdentical(env->reset(), other->reset()));
}
