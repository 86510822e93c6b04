// SwimmerSimCore without a master: config checks, the monotonic clock, command checks, automatic and explicit
// resets, pause and mode, the held command of realtime mode, and equality with the in-process Swimmer env.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/env/swimmer.h"
#include "snake_rl/sim/swimmer_sim_core.h"

using snake_rl::ConfigError;
using snake_rl::InvalidArgument;
using snake_rl::ModelError;
using namespace snake_rl::sim;

namespace
{
constexpr uint64_t kPeriodNs = 40000000;  // the default control period, 0.04 s

SimConfig config(int max_episode_steps = 1000, SimMode mode = SimMode::Lockstep)
{
  SimConfig c;
  c.model = std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/swimmer3.urdf";
  c.swimmer.max_episode_steps = max_episode_steps;
  c.swimmer.seed = 11;
  c.mode = mode;
  return c;
}

/// The message of the ConfigError that validate(c) throws, "" if none.
std::string configError(const SimConfig& c)
{
  try
  {
    validate(c);
  }
  catch (const ConfigError& e)
  {
    return e.what();
  }
  return "";
}

std::vector<double> qpos(const SwimmerSimCore& sim)
{
  const mjData* d = sim.swimmer().data();
  return std::vector<double>(d->qpos, d->qpos + sim.swimmer().model()->nq);
}

std::vector<double> action(int k)
{
  return {std::sin(0.3 * k), std::cos(0.2 * k)};
}

// Where fields lie in saveState()'s bytes (Swimmer::saveState: the tag as length + text, nq, nv, na, nu as int32,
// then qpos, qvel, act, qacc_warmstart, ctrl, time as doubles, then the step count as int32).
constexpr size_t kSavedQposAt = sizeof(uint64_t) + sizeof("snake_rl.env.Swimmer/2") - 1 + 4 * sizeof(int32_t);

size_t savedStepCountAt(const SwimmerSimCore& sim)
{
  const mjModel* m = sim.swimmer().model();
  return kSavedQposAt + static_cast<size_t>(m->nq + 2 * m->nv + m->na + m->nu + 1) * sizeof(double);
}

/// `state` with `value`'s bytes written at `at`.
template <typename T>
std::string patched(std::string state, size_t at, T value)
{
  EXPECT_LE(at + sizeof(value), state.size());
  std::memcpy(&state[at], &value, sizeof(value));
  return state;
}
}  // namespace

TEST(SimConfig, BadParamsAreNamed)
{
  EXPECT_EQ(configError(config()), "");
  SimConfig c = config();
  c.realtime_factor = 0;
  EXPECT_NE(configError(c).find("~realtime_factor"), std::string::npos);
  c = config();
  c.command_timeout = -1;
  EXPECT_NE(configError(c).find("~command_timeout"), std::string::npos);
  c = config();
  c.swimmer.timestep = 0;
  EXPECT_NE(configError(c).find("~timestep"), std::string::npos);
  c = config();
  c.swimmer.frame_skip = 0;
  EXPECT_NE(configError(c).find("~frame_skip"), std::string::npos);
  c = config();
  c.swimmer.viscosity = std::nan("");
  EXPECT_NE(configError(c).find("~viscosity"), std::string::npos);
  c = config();
  c.swimmer.density = -1;
  EXPECT_NE(configError(c).find("~density"), std::string::npos);
  c = config();
  c.swimmer.reset_noise_scale = -0.1;
  EXPECT_NE(configError(c).find("~reset_noise_scale"), std::string::npos);
  c = config();
  c.swimmer.max_episode_steps = -1;
  EXPECT_NE(configError(c).find("~max_episode_steps"), std::string::npos);
  EXPECT_THROW(parseSimMode("warp"), ConfigError);
  EXPECT_EQ(parseSimMode("realtime"), SimMode::Realtime);
}

TEST(SwimmerSimCore, MissingUrdfIsAModelError)
{
  SimConfig c = config();
  c.model = "/nonexistent/robot.urdf";
  EXPECT_THROW(SwimmerSimCore sim(c), ModelError);
}

