// The observation history (env_options.history): the stack's layout and bounds, episode starts, an
// interrupted episode, save/load, and refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/observation_history.h"
#include "snake_rl/env/pendulum.h"
#include "test_helpers.h"

using namespace snake_rl;
using namespace snake_rl::env;
using namespace snake_rl::env::test;

namespace
{
/// Pendulum whose steps can be marked interrupted (a ROS sim that died and came back).
class InterruptiblePendulum : public Pendulum
{
public:
  using Pendulum::Pendulum;
  bool interrupt_next = false;
  StepResult step(const Eigen::VectorXd& action) override
  {
    if (!interrupt_next)
      return Pendulum::step(action);
    interrupt_next = false;
    StepResult r;
    r.observation = reset();
    r.interrupted = true;
    return r;
  }
};
}  // namespace

TEST(ObservationHistory, StacksTheLastObservationsAndActionsNewestFirst)
{
  HistoryObservation env(std::make_unique<Pendulum>(3), 2);
  ASSERT_EQ(env.observationSpace().dim(), 3 * 3 + 2 * 1);
  const Eigen::VectorXd s0 = env.reset(5);
  const Eigen::VectorXd o0 = s0.head(3);
  // At the start: o0 three times, zero actions.
  EXPECT_EQ(s0.segment(3, 3), o0);
  EXPECT_EQ(s0.segment(6, 3), o0);
  EXPECT_EQ(s0.tail(2), Eigen::VectorXd::Zero(2));

  Pendulum reference(3);
  EXPECT_TRUE(bitIdentical(reference.reset(5), o0));
  const StepResult r1 = env.step(act(0.5));
  const Eigen::VectorXd o1 = reference.step(act(0.5)).observation;
  const StepResult r2 = env.step(act(-1.5));
  const Eigen::VectorXd o2 = reference.step(act(-1.5)).observation;
  EXPECT_TRUE(bitIdentical(r1.observation.head(3), o1));
  Eigen::VectorXd expected(11);
  expected << o2, o1, o0, -1.5, 0.5;
  EXPECT_TRUE(bitIdentical(r2.observation, expected));
  // A reset starts the stack again.
  const Eigen::VectorXd s = env.reset();
  EXPECT_EQ(s.segment(3, 3), s.head(3));
  EXPECT_EQ(s.tail(2), Eigen::VectorXd::Zero(2));
}

TEST(ObservationHistory, TheSpaceStacksTheInnerBoundsAndActionBounds)
{
  HistoryObservation env(std::make_unique<Pendulum>(0), 1);
  const Space& s = env.observationSpace();
  Pendulum p(0);
  ASSERT_EQ(s.dim(), 3 + 3 + 1);
  EXPECT_EQ(s.low.head(3), p.observationSpace().low);
  EXPECT_EQ(s.high.segment(3, 3), p.observationSpace().high);
  EXPECT_EQ(s.low[6], p.actionSpace().low[0]);
  EXPECT_EQ(s.high[6], p.actionSpace().high[0]);
  EXPECT_EQ(env.actionSpace().dim(), 1);
}

TEST(ObservationHistory, AnInterruptedEpisodeStartsTheStackAgain)
{
  auto inner = std::make_unique<InterruptiblePendulum>(1);
  InterruptiblePendulum* raw = inner.get();
  HistoryObservation env(std::move(inner), 2);
  env.reset(1);
  env.step(act(1.0));
  raw->interrupt_next = true;
  const StepResult r = env.step(act(2.0));
  ASSERT_TRUE(r.interrupted);
  EXPECT_EQ(r.observation.segment(3, 3), r.observation.head(3));  // not the broken episode's past
  EXPECT_EQ(r.observation.tail(2), Eigen::VectorXd::Zero(2));
}

TEST(ObservationHistory, ASavedStateContinuesExactlyAndAnotherLengthIsRefused)
{
  HistoryObservation a(std::make_unique<Pendulum>(2), 3);
  a.reset(2);
  for (int t = 0; t < 17; ++t)
    a.step(act(std::sin(0.3 * t)));
  BinaryWriter out;
  a.saveState(out);
  const std::string bytes = out.release();
  HistoryObservation b(std::make_unique<Pendulum>(9), 3);
  b.reset(9);
  BinaryReader in(bytes, "state");
  b.loadState(in);
  EXPECT_TRUE(in.atEnd());
  for (int t = 17; t < 60; ++t)
  {
    const StepResult ra = a.step(act(std::sin(0.3 * t)));
    const StepResult rb = b.step(act(std::sin(0.3 * t)));
    ASSERT_TRUE(bitIdentical(ra.observation, rb.observation)) << t;
  }
  HistoryObservation c(std::make_unique<Pendulum>(0), 2);
  c.reset(0);
  const Eigen::VectorXd before = c.step(act(0.1)).observation;
  BinaryReader in2(bytes, "state");
  EXPECT_THROW(c.loadState(in2), SerializationError);
  EXPECT_EQ(c.observationSpace().dim(), 3 * 3 + 2);
  // Unchanged: the next step continues from `before`'s stack.
  EXPECT_EQ(c.step(act(0.2)).observation.segment(3, 3), before.head(3));
}

TEST(ObservationHistory, DiscreteActionsAndBadLengthsAreRefused)
{
  EXPECT_NE(invalidArgumentMessage([] { HistoryObservation(std::make_unique<CartPole>(0), 2); }).find("box"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([] { HistoryObservation(std::make_unique<Pendulum>(0), 0); }).find("length"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([] { ObservationHistory(65, 3, 1); }).find("[1, 64]"), std::string::npos);
  ObservationHistory h(2, 3, 1);
  EXPECT_THROW(h.push(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3)), ShapeError);
  EXPECT_THROW(h.reset(Eigen::VectorXd::Zero(4)), ShapeError);
}
