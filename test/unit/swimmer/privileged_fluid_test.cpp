// SwimmerParams::privileged_fluid: the swimmer's observation ends in its fluid now, marked as the critic's tail;
// it follows randomized episodes and run-time changes, leaves the task's entries (noise included) as they were,
// stays the tail under an observation history, resumes exactly, and is refused where there is no fluid.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/observation_history.h"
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
SwimmerParams randomizedFluid(bool privileged)
{
  SwimmerParams p;
  p.dr_viscosity_min = 0.25;
  p.dr_viscosity_max = 4.0;
  p.dr_density_min = 0.5;
  p.dr_density_max = 2.0;
  p.dr_observation_noise = 0.01;
  p.privileged_fluid = privileged;
  return p;
}
}  // namespace

TEST(PrivilegedFluid, TheObservationEndsInTheLogFluidFactorsMarkedAsThePrivilegedTail)
{
  Swimmer swimmer(urdfPath("swimmer3"), randomizedFluid(true));
  Swimmer reference(urdfPath("swimmer3"), randomizedFluid(false));
  const Space& space = swimmer.observationSpace();
  const int n = reference.observationSpace().dim();
  ASSERT_EQ(space.dim(), n + 2);
  EXPECT_EQ(space.privileged, 2);
  EXPECT_EQ(reference.observationSpace().privileged, 0);
  EXPECT_EQ(space.high[n], kPrivilegedFluidClip);

  for (uint64_t seed : {1, 2, 3})
  {
    const Eigen::VectorXd obs = swimmer.reset(seed);
    const Eigen::VectorXd inner = reference.reset(seed);
    ASSERT_EQ(obs.head(n), inner);  // the same state, the same noise
    const DomainSample& drawn = swimmer.domainSample();
    EXPECT_NE(drawn.viscosity_factor, 1.0);
    EXPECT_DOUBLE_EQ(obs[n], std::log(drawn.viscosity_factor)) << seed;
    EXPECT_DOUBLE_EQ(obs[n + 1], std::log(drawn.density_factor)) << seed;
    for (int t = 0; t < 5; ++t)
    {
      const Eigen::VectorXd a = travellingWave(2, t, swimmer.controlPeriod());
      const StepResult r = swimmer.step(a);
      const StepResult rr = reference.step(a);
      ASSERT_EQ(r.observation.head(n), rr.observation);
      ASSERT_EQ(r.reward, rr.reward);
      EXPECT_EQ(r.observation.tail(2), obs.tail(2));  // the episode's fluid
    }
    EXPECT_EQ(swimmer.observation().head(n), reference.observation());
  }

  // A run-time change shows at the next step against the configured fluid; a fluid set to 0 gives the clip.
  swimmer.setFluid(0.4, 1000.0);
  Eigen::VectorXd tail = swimmer.step(Eigen::VectorXd::Zero(2)).observation.tail(2);
  EXPECT_DOUBLE_EQ(tail[0], std::log(4.0));
  EXPECT_DOUBLE_EQ(tail[1], std::log(0.25));
  EXPECT_EQ(swimmer.observation().tail(2), tail);
  swimmer.setFluid(0.0, 4000.0);
  tail = swimmer.step(Eigen::VectorXd::Zero(2)).observation.tail(2);
  EXPECT_EQ(tail[0], -kPrivilegedFluidClip);
  EXPECT_DOUBLE_EQ(tail[1], 0.0);
}

TEST(PrivilegedFluid, AHistoryStacksTheTaskEntriesAndKeepsTheCurrentTailLast)
{
  auto owned = std::make_unique<Swimmer>(urdfPath("swimmer3"), randomizedFluid(true));
  Swimmer* swimmer = owned.get();
  HistoryObservation env(std::move(owned), 2);
  auto plain_owned = std::make_unique<Swimmer>(urdfPath("swimmer3"), randomizedFluid(false));
  Swimmer* plain_swimmer = plain_owned.get();
  HistoryObservation plain(std::move(plain_owned), 2);
  const int n = plain.observationSpace().dim();
  ASSERT_EQ(env.observationSpace().dim(), n + 2);
  EXPECT_EQ(env.observationSpace().privileged, 2);
  Eigen::VectorXd obs = env.reset(4);
  ASSERT_EQ(obs.head(n), plain.reset(4));
  for (int t = 0; t < 6; ++t)
  {
    const Eigen::VectorXd a = travellingWave(2, t, 0.04);
    if (t == 3)
    {
      swimmer->setFluid(0.2, 4000.0);
      plain_swimmer->setFluid(0.2, 4000.0);
    }
    obs = env.step(a).observation;
    ASSERT_EQ(obs.head(n), plain.step(a).observation) << t;
    ASSERT_EQ(obs.tail(2), swimmer->fluidFeatures()) << t;
  }
  EXPECT_DOUBLE_EQ(obs[n], std::log(2.0));
}

TEST(PrivilegedFluid, ASavedStateContinuesWithTheSameFluid)
{
  Swimmer a(urdfPath("swimmer3"), randomizedFluid(true));
  Swimmer b(urdfPath("swimmer3"), randomizedFluid(true));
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
  EXPECT_EQ(b.observation(), a.observation());
  for (int t = 10; t < 20; ++t)
  {
    const Eigen::VectorXd act = travellingWave(2, t, 0.04);
    ASSERT_EQ(a.step(act).observation, b.step(act).observation) << t;
  }
}

TEST(PrivilegedFluid, IsRefusedWithoutAFluid)
{
  SwimmerParams ground;
  ground.medium = "ground";
  ground.timestep = 0.001;
  ground.frame_skip = 40;
  ground.privileged_fluid = true;
  try
  {
    Swimmer bad(urdfPath("swimmer3"), ground);
    FAIL() << "the ground has no fluid";
  }
  catch (const InvalidArgument& e)
  {
    EXPECT_TRUE(contains(e.what(), "privileged_fluid")) << e.what();
    EXPECT_TRUE(contains(e.what(), "ground")) << e.what();
  }
  SwimmerParams still;
  still.density = 0.0;
  still.privileged_fluid = true;
  EXPECT_THROW(Swimmer(urdfPath("swimmer3"), still), InvalidArgument);
}