TEST(SwimmerSimCore, ClockStartsAtOnePeriodAndAdvancesOnePeriodPerStep)
{
  SwimmerSimCore sim(config());
  EXPECT_EQ(sim.stampNs(), kPeriodNs);
  for (int k = 0; k < 100; ++k)
  {
    const uint64_t before = sim.stampNs();
    ASSERT_TRUE(sim.step(action(k), 1, true).accepted());
    EXPECT_EQ(sim.stampNs(), before + kPeriodNs);
  }
  EXPECT_EQ(sim.counters().steps, 100u);
}

TEST(SwimmerSimCore, MatchesTheInProcessSwimmerExactly)
{
  const SimConfig c = config();
  SwimmerSimCore sim(c);
  snake_rl::env::Swimmer reference(c.model, c.swimmer);
  sim.reset(5);
  Eigen::VectorXd obs = reference.reset(5);
  EXPECT_EQ(sim.state().observation, obs);
  for (int k = 0; k < 200; ++k)
  {
    const StepOutcome outcome = sim.step(action(k), 1, false);
    const snake_rl::env::StepResult expected = reference.step(Eigen::Vector2d(action(k)[0], action(k)[1]));
    ASSERT_TRUE(outcome.accepted());
    EXPECT_EQ(outcome.reward, expected.reward);
    ASSERT_EQ(sim.state().observation, expected.observation) << "step " << k;
  }
}

TEST(SwimmerSimCore, BadCommandsAreRejectedCountedAndChangeNothing)
{
  SwimmerSimCore sim(config());
  sim.step(action(0), 1, true);
  const std::vector<double> before = qpos(sim);
  const uint64_t stamp = sim.stampNs();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::vector<double>> bad = {{},       {0.1},     {0.1, 0.2, 0.3}, {std::nan(""), 0},
                                                {0, inf}, {-inf, 0}, {1e200, 0}};
  for (const auto& command : bad)
  {
    const StepOutcome outcome = sim.step(command, 1, true);
    EXPECT_FALSE(outcome.accepted());
    EXPECT_EQ(outcome.status, StepStatus::Rejected);
    EXPECT_NE(outcome.message.find("rejected"), std::string::npos) << outcome.message;
  }
  EXPECT_EQ(sim.counters().rejected, bad.size());
  EXPECT_EQ(sim.counters().steps, 1u);
  EXPECT_EQ(qpos(sim), before);
  EXPECT_EQ(sim.stampNs(), stamp);
  EXPECT_NE(sim.checkCommand({0.1}).error.find('2'), std::string::npos);  // says what was expected
}

TEST(SwimmerSimCore, StepsPerCallAreCapped)
{
  // ~step holds the node for its whole call: a huge `steps` is refused, not simulated for minutes.
  SwimmerSimCore sim(config());
  const uint64_t stamp = sim.stampNs();
  const StepOutcome outcome = sim.step(action(0), 4000000000u, false);
  EXPECT_FALSE(outcome.accepted());
  EXPECT_EQ(outcome.status, StepStatus::Rejected);
  EXPECT_NE(outcome.message.find("at most 10000"), std::string::npos) << outcome.message;
  EXPECT_EQ(sim.stampNs(), stamp);
  EXPECT_TRUE(sim.step(action(0), SwimmerSimCore::kMaxStepsPerCall, false).accepted());
}

TEST(SwimmerSimCore, OutOfRangeEffortsAreClampedAndCounted)
{
  SwimmerSimCore a(config());
  SwimmerSimCore b(config());
  const StepOutcome clamped = a.step({3.0, -2.0}, 1, true);
  const StepOutcome limit = b.step({1.0, -1.0}, 1, true);
  EXPECT_TRUE(clamped.accepted());
  EXPECT_NE(clamped.message.find("clamped"), std::string::npos);
  EXPECT_EQ(a.counters().clamped, 1u);
  EXPECT_EQ(b.counters().clamped, 0u);
  EXPECT_EQ(qpos(a), qpos(b));
  EXPECT_EQ(a.state().joint_effort, Eigen::Vector2d(150.0, -150.0));
  // The reward charges the command as sent, as gym's Swimmer does.
  EXPECT_NEAR(limit.reward - clamped.reward, 1e-4 * (9 + 4 - 2), 1e-12);
}

