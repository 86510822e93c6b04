// Domain randomization of the swimmer (SwimmerParams dr_*): each switch on its own, what reaches the model,
// the delay line, the observation noise, exact save/load, and refusals.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/swimmer.h"
#include "swimmer_test_util.h"

using namespace snake_rl::env;
using snake_rl::BinaryReader;
using snake_rl::BinaryWriter;
using snake_rl::InvalidArgument;
using snake_rl::SerializationError;
using snake_rl::env::test::contains;
using snake_rl::env::test::travellingWave;
using snake_rl::env::test::urdfPath;

namespace
{
SwimmerParams everyRandomization()
{
  SwimmerParams p;
  p.dr_viscosity_min = 0.25;
  p.dr_viscosity_max = 4.0;
  p.dr_density_min = 0.5;
  p.dr_density_max = 2.0;
  p.dr_gear_min = 0.8;
  p.dr_gear_max = 1.25;
  p.dr_mass_min = 0.7;
  p.dr_mass_max = 1.4;
  p.dr_observation_noise = 0.05;
  p.dr_action_delay_max = 3;
  return p;
}

Eigen::Map<const Eigen::VectorXd> qpos(const Swimmer& s)
{
  return {s.data()->qpos, s.model()->nq};
}
}  // namespace

TEST(DomainRandomization, OffByDefaultAndOnItLeavesTheResetStateAlone)
{
  Swimmer plain(urdfPath("swimmer3"));
  EXPECT_DOUBLE_EQ(plain.domainSample().viscosity_factor, 1.0);
  EXPECT_EQ(plain.domainSample().action_delay, 0);
  // Its draws come from a stream of their own: the reset noise (and so the start state) is the same.
  SwimmerParams p = everyRandomization();
  p.dr_observation_noise = 0.0;
  Swimmer randomized(urdfPath("swimmer3"), p);
  for (uint64_t seed : {1, 2, 3})
  {
    const Eigen::VectorXd a = plain.reset(seed);
    const Eigen::VectorXd b = randomized.reset(seed);
    EXPECT_EQ(a, b) << seed;
    EXPECT_EQ(qpos(plain), qpos(randomized));
    EXPECT_DOUBLE_EQ(plain.model()->opt.viscosity, 0.1);
    EXPECT_NE(randomized.model()->opt.viscosity, 0.1);
  }
}

TEST(DomainRandomization, FactorsAreLogUniformInTheirRangeAndReachTheModel)
{
  Swimmer s(urdfPath("snake5"), everyRandomization());
  const mjModel* m = s.model();
  Swimmer nominal(urdfPath("snake5"));
  const mjModel* m0 = nominal.model();
  int below_one = 0;
  int episodes = 0;
  std::vector<int> delays(4, 0);
  for (uint64_t seed = 0; seed < 400; ++seed)
  {
    s.reset(seed);
    const DomainSample& d = s.domainSample();
    ++episodes;
    below_one += d.viscosity_factor < 1.0 ? 1 : 0;
    ASSERT_GE(d.viscosity_factor, 0.25);
    ASSERT_LE(d.viscosity_factor, 4.0);
    ASSERT_GE(d.density_factor, 0.5);
    ASSERT_LE(d.density_factor, 2.0);
    ASSERT_EQ(d.gear_factors.size(), static_cast<size_t>(m->nu));
    ASSERT_EQ(d.mass_factors.size(), static_cast<size_t>(m->nbody - 1));
    EXPECT_DOUBLE_EQ(m->opt.viscosity, 0.1 * d.viscosity_factor);
    EXPECT_DOUBLE_EQ(m->opt.density, 4000.0 * d.density_factor);
    for (int i = 0; i < m->nu; ++i)
    {
      ASSERT_GE(d.gear_factors[i], 0.8);
      ASSERT_LE(d.gear_factors[i], 1.25);
      EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], m0->actuator_gear[6 * i] * d.gear_factors[i]);
    }
    for (int b = 1; b < m->nbody; ++b)
    {
      const double f = d.mass_factors[b - 1];
      ASSERT_GE(f, 0.7);
      ASSERT_LE(f, 1.4);
      EXPECT_DOUBLE_EQ(m->body_mass[b], m0->body_mass[b] * f);
      for (int k = 0; k < 3; ++k)
        EXPECT_DOUBLE_EQ(m->body_inertia[3 * b + k], m0->body_inertia[3 * b + k] * f);
    }
    // mj_setConst ran: the subtree masses follow the new masses.
    double total = 0.0;
    for (int b = 1; b < m->nbody; ++b)
      total += m->body_mass[b];
    EXPECT_NEAR(m->body_subtreemass[0], total, 1e-9);
    ++delays[static_cast<size_t>(d.action_delay)];
  }
  // Log-uniform over [1/4, 4]: half the draws below 1 (400 draws: 200 +- 10 per standard deviation).
  EXPECT_GT(below_one, 160);
  EXPECT_LT(below_one, 240);
  for (int k = 0; k <= 3; ++k)
    EXPECT_GT(delays[static_cast<size_t>(k)], 60) << "delay " << k;  // uniform over {0..3}: ~100 each
}

