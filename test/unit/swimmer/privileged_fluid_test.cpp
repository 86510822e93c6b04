// env::PrivilegedFluid: the swimmer's observation with its fluid now appended and marked as the critic's tail,
// following randomized episodes and run-time changes, stateless across save/load, and refused where there is no
// in-process fluid.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/observation_history.h"
#include "snake_rl/env/privileged_fluid.h"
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
SwimmerParams randomizedFluid()
{
  SwimmerParams p;
  p.dr_viscosity_min = 0.25;
  p.dr_viscosity_max = 4.0;
  p.dr_density_min = 0.5;
  p.dr_density_max = 2.0;
  return p;
}
}  // namespace

TEST(PrivilegedFluid, AppendsTheEpisodesLogFluidFactorsAsAPrivilegedTail)
{
  const SwimmerParams p = randomizedFluid();
  auto owned = std::make_unique<Swimmer>(urdfPath("swimmer3"), p);
  Swimmer* swimmer = owned.get();
  Swimmer reference(urdfPath("swimmer3"), p);
  PrivilegedFluid env(std::move(owned));
  const Space& space = env.observationSpace();
  ASSERT_EQ(space.dim(), reference.observationSpace().dim() + 2);
  EXPECT_EQ(space.privileged, 2);
  EXPECT_EQ(reference.observationSpace().privileged, 0);
  EXPECT_TRUE(std::isinf(space.low[space.dim() - 1]) && std::isinf(space.high[space.dim() - 2]));

  for (uint64_t seed : {1, 2, 3})
  {
    const Eigen::VectorXd obs = env.reset(seed);
    const Eigen::VectorXd inner = reference.reset(seed);
    ASSERT_EQ(obs.head(inner.size()), inner);
    const DomainSample& drawn = swimmer->domainSample();
    EXPECT_NE(drawn.viscosity_factor, 1.0);
    EXPECT_DOUBLE_EQ(obs[inner.size()], std::log(drawn.viscosity_factor)) << seed;
    EXPECT_DOUBLE_EQ(obs[inner.size() + 1], std::log(drawn.density_factor)) << seed;
    for (int t = 0; t < 5; ++t)
    {
      const Eigen::VectorXd a = travellingWave(2, t, swimmer->controlPeriod());
      const StepResult r = env.step(a);
      const StepResult rr = reference.step(a);
      ASSERT_EQ(r.observation.head(inner.size()), rr.observation);
      ASSERT_EQ(r.reward, rr.reward);
      EXPECT_EQ(r.observation.tail(2), obs.tail(2));  // the episode's fluid
    }
  }

  // A run-time change shows at the next step; a fluid set to 0 gives the clip, not -inf.
  swimmer->setFluid(0.4, 1000.0);
  Eigen::VectorXd tail = env.step(Eigen::VectorXd::Zero(2)).observation.tail(2);
  EXPECT_DOUBLE_EQ(tail[0], std::log(4.0));
  EXPECT_DOUBLE_EQ(tail[1], std::log(0.25));
  EXPECT_EQ(env.fluidFeatures(), Eigen::Vector2d(std::log(4.0), std::log(0.25)));
  swimmer->setFluid(0.0, 4000.0);
  tail = env.step(Eigen::VectorXd::Zero(2)).observation.tail(2);
  EXPECT_EQ(tail[0], -PrivilegedFluid::kLogClip);
  EXPECT_DOUBLE_EQ(tail[1], 0.0);
}

TEST(PrivilegedFluid, ASavedStateContinuesWithTheSameFluid)
{
  PrivilegedFluid a(std::make_unique<Swimmer>(urdfPath("swimmer3"), randomizedFluid()));
  PrivilegedFluid b(std::make_unique<Swimmer>(urdfPath("swimmer3"), randomizedFluid()));
  a.reset(7);
  for (int t = 0; t < 10; ++t)
    a.step(travellingWave(2, t, 0.04));
  b.reset(8);  // another fluid
  BinaryWriter w;
  a.saveState(w);
  const std::string bytes = w.release();
  BinaryReader in(bytes, "state");
  b.loadState(in);
  EXPECT_EQ(b.fluidFeatures(), a.fluidFeatures());
  for (int t = 10; t < 20; ++t)
  {
    const Eigen::VectorXd act = travellingWave(2, t, 0.04);
    ASSERT_EQ(a.step(act).observation, b.step(act).observation) << t;
  }
}

TEST(PrivilegedFluid, IsRefusedWithoutAnInProcessFluid)
{
  try
  {
    PrivilegedFluid bad(std::make_unique<CartPole>(1));
    FAIL() << "a cart-pole has no fluid";
  }
  catch (const InvalidArgument& e)
  {
    EXPECT_TRUE(contains(e.what(), "not an in-process swimmer")) << e.what();
  }
  SwimmerParams ground;
  ground.medium = "ground";
  ground.timestep = 0.001;
  ground.frame_skip = 40;
  try
  {
    PrivilegedFluid bad(std::make_unique<Swimmer>(urdfPath("swimmer3"), ground));
    FAIL() << "the ground has no fluid";
  }
  catch (const InvalidArgument& e)
  {
    EXPECT_TRUE(contains(e.what(), "ground")) << e.what();
  }
  SwimmerParams still;
  still.density = 0.0;
  EXPECT_THROW(PrivilegedFluid(std::make_unique<Swimmer>(urdfPath("swimmer3"), still)), InvalidArgument);
  // Below a history wrapper it finds the swimmer; a second tail is refused.
  auto wrapped = std::make_unique<PrivilegedFluid>(
      std::make_unique<HistoryObservation>(std::make_unique<Swimmer>(urdfPath("swimmer3")), 2));
  EXPECT_EQ(wrapped->observationSpace().privileged, 2);
  EXPECT_THROW(PrivilegedFluid(std::move(wrapped)), InvalidArgument);
}