TEST(SwimmerSimCore, AutoResetStartsTheNextEpisodeAtTheSameStamp)
{
  SwimmerSimCore sim(config(5));
  for (int k = 0; k < 4; ++k)
    EXPECT_FALSE(sim.step(action(k), 1, true).reset);
  const Eigen::VectorXd last_obs = sim.state().observation;
  const StepOutcome end = sim.step(action(4), 1, true);
  EXPECT_TRUE(end.truncated);
  EXPECT_FALSE(end.terminated);
  EXPECT_TRUE(end.reset);
  ASSERT_EQ(end.final_observation.size(), 8);
  EXPECT_NE(end.final_observation, last_obs);
  EXPECT_EQ(sim.episode(), 1u);
  EXPECT_EQ(sim.state().episode_step, 0);
  EXPECT_NE(sim.state().observation, end.final_observation);
  EXPECT_EQ(sim.stampNs(), 6 * kPeriodNs);
}

TEST(SwimmerSimCore, WithoutAutoResetTheEpisodeStaysTruncated)
{
  SwimmerSimCore sim(config(5));
  const StepOutcome outcome = sim.step(action(0), 10, false);
  EXPECT_EQ(outcome.steps_taken, 5);
  EXPECT_TRUE(outcome.truncated);
  EXPECT_FALSE(outcome.reset);
  EXPECT_EQ(sim.episode(), 0u);
  EXPECT_EQ(sim.state().observation, outcome.final_observation);
  EXPECT_TRUE(sim.step(action(0), 1, false).truncated);
}

TEST(SwimmerSimCore, MultiStepEqualsRepeatedSingleSteps)
{
  SwimmerSimCore a(config());
  SwimmerSimCore b(config());
  const StepOutcome many = a.step({0.4, -0.7}, 3, false);
  double reward = 0;
  for (int k = 0; k < 3; ++k)
    reward += b.step({0.4, -0.7}, 1, false).reward;
  EXPECT_EQ(many.steps_taken, 3);
  EXPECT_EQ(qpos(a), qpos(b));
  EXPECT_DOUBLE_EQ(many.reward, reward);
  EXPECT_EQ(a.stampNs(), b.stampNs());
}

TEST(SwimmerSimCore, SameSeedSameEpisodeAndExplicitResetAdvancesTheClock)
{
  SwimmerSimCore sim(config());
  sim.reset(3);
  const Eigen::VectorXd first = sim.state().observation;
  const uint64_t stamp = sim.stampNs();
  sim.step(action(0), 1, true);
  sim.reset(3);
  EXPECT_EQ(sim.state().observation, first);
  EXPECT_EQ(sim.stampNs(), stamp + 2 * kPeriodNs);
  sim.reset(std::nullopt);
  EXPECT_NE(sim.state().observation, first);
  EXPECT_EQ(sim.episode(), 3u);
}

TEST(SwimmerSimCore, PauseAndRealtimeModeRefuseSteps)
{
  SwimmerSimCore sim(config());
  sim.setPaused(true);
  const StepOutcome paused = sim.step(action(0), 1, true);
  EXPECT_FALSE(paused.accepted());
  EXPECT_EQ(paused.status, StepStatus::Ignored);
  EXPECT_NE(paused.message.find("paused"), std::string::npos);
  EXPECT_EQ(sim.counters().ignored, 1u);
  EXPECT_EQ(sim.counters().steps, 0u);
  sim.setPaused(false);
  EXPECT_EQ(sim.step(action(0), 1, true).status, StepStatus::Stepped);

  SwimmerSimCore realtime(config(1000, SimMode::Realtime));
  EXPECT_EQ(realtime.step(action(0), 1, true).status, StepStatus::Ignored);
  EXPECT_EQ(realtime.counters().ignored, 1u);
}