TEST(DomainRandomization, AWeakerMotorAppliesLessTorqueAndOtherMassesChangeTheStroke)
{
  SwimmerParams weak;
  weak.dr_gear_min = weak.dr_gear_max = 0.5;
  Swimmer s(urdfPath("swimmer3"), weak);
  s.reset(0);
  s.step(Eigen::VectorXd::Constant(2, 0.6));
  EXPECT_NEAR(s.appliedEffort()[0], 0.5 * 150.0 * 0.6, 1e-9);

  // The same wave on the nominal, a heavier and a lighter snake: mass changes the stroke (the fluid box does not
  // change), so the distances differ.
  const auto distance = [](double mass_factor)
  {
    SwimmerParams p;
    p.dr_mass_min = p.dr_mass_max = mass_factor;
    Swimmer swimmer(urdfPath("swimmer3"), p);
    swimmer.reset(0);
    for (int k = 0; k < 500; ++k)
      swimmer.step(travellingWave(2, k, swimmer.controlPeriod()));
    return swimmer.basePose().x();
  };
  const double nominal = distance(1.0);
  EXPECT_NE(distance(2.0), nominal);
  EXPECT_NE(distance(0.5), nominal);
}

TEST(DomainRandomization, DelayedActionsReachTheMotorsThatManyPeriodsLate)
{
  SwimmerParams p;
  p.dr_action_delay_max = 4;
  Swimmer s(urdfPath("swimmer3"), p);
  int seen_delays = 0;
  for (uint64_t seed = 0; seed < 40 && seen_delays < 3; ++seed)
  {
    s.reset(seed);
    const int delay = s.domainSample().action_delay;
    if (delay == 0)
      continue;
    ++seen_delays;
    std::vector<Eigen::VectorXd> given;
    for (int t = 0; t < 12; ++t)
    {
      const Eigen::VectorXd a = Eigen::VectorXd::Constant(2, 0.05 * (t + 1));
      given.push_back(a);
      s.step(a);
      const Eigen::VectorXd expected = t < delay ? Eigen::VectorXd::Zero(2) : given[static_cast<size_t>(t - delay)];
      EXPECT_EQ(Eigen::Map<const Eigen::VectorXd>(s.data()->ctrl, 2), expected) << "delay " << delay << " t " << t;
    }
  }
  EXPECT_EQ(seen_delays, 3);
}

TEST(DomainRandomization, ObservationNoiseHasItsStdAndTheSimSeesTheSameObservation)
{
  SwimmerParams p;
  p.dr_observation_noise = 0.05;
  Swimmer noisy(urdfPath("swimmer3"), p);
  Swimmer clean(urdfPath("swimmer3"));
  noisy.reset(4);
  clean.reset(4);
  double sum_sq = 0.0;
  int n = 0;
  for (int k = 0; k < 400; ++k)
  {
    const Eigen::VectorXd a = travellingWave(2, k, noisy.controlPeriod());
    const StepResult rn = noisy.step(a);
    const StepResult rc = clean.step(a);
    EXPECT_DOUBLE_EQ(rn.reward, rc.reward);  // the physics is untouched; only what the policy sees is noisy
    EXPECT_EQ(noisy.observation(), rn.observation);
    const Eigen::VectorXd e = rn.observation - rc.observation;
    sum_sq += e.squaredNorm();
    n += static_cast<int>(e.size());
  }
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.05, 0.005);
}

TEST(DomainRandomization, ASavedStateContinuesExactlyWithTheEpisodesDrawsAndDelayLine)
{
  const SwimmerParams p = everyRandomization();
  Swimmer a(urdfPath("snake5"), p);
  a.reset(9);
  const int nu = a.numJoints();
  for (int k = 0; k < 37; ++k)
    a.step(travellingWave(nu, k, a.controlPeriod()));
  BinaryWriter out;
  a.saveState(out);
  const std::string bytes = out.release();

  Swimmer b(urdfPath("snake5"), p);
  b.reset(123);  // another episode's draws, overwritten by the load
  BinaryReader in(bytes, "state");
  b.loadState(in);
  EXPECT_TRUE(in.atEnd());
  EXPECT_DOUBLE_EQ(b.model()->opt.viscosity, a.model()->opt.viscosity);
  EXPECT_EQ(b.domainSample().action_delay, a.domainSample().action_delay);
  EXPECT_EQ(b.observation(), a.observation());
  for (int k = 37; k < 1200; ++k)  // through the episode's end and into the next episode's draws
  {
    const Eigen::VectorXd act = travellingWave(nu, k, a.controlPeriod());
    StepResult ra = a.step(act);
    StepResult rb = b.step(act);
    ASSERT_EQ(ra.observation, rb.observation) << k;
    ASSERT_EQ(ra.reward, rb.reward) << k;
    if (ra.truncated)
    {
      ASSERT_TRUE(rb.truncated);
      ASSERT_EQ(a.reset(), b.reset());
      ASSERT_EQ(a.model()->opt.density, b.model()->opt.density);
    }
  }
}

TEST(DomainRandomization, StatesDoNotCrossBetweenRandomizedAndPlainEnvs)
{
  Swimmer randomized(urdfPath("swimmer3"), everyRandomization());
  Swimmer plain(urdfPath("swimmer3"));
  randomized.reset(1);
  plain.reset(1);
  BinaryWriter writer_randomized;
  randomized.saveState(writer_randomized);
  const std::string from_randomized = writer_randomized.release();
  BinaryWriter writer_plain;
  plain.saveState(writer_plain);
  const std::string from_plain = writer_plain.release();
  const Eigen::VectorXd before = plain.observation();
  try
  {
    BinaryReader in(from_randomized, "state");
    plain.loadState(in);
    FAIL() << "no throw";
  }
  catch (const SerializationError& e)
  {
    EXPECT_TRUE(contains(e.what(), "domain randomization")) << e.what();
  }
  EXPECT_EQ(plain.observation(), before);  // unchanged
  BinaryReader in(from_plain, "state");
  EXPECT_THROW(randomized.loadState(in), SerializationError);
}

TEST(DomainRandomization, BadRangesAreRefusedNamingTheField)
{
  const auto error = [](void (*change)(SwimmerParams&))
  {
    SwimmerParams p;
    change(p);
    try
    {
      validate(p);
    }
    catch (const InvalidArgument& e)
    {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_TRUE(contains(error([](SwimmerParams& p) { p.dr_viscosity_min = 0.0; }), "dr_viscosity_min"));
  EXPECT_TRUE(contains(error([](SwimmerParams& p) { p.dr_density_min = 3.0; }), "dr_density_min"));  // > max
  EXPECT_TRUE(contains(error([](SwimmerParams& p) { p.dr_gear_max = NAN; }), "dr_gear_min"));
  EXPECT_TRUE(contains(error([](SwimmerParams& p) { p.dr_mass_max = 1000.0; }), "dr_mass_min"));
  EXPECT_TRUE(contains(error([](SwimmerParams& p) { p.dr_observation_noise = -1.0; }), "dr_observation_noise"));
  EXPECT_TRUE(contains(error([](SwimmerParams& p) { p.dr_action_delay_max = 101; }), "dr_action_delay_max"));
  EXPECT_EQ(error([](SwimmerParams& p) { p.dr_viscosity_min = 0.25; }), "no error");
}

TEST(DomainRandomization, SetFluidMovesTheNominalFluidTheFactorsApplyTo)
{
  SwimmerParams p;
  p.dr_viscosity_min = 0.5;
  p.dr_viscosity_max = 2.0;
  Swimmer s(urdfPath("swimmer3"), p);
  s.reset(2);
  const double factor = s.domainSample().viscosity_factor;
  s.setFluid(0.3, 3000.0);
  EXPECT_DOUBLE_EQ(s.model()->opt.viscosity, 0.3);  // now, for the rest of the episode
  s.reset(2);
  EXPECT_DOUBLE_EQ(s.domainSample().viscosity_factor, factor);
  EXPECT_DOUBLE_EQ(s.model()->opt.viscosity, 0.3 * factor);
  EXPECT_DOUBLE_EQ(s.model()->opt.density, 3000.0);  // not randomized
}