TEST(SwimmerSimCore, HeldCommandAppliesUntilTheTimeout)
{
  SwimmerSimCore sim(config(1000, SimMode::Realtime));  // command_timeout 0.5 s
  bool timed_out = false;
  sim.stepHeld(0.0, &timed_out);
  EXPECT_TRUE(timed_out);  // nothing held yet
  EXPECT_EQ(sim.state().joint_effort, Eigen::Vector2d::Zero());
  EXPECT_TRUE(sim.holdCommand({0.5, -0.2}, 10.0).valid);
  EXPECT_FALSE(sim.holdCommand({std::nan(""), 0}, 10.1).valid);  // rejected: the held one stays
  EXPECT_EQ(sim.counters().rejected, 1u);
  EXPECT_TRUE(sim.stepHeld(10.4, &timed_out).accepted());
  EXPECT_FALSE(timed_out);
  EXPECT_TRUE(sim.state().joint_effort.isApprox(Eigen::Vector2d(75.0, -30.0)));
  sim.stepHeld(10.6, &timed_out);
  EXPECT_TRUE(timed_out);
  EXPECT_EQ(sim.state().joint_effort, Eigen::Vector2d::Zero());
  sim.setPaused(true);
  EXPECT_EQ(sim.stepHeld(10.7).status, StepStatus::Ignored);
}

TEST(SwimmerSimCore, SetFluidRejectsBadValuesAndKeepsTheOldOnes)
{
  SwimmerSimCore sim(config());
  EXPECT_THROW(sim.setFluid(-1, 1000), InvalidArgument);
  EXPECT_THROW(sim.setFluid(0.1, std::nan("")), InvalidArgument);
  EXPECT_THROW(sim.setFluid(0.2, -1), InvalidArgument);
  // Refused: neither value changed, in the model the physics reads or in the config get_info reports.
  EXPECT_EQ(sim.swimmer().model()->opt.viscosity, 0.1);
  EXPECT_EQ(sim.swimmer().model()->opt.density, 4000.0);
  EXPECT_EQ(sim.config().swimmer.viscosity, 0.1);
  EXPECT_EQ(sim.config().swimmer.density, 4000.0);
  sim.setFluid(0.2, 1000);
  EXPECT_EQ(sim.swimmer().model()->opt.viscosity, 0.2);
  EXPECT_EQ(sim.swimmer().model()->opt.density, 1000.0);
  EXPECT_EQ(sim.config().swimmer.viscosity, 0.2);
  EXPECT_EQ(sim.config().swimmer.density, 1000);

  // And the physics feels it: the same stroke from the same state ends elsewhere in thinner water.
  const auto stroke_end = [](SwimmerSimCore& core)
  {
    core.reset(5);
    for (int k = 0; k < 50; ++k)
      core.step({1.0, -1.0}, 1, false);
    return core.state().base_pose;
  };
  SwimmerSimCore nominal(config());
  const Eigen::Vector3d thin = stroke_end(sim);
  const Eigen::Vector3d dense = stroke_end(nominal);
  EXPECT_GT((thin - dense).norm(), 1e-3);
}

TEST(SwimmerSimCore, LoadStateRefusesANonFiniteOrNegativeStateAndKeepsTheOld)
{
  // Found by fuzz/sim_command_fuzzer: ~load_state of a saved state with a NaN written over qpos[0] was taken, and
  // the node then published NaN joint states, odom and tf; a negative step count went out as a huge uint32.
  SwimmerSimCore sim(config());
  sim.step(action(0), 3, true);
  const std::string saved = sim.saveState();
  const std::vector<double> before = qpos(sim);
  try
  {
    sim.loadState(patched(saved, kSavedQposAt, std::nan("")));
    FAIL() << "a NaN qpos loaded";
  }
  catch (const snake_rl::SerializationError& e)
  {
    EXPECT_NE(std::string(e.what()).find("qpos[0]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(sim.loadState(patched(saved, kSavedQposAt + 8, std::numeric_limits<double>::infinity())),
               snake_rl::SerializationError);
  try
  {
    sim.loadState(patched(saved, savedStepCountAt(sim), int32_t{-5}));
    FAIL() << "a negative step count loaded";
  }
  catch (const snake_rl::SerializationError& e)
  {
    EXPECT_NE(std::string(e.what()).find("step count -5"), std::string::npos) << e.what();
  }
  EXPECT_EQ(qpos(sim), before);
  EXPECT_EQ(sim.swimmer().stepCount(), 3);
  EXPECT_TRUE(sim.state().observation.allFinite());
  sim.loadState(saved);
  EXPECT_EQ(qpos(sim), before);
}

TEST(SwimmerSimCore, StepCountStopsAtIntMaxInsteadOfOverflowing)
{
  // Found by fuzz/sim_command_fuzzer (UBSan): ~load_state of a state whose step count is INT_MAX, then a step:
  // ++steps_ overflowed (undefined behaviour; in practice the count went negative).
  SwimmerSimCore sim(config(0));  // no step limit: the count is what an endless episode reaches
  const int32_t most = std::numeric_limits<int32_t>::max();
  sim.loadState(patched(sim.saveState(), savedStepCountAt(sim), most));
  ASSERT_EQ(sim.swimmer().stepCount(), most);
  EXPECT_TRUE(sim.step(action(0), 2, false).accepted());
  EXPECT_EQ(sim.swimmer().stepCount(), most);
  EXPECT_EQ(sim.state().episode_step, most);
}

TEST(SwimmerSimCore, HeadFrameCarriesThePrefix)
{
  SimConfig c = config();
  c.frame_prefix = "swimmer_0/";
  EXPECT_EQ(SwimmerSimCore(c).headFrame(), "swimmer_0/base_link");
}

TEST(SwimmerSimCore, DivergenceTruncatesResetsAndIsCounted)
{
  SwimmerSimCore sim(config());
  // A fluid this thick makes the explicit integrator blow up within a few steps.
  sim.setFluid(1e12, 1e12);
  StepOutcome outcome;
  int k = 0;
  for (; k < 50 && !outcome.diverged; ++k)
    outcome = sim.step({1.0, -1.0}, 1, true);
  ASSERT_TRUE(outcome.diverged) << "no divergence in 50 steps";
  EXPECT_TRUE(outcome.truncated);
  EXPECT_TRUE(outcome.reset);
  EXPECT_EQ(outcome.reward, 0.0);
  EXPECT_EQ(sim.counters().divergences, 1u);
  EXPECT_EQ(sim.episode(), 1u);
  EXPECT_TRUE(sim.state().observation.allFinite());
  EXPECT_EQ(sim.stampNs(), (k + 1) * kPeriodNs);
}

TEST(SwimmerSimCore, JointCommandsAreEffortsForMotorsAndTargetsInRadForServos)
{
  SwimmerSimCore motors(config());
  const std::vector<double> command{0.5, -2.0};
  EXPECT_EQ(motors.jointCommandToAction(command), command);

  SimConfig c = config();
  c.swimmer.actuation = "position";
  SwimmerSimCore servos(c);
  const double upper = servos.swimmer().jointUpper()[0];  // +-100 deg: the action is the target over 1.745 rad
  const std::vector<double> action = servos.jointCommandToAction({0.5 * upper, -2.0 * upper});
  EXPECT_DOUBLE_EQ(action[0], 0.5);
  EXPECT_DOUBLE_EQ(action[1], -2.0);  // beyond the range: the command check clamps and counts it
  const std::vector<double> bad = servos.jointCommandToAction({std::nan(""), 0.0});
  EXPECT_TRUE(std::isnan(bad[0]));                           // left for the check to reject
  EXPECT_EQ(servos.jointCommandToAction({0.1}).size(), 1U);  // the wrong length, too
}
