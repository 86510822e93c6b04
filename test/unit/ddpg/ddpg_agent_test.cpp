// DDPG agent: network shapes, the actor gradient against finite differences, soft target updates, critic
// targets on termination vs truncation, exploration noise, configuration errors and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "ddpg_test_util.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/running_mean_std.h"
#include "snake_rl/common/worker_pool.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/rl/ddpg_model.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using snake_rl::rl::test::box;
using snake_rl::rl::test::bytesOf;
using snake_rl::rl::test::drive;
using snake_rl::rl::test::pendulumAct;
using snake_rl::rl::test::pendulumObs;
using snake_rl::rl::test::smallConfig;

namespace
{
// A batch of `n` random transitions (observations in [-1, 1], actions in [-1, 1]).
Batch randomBatch(int obs_dim, int act_dim, int n, uint64_t seed)
{
  std::srand(static_cast<unsigned>(seed));
  Batch b;
  b.obs = Eigen::MatrixXf::Random(obs_dim, n);
  b.actions = Eigen::MatrixXf::Random(act_dim, n);
  b.rewards = Eigen::VectorXf::Random(n);
  b.next_obs = Eigen::MatrixXf::Random(obs_dim, n);
  b.terminated = Eigen::VectorXf::Zero(n);
  b.truncated = Eigen::VectorXf::Zero(n);
  b.weights = Eigen::VectorXf::Ones(n);
  b.indices.assign(static_cast<size_t>(n), 0);
  return b;
}

// A config whose loss is smooth (tanh) and whose outputs are not tiny, for gradient checks.
DdpgConfig smoothConfig()
{
  DdpgConfig c = smallConfig("none");
  c.activation = "tanh";
  c.final_layer_init = 0.5;
  return c;
}

std::string configErrorOf(const std::function<void(DdpgConfig&)>& mutate)
{
  DdpgConfig c;
  mutate(c);
  try
  {
    c.validate();
  }
  catch (const ConfigError& e)
  {
    return e.what();
  }
  return "<no error>";
}
}  // namespace

TEST(DdpgLosses, CriticTargetsBootstrapUnlessTerminatedAndSmoothingStaysInTheClipAndTheBox)
{
  const Eigen::VectorXf rewards = Eigen::Vector3f(1.0f, -2.0f, 0.5f);
  const Eigen::VectorXf terminated = Eigen::Vector3f(0.0f, 1.0f, 0.0f);
  Eigen::MatrixXf q_next(1, 3);
  q_next << 4.0f, 100.0f, -1.0f;
  Eigen::MatrixXf targets;
  rl::ddpgCriticTargets(rewards, terminated, q_next, 0.1, 0.5, targets);
  EXPECT_FLOAT_EQ(targets(0, 0), 0.1f + 0.5f * 4.0f);
  EXPECT_FLOAT_EQ(targets(0, 1), -0.2f);  // terminal: no future value
  EXPECT_FLOAT_EQ(targets(0, 2), 0.05f - 0.5f);
  EXPECT_THROW(rl::ddpgCriticTargets(rewards, terminated, Eigen::MatrixXf::Zero(1, 2), 1.0, 0.9, targets), ShapeError);

  Eigen::MatrixXf actions(2, 500);
  actions.row(0).setConstant(0.0f);
  actions.row(1).setConstant(0.95f);
  const Eigen::MatrixXf before = actions;
  Rng rng(3);
  rl::smoothTargetActions(actions, 0.5, 0.2, rng);
  EXPECT_LE((actions - before).cwiseAbs().maxCoeff(), 0.2f + 1e-6f);
  EXPECT_LE(actions.maxCoeff(), 1.0f);
  EXPECT_GT((actions.row(0) - before.row(0)).cwiseAbs().maxCoeff(), 0.15f);  // sigma 0.5: the clip is reached
  EXPECT_FLOAT_EQ(actions.row(1).maxCoeff(), 1.0f);                          // 0.95 + up to 0.2, clamped
}

TEST(DdpgAgent, CriticTakesTheActionAtItsSecondLayer)
{
  DdpgConfig c = smallConfig();
  c.actor_hidden = {20, 30};
  c.critic_hidden = {40, 50};
  DdpgAgent agent(c, box(5, -1, 1), box(3, -2, 2), 1);
  const auto& critic = agent.critic();
  ASSERT_EQ(critic.numLayers(), 3);
  EXPECT_EQ(critic.config().side_input_dim, 3);
  EXPECT_EQ(critic.config().side_input_layer, 1);
  EXPECT_EQ(critic.layer(0).inDim(), 5);  // observation only
  EXPECT_EQ(critic.layer(0).outDim(), 40);
  EXPECT_EQ(critic.layer(1).inDim(), 40 + 3);  // first hidden layer's output plus the action
  EXPECT_EQ(critic.layer(2).inDim(), 50);
  EXPECT_EQ(critic.layer(2).outDim(), 1);
  EXPECT_EQ(critic.layer(2).activation(), nn::Activation::Identity);

  const auto& actor = agent.actor();
  ASSERT_EQ(actor.numLayers(), 3);
  EXPECT_EQ(actor.layer(0).inDim(), 5);
  EXPECT_EQ(actor.layer(2).outDim(), 3);
  EXPECT_EQ(actor.layer(2).activation(), nn::Activation::Tanh);
  EXPECT_EQ(actor.config().side_input_dim, 0);

  // targets start as exact copies
  EXPECT_EQ(agent.actorTarget().params(), actor.params());
  EXPECT_EQ(agent.criticTarget().params(), critic.params());
}

TEST(DdpgAgent, InitializesFinalLayersSmallAndHiddenLayersByFanIn)
{
  DdpgConfig c = smallConfig();
  c.actor_hidden = {200, 200};
  c.critic_hidden = {200, 200};
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 3);
  for (const nn::Mlp<float>* net : {&agent.actor(), &agent.critic()})
  {
    const auto& last = net->layer(net->numLayers() - 1);
    EXPECT_LE(last.weight().cwiseAbs().maxCoeff(), 3e-3f);
    EXPECT_LE(last.bias().cwiseAbs().maxCoeff(), 3e-3f);
    const auto& hidden = net->layer(1);
    const float bound = 1.0f / std::sqrt(static_cast<float>(hidden.inDim()));
    EXPECT_LE(hidden.weight().cwiseAbs().maxCoeff(), bound);
    // spread over the whole range, not squeezed near zero
    EXPECT_GT(hidden.weight().cwiseAbs().maxCoeff(), 0.9f * bound);
  }
}

TEST(DdpgAgent, ActorGradientMatchesFiniteDifferences)
{
  DdpgAgent agent(smoothConfig(), box(3, -1, 1), box(2, -2, 2), 7);
  const Batch b = randomBatch(3, 2, 8, 11);
  Eigen::VectorXf grad;
  const double loss = agent.actorLoss(b.obs, &grad);
  ASSERT_EQ(grad.size(), agent.actor().numParams());
  EXPECT_GT(grad.norm(), 1e-3);
  EXPECT_TRUE(std::isfinite(loss));

  auto params = agent.actorParams();
  const float h = 1e-2f;
  int checked = 0;
  for (Eigen::Index i = 0; i < params.size(); i += 7)  // every layer, weights and biases
  {
    const float saved = params(i);
    params(i) = saved + h;
    const double up = agent.actorLoss(b.obs);
    params(i) = saved - h;
    const double down = agent.actorLoss(b.obs);
    params(i) = saved;
    const double fd = (up - down) / (2.0 * h);
    EXPECT_NEAR(grad(i), fd, 2e-4 + 2e-2 * std::abs(fd)) << "parameter " << i;
    ++checked;
  }
  EXPECT_GT(checked, 50);
  EXPECT_EQ(agent.actorLoss(b.obs), loss);  // restored exactly
}

TEST(DdpgAgent, UpdateMovesTheActorDownTheFiniteDifferenceGradient)
{
  // Adam's first step is -lr * g / (|g| + eps): each parameter moves by lr against the sign of its gradient.
  // The actor's gradient is taken through the critic after the critic's own step, so the reference uses an
  // agent holding the updated critic and the original actor.
  DdpgConfig c = smoothConfig();
  DdpgAgent agent(c, box(3, -1, 1), box(2, -2, 2), 7);
  const Batch b = randomBatch(3, 2, 16, 5);
  const Eigen::VectorXf actor_before = agent.actor().params();
  agent.update(b);
  const Eigen::VectorXf delta = agent.actor().params() - actor_before;

  DdpgAgent reference(c, box(3, -1, 1), box(2, -2, 2), 99);
  {
    const std::string bytes = bytesOf(agent);
    BinaryReader r(bytes, "agent");
    reference.load(r);
  }
  reference.actorParams() = actor_before;
  auto params = reference.actorParams();
  const float h = 1e-2f;
  int checked = 0;
  for (Eigen::Index i = 0; i < params.size(); i += 5)
  {
    const float saved = params(i);
    params(i) = saved + h;
    const double up = reference.actorLoss(b.obs);
    params(i) = saved - h;
    const double down = reference.actorLoss(b.obs);
    params(i) = saved;
    const double fd = (up - down) / (2.0 * h);
    if (std::abs(fd) < 1e-3)
      continue;  // sign not resolvable by finite differences in float
    EXPECT_NEAR(delta(i), -c.actor_lr * (fd > 0 ? 1.0 : -1.0), 0.02 * c.actor_lr) << "parameter " << i;
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

TEST(DdpgAgent, SoftUpdatesTargetsAfterEachGradientStep)
{
  DdpgConfig c = smoothConfig();
  c.tau = 0.1;
  DdpgAgent agent(c, box(3, -1, 1), box(1, -2, 2), 4);
  // Make the targets differ from the online networks first, so the blend is visible.
  agent.update(randomBatch(3, 1, 16, 1));
  agent.update(randomBatch(3, 1, 16, 2));
  const Eigen::VectorXf old_actor_target = agent.actorTarget().params();
  const Eigen::VectorXf old_critic_target = agent.criticTarget().params();
  ASSERT_GT((old_actor_target - agent.actor().params()).norm(), 0.0f);

  agent.update(randomBatch(3, 1, 16, 3));
  EXPECT_EQ(agent.updates(), 3u);
  const Eigen::VectorXf expected_actor = 0.1f * agent.actor().params() + 0.9f * old_actor_target;
  const Eigen::VectorXf expected_critic = 0.1f * agent.critic().params() + 0.9f * old_critic_target;
  for (Eigen::Index i = 0; i < expected_actor.size(); ++i)
    ASSERT_NEAR(agent.actorTarget().params()(i), expected_actor(i), 1e-6f) << i;
  for (Eigen::Index i = 0; i < expected_critic.size(); ++i)
    ASSERT_NEAR(agent.criticTarget().params()(i), expected_critic(i), 1e-6f) << i;
  EXPECT_GT((agent.actorTarget().params() - old_actor_target).norm(), 0.0f);
  EXPECT_GT((agent.criticTarget().params() - agent.critic().params()).norm(), 0.0f);
}

TEST(DdpgAgent, CriticTargetBootstrapsOnTruncationButNotOnTermination)
{
  DdpgConfig c = smoothConfig();
  c.gamma = 0.9;
  c.reward_scale = 2.0;
  DdpgAgent agent(c, box(3, -1, 1), box(1, -2, 2), 8);

  // four transitions into the same next state: neither, terminated, truncated, both
  Batch b = randomBatch(3, 1, 4, 3);
  for (int j = 1; j < 4; ++j)
    b.next_obs.col(j) = b.next_obs.col(0);
  b.rewards << 1.0f, -0.5f, 0.25f, 2.0f;
  b.terminated << 0, 1, 0, 1;
  b.truncated << 0, 0, 1, 1;

  // Q'(s', mu'(s')) computed independently from copies of the target networks
  nn::Mlp<float> actor_target = agent.actorTarget();
  nn::Mlp<float> critic_target = agent.criticTarget();
  const Eigen::MatrixXf next_action = actor_target.forward(b.next_obs.col(0));
  const float q_next = critic_target.forward(b.next_obs.col(0), next_action)(0, 0);
  ASSERT_GT(std::abs(q_next), 1e-2f) << "the test needs a visible bootstrap term";

  Eigen::MatrixXf y;
  agent.criticTargets(b, y);
  ASSERT_EQ(y.rows(), 1);
  ASSERT_EQ(y.cols(), 4);
  EXPECT_NEAR(y(0, 0), 2.0f * 1.0f + 0.9f * q_next, 1e-5f);   // bootstrap
  EXPECT_NEAR(y(0, 1), 2.0f * -0.5f, 1e-6f);                  // terminal: reward only
  EXPECT_NEAR(y(0, 2), 2.0f * 0.25f + 0.9f * q_next, 1e-5f);  // truncated: still bootstraps
  EXPECT_NEAR(y(0, 3), 2.0f * 2.0f, 1e-6f);                   // terminated wins
}

TEST(DdpgAgent, TwinCriticsTargetTakesTheSmallerTargetValue)
{
  DdpgConfig c = smoothConfig();
  c.twin_critics = true;
  c.gamma = 0.9;
  DdpgAgent agent(c, box(3, -1, 1), box(1, -2, 2), 8);
  ASSERT_GT((agent.critic().params() - agent.critic2().params()).norm(), 0.0f) << "the twins start apart";

  const Batch b = randomBatch(3, 1, 32, 5);
  nn::Mlp<float> actor_target = agent.actorTarget();
  nn::Mlp<float> q1 = agent.criticTarget();
  nn::Mlp<float> q2 = agent.critic2Target();
  const Eigen::MatrixXf a = actor_target.forward(b.next_obs);
  const Eigen::MatrixXf v1 = q1.forward(b.next_obs, a);
  const Eigen::MatrixXf v2 = q2.forward(b.next_obs, a);
  int first_smaller = 0;
  Eigen::MatrixXf y;
  agent.criticTargets(b, y);
  for (int j = 0; j < 32; ++j)
  {
    EXPECT_NEAR(y(0, j), b.rewards(j) + 0.9f * std::min(v1(0, j), v2(0, j)), 1e-5f) << j;
    first_smaller += v1(0, j) < v2(0, j) ? 1 : 0;
  }
  // the minimum really switches between the twins on this batch, so both halves of the min were checked
  EXPECT_GT(first_smaller, 0);
  EXPECT_LT(first_smaller, 32);
}

TEST(DdpgAgent, TargetSmoothingNoiseIsClippedAndTheActionStaysInTheBox)
{
  DdpgConfig c = smoothConfig();
  c.gamma = 1.0;         // with zero rewards, y_j = Q'(s', a'_j): the target shows the smoothed action directly
  c.target_noise = 1e3;  // huge noise: a draw inside +-0.3 has odds 2.4e-4 (and the seed is fixed)
  c.target_noise_clip = 0.3;
  DdpgAgent agent(c, box(3, -1, 1), box(1, -2, 2), 8);
  Batch b = randomBatch(3, 1, 64, 6);
  b.rewards.setZero();
  for (int j = 1; j < 64; ++j)
    b.next_obs.col(j) = b.next_obs.col(0);  // one next state: only the noise differs between columns

  nn::Mlp<float> actor_target = agent.actorTarget();
  nn::Mlp<float> critic_target = agent.criticTarget();
  const float mu = actor_target.forward(b.next_obs.col(0))(0, 0);
  auto q_at = [&](float a)
  {
    Eigen::MatrixXf act(1, 1);
    act(0, 0) = a;
    return critic_target.forward(b.next_obs.col(0), act)(0, 0);
  };
  const float lo = std::max(mu - 0.3f, -1.0f);
  const float hi = std::min(mu + 0.3f, 1.0f);
  const float q_lo = q_at(lo);
  const float q_hi = q_at(hi);
  ASSERT_GT(std::abs(q_hi - q_lo), 1e-4f) << "the critic must tell the two clipped actions apart";

  Eigen::MatrixXf y;
  agent.criticTargets(b, y);
  int at_lo = 0, at_hi = 0;
  for (int j = 0; j < 64; ++j)
  {
    const bool lo_hit = std::abs(y(0, j) - q_lo) < 1e-6f;
    const bool hi_hit = std::abs(y(0, j) - q_hi) < 1e-6f;
    EXPECT_TRUE(lo_hit || hi_hit) << "column " << j << ": " << y(0, j) << " is neither clip bound's value";
    at_lo += lo_hit ? 1 : 0;
    at_hi += hi_hit ? 1 : 0;
  }
  EXPECT_GT(at_lo, 10);  // both signs show up often
  EXPECT_GT(at_hi, 10);

  // the draws advance: a second call smooths differently, and a fresh agent with the same seed repeats it
  Eigen::MatrixXf y2;
  agent.criticTargets(b, y2);
  EXPECT_GT((y2 - y).norm(), 0.0f);
  DdpgAgent twin(c, box(3, -1, 1), box(1, -2, 2), 8);
  Eigen::MatrixXf y_again;
  twin.criticTargets(b, y_again);
  EXPECT_EQ(y_again, y);
}

TEST(DdpgAgent, PolicyDelayMovesTheActorAndTargetsOnlyEveryKthStep)
{
  DdpgConfig c = smoothConfig();
  c.twin_critics = true;
  c.policy_delay = 3;
  c.tau = 0.1;
  DdpgAgent agent(c, box(3, -1, 1), box(1, -2, 2), 4);
  for (int k = 1; k <= 6; ++k)
  {
    const Eigen::VectorXf actor = agent.actor().params();
    const Eigen::VectorXf critic = agent.critic().params();
    const Eigen::VectorXf critic2 = agent.critic2().params();
    const Eigen::VectorXf actor_target = agent.actorTarget().params();
    const Eigen::VectorXf critic_target = agent.criticTarget().params();
    const Eigen::VectorXf critic2_target = agent.critic2Target().params();
    agent.update(randomBatch(3, 1, 16, static_cast<uint64_t>(k)));
    EXPECT_EQ(agent.updates(), static_cast<uint64_t>(k));
    EXPECT_GT((agent.critic().params() - critic).norm(), 0.0f) << k;  // both critics learn every step
    EXPECT_GT((agent.critic2().params() - critic2).norm(), 0.0f) << k;
    const bool delayed_step = k % 3 == 0;
    EXPECT_EQ((agent.actor().params() - actor).norm() > 0.0f, delayed_step) << k;
    EXPECT_EQ((agent.actorTarget().params() - actor_target).norm() > 0.0f, delayed_step) << k;
    EXPECT_EQ((agent.criticTarget().params() - critic_target).norm() > 0.0f, delayed_step) << k;
    EXPECT_EQ((agent.critic2Target().params() - critic2_target).norm() > 0.0f, delayed_step) << k;
    if (delayed_step)
    {
      const Eigen::VectorXf expected = 0.1f * agent.critic2().params() + 0.9f * critic2_target;
      EXPECT_LT((agent.critic2Target().params() - expected).cwiseAbs().maxCoeff(), 1e-6f) << k;
    }
  }
}

TEST(DdpgAgent, TwinCriticsOnTwoThreadsComputeTheSameNumbersAsOnOne)
{
  DdpgConfig c = smallConfig("gaussian");
  c.twin_critics = true;
  c.policy_delay = 2;
  c.target_noise = 0.2;
  DdpgAgent serial(c, pendulumObs(), pendulumAct(), 12);
  DdpgAgent parallel(c, pendulumObs(), pendulumAct(), 12);
  WorkerPool pool(2);
  parallel.setWorkerPool(&pool);
  auto env_a = env::makePendulumV0(3);
  auto env_b = env::makePendulumV0(3);
  drive(serial, *env_a, 400);
  drive(parallel, *env_b, 400);
  ASSERT_GT(serial.updates(), 300u);
  EXPECT_EQ(parallel.critic2().params(), serial.critic2().params());
  EXPECT_EQ(parallel.actor().params(), serial.actor().params());
  EXPECT_TRUE(bytesOf(parallel) == bytesOf(serial));
  EXPECT_EQ(parallel.metrics(), serial.metrics());
  parallel.setWorkerPool(nullptr);  // and back to one thread, mid-run
  drive(serial, *env_a, 50);
  drive(parallel, *env_b, 50);
  EXPECT_TRUE(bytesOf(parallel) == bytesOf(serial));
}

TEST(DdpgAgent, Td3OptionsOffLeaveTheSecondCriticUntouched)
{
  DdpgAgent plain(smallConfig("none"), box(3, -1, 1), box(1, -2, 2), 4);
  const Eigen::VectorXf before = plain.critic2().params();
  plain.update(randomBatch(3, 1, 16, 1));
  EXPECT_EQ(plain.critic2().params(), before);
  EXPECT_EQ(plain.metrics().count("losses/q2_loss"), 0u);
}

TEST(DdpgAgent, CriticStepReducesItsLossOnAFixedBatch)
{
  DdpgConfig c = smallConfig("none");
  c.tau = 1e-6;  // targets almost fixed: a regression problem
  c.critic_lr = 1e-2;
  DdpgAgent agent(c, box(3, -1, 1), box(1, -2, 2), 2);
  const Batch b = randomBatch(3, 1, 16, 9);
  agent.update(b);
  const double first = agent.metrics().at("losses/q_loss");
  for (int k = 0; k < 200; ++k)
    agent.update(b);
  EXPECT_LT(agent.metrics().at("losses/q_loss"), 0.1 * first);
}

TEST(DdpgAgent, ActionsStayInTheBoundsAndDeterministicActIsPure)
{
  DdpgConfig c = smallConfig("gaussian");
  c.gaussian_sigma = 5.0;  // large: clipping must keep actions inside
  c.random_steps = 0;
  const env::Space act_space = env::Space::box(Eigen::Vector2d(-1.0, 0.0), Eigen::Vector2d(3.0, 0.5));
  DdpgAgent agent(c, box(3, -1, 1), act_space, 5);
  const Eigen::VectorXd obs = Eigen::Vector3d(0.1, -0.2, 0.3);
  const std::string before = bytesOf(agent);
  const Eigen::VectorXd a1 = agent.predict(obs, false);
  const Eigen::VectorXd a2 = agent.predict(obs, false);
  EXPECT_EQ(a1, a2);
  EXPECT_TRUE(bytesOf(agent) == before) << "deterministic act changed the agent's state";
  // the actor starts near zero output: the middle of the box
  EXPECT_NEAR(a1(0), 1.0, 0.05);
  EXPECT_NEAR(a1(1), 0.25, 0.05);
  for (int k = 0; k < 200; ++k)
  {
    const Eigen::VectorXd a = agent.act(obs);
    EXPECT_TRUE(act_space.contains(a));
    EXPECT_TRUE((a.array() >= act_space.low.array()).all() && (a.array() <= act_space.high.array()).all()) << a;
  }
  EXPECT_TRUE(bytesOf(agent) != before) << "exploring act must advance the noise";
}

TEST(DdpgAgent, RandomStepsActUniformlyOverTheBox)
{
  DdpgConfig c = smallConfig("none");
  c.random_steps = 1000;
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 6);
  const Eigen::VectorXd obs = Eigen::Vector3d(1.0, 0.0, 0.0);
  double lo = 1e9, hi = -1e9, sum = 0.0;
  for (int k = 0; k < 500; ++k)
  {
    const double a = agent.act(obs)(0);
    lo = std::min(lo, a);
    hi = std::max(hi, a);
    sum += a;
  }
  EXPECT_LT(lo, -1.9);
  EXPECT_GT(hi, 1.9);
  EXPECT_NEAR(sum / 500, 0.0, 0.2);
  // the actor's own action is near 0 at init: random actions are not the actor's
  EXPECT_NEAR(agent.predict(obs, false)(0), 0.0, 0.05);
}

TEST(DdpgAgent, OuNoiseIsResetAtEpisodeStart)
{
  DdpgConfig c = smallConfig("ou");
  c.random_steps = 0;
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 9);
  ASSERT_NE(agent.actionNoise(), nullptr);
  EXPECT_EQ(agent.actionNoise()->name(), "ornstein_uhlenbeck");
  const Eigen::VectorXd obs = Eigen::Vector3d(1.0, 0.0, 0.0);
  const double mean_action = agent.predict(obs, false)(0);
  for (int k = 0; k < 50; ++k)
    agent.act(obs);
  const Eigen::VectorXd state = agent.actionNoise()->value();
  EXPECT_GT(state.cwiseAbs().maxCoeff(), 1e-3);
  agent.predict(obs, false);
  EXPECT_EQ(agent.actionNoise()->value(), state) << "deterministic act advanced the noise";
  // the exploring action is the actor's plus the noise, scaled to the torque range (2)
  const double explored = agent.act(obs)(0);
  EXPECT_NEAR(explored, std::clamp(mean_action + 2.0 * agent.actionNoise()->value()(0), -2.0, 2.0), 1e-5);

  agent.episodeStart(0);
  EXPECT_TRUE(agent.actionNoise()->value().isZero(0.0));
}

TEST(DdpgAgent, ParamNoiseShrinksWhenTheDistanceExceedsTheTarget)
{
  DdpgConfig c = smallConfig("param");
  c.param_noise_target = 1e-7;  // every perturbation is farther than this
  c.learning_starts = 100000;   // no training: only the adaptation changes things
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 10);
  EXPECT_EQ(agent.actionNoise(), nullptr);
  EXPECT_DOUBLE_EQ(agent.paramNoiseStddev(), c.param_noise_initial_stddev);
  auto env = env::makePendulumV0(1);
  drive(agent, *env, 100);  // adaptations at steps 20, 30, ..., 100 (the replay needs 16 transitions)
  EXPECT_NEAR(agent.paramNoiseStddev(), c.param_noise_initial_stddev / std::pow(1.01, 9), 1e-12);
  const Metrics m = agent.metrics();
  EXPECT_NEAR(m.at("charts/param_noise_stddev"), agent.paramNoiseStddev(), 1e-15);
  EXPECT_GT(m.at("charts/param_noise_distance"), c.param_noise_target);
}

TEST(DdpgAgent, ParamNoiseGrowsWhenTheDistanceIsBelowTheTarget)
{
  DdpgConfig c = smallConfig("param");
  c.param_noise_target = 10.0;  // actions live in [-1, 1]: never this far apart
  c.learning_starts = 100000;
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 11);
  auto env = env::makePendulumV0(2);
  drive(agent, *env, 100);
  EXPECT_NEAR(agent.paramNoiseStddev(), c.param_noise_initial_stddev * std::pow(1.01, 9), 1e-12);
  EXPECT_LT(agent.metrics().at("charts/param_noise_distance"), 10.0);
}

TEST(DdpgAgent, ParamNoiseActorIsRePerturbedEachEpisodeAndActsOnlyWhileExploring)
{
  DdpgConfig c = smallConfig("param");
  c.random_steps = 0;
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 12);
  const Eigen::VectorXf first = agent.perturbedActor().params();
  EXPECT_GT((first - agent.actor().params()).norm(), 0.0f);
  // the perturbation has the configured stddev
  const double rms = std::sqrt((first - agent.actor().params()).squaredNorm() / first.size());
  EXPECT_NEAR(rms, c.param_noise_initial_stddev, 0.1 * c.param_noise_initial_stddev);
  agent.episodeStart(0);
  EXPECT_GT((agent.perturbedActor().params() - first).norm(), 0.0f);

  const Eigen::VectorXd obs = Eigen::Vector3d(0.3, 0.9, -1.0);
  nn::Mlp<float> perturbed = agent.perturbedActor();
  nn::Mlp<float> actor = agent.actor();
  const Eigen::MatrixXf obs_f = obs.cast<float>();
  EXPECT_NEAR(agent.act(obs)(0), 2.0 * std::clamp<double>(perturbed.forward(obs_f)(0, 0), -1, 1), 1e-5);
  EXPECT_NEAR(agent.predict(obs, false)(0), 2.0 * actor.forward(obs_f)(0, 0), 1e-5);
}

TEST(DdpgAgent, ParamNoiseRePerturbsEveryKStepsWhenAsked)
{
  DdpgConfig c = smallConfig("param");
  c.param_noise_reperturb_every = 5;
  c.learning_starts = 100000;
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 13);
  auto env = env::makePendulumV0(3);
  Eigen::VectorXd obs;
  bool need_reset = true;
  drive(agent, *env, 1, obs, need_reset);  // episodeStart perturbs
  const Eigen::VectorXf p1 = agent.perturbedActor().params();
  drive(agent, *env, 3, obs, need_reset);  // steps 2..4: no change
  EXPECT_EQ(agent.perturbedActor().params(), p1);
  drive(agent, *env, 1, obs, need_reset);  // step 5
  EXPECT_GT((agent.perturbedActor().params() - p1).norm(), 0.0f);
}

TEST(DdpgAgent, TrainsOnlyFromLearningStartsAndEveryTrainFrequencySteps)
{
  DdpgConfig c = smallConfig("ou");
  c.learning_starts = 50;
  c.train_frequency = 4;
  c.gradient_steps = 3;
  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 14);
  auto env = env::makePendulumV0(4);
  drive(agent, *env, 49);
  EXPECT_EQ(agent.updates(), 0u);
  EXPECT_TRUE(agent.metrics().empty());
  drive(agent, *env, 51);  // steps 50..100: training rounds at 52, 56, ..., 100 = 13 rounds
  EXPECT_EQ(agent.updates(), 13u * 3u);
  EXPECT_EQ(agent.stepsObserved(), 100u);
  EXPECT_EQ(agent.replay().size(), 100u);
  const Metrics m = agent.metrics();
  for (const char* key : {"losses/q_loss", "losses/actor_loss", "losses/q_values"})
  {
    ASSERT_TRUE(m.count(key)) << key;
    EXPECT_TRUE(std::isfinite(m.at(key))) << key;
  }
  EXPECT_FALSE(m.count("charts/param_noise_stddev"));
}

TEST(DdpgAgent, StoresActionsInTheActorsUnitsAndNormalizesObservationsFromTraining)
{
  DdpgConfig c = smallConfig("none");
  c.normalize_observations = true;
  c.observation_clip = 3.0;
  c.final_layer_init = 0.5;  // a visible response to the input
  c.learning_starts = 100000;
  const env::Space act_space = env::Space::box(Eigen::VectorXd::Constant(1, 1.0), Eigen::VectorXd::Constant(1, 5.0));
  DdpgAgent agent(c, box(2, -100, 100), act_space, 15);
  const Eigen::VectorXd obs1 = Eigen::Vector2d(10.0, -20.0);
  const Eigen::VectorXd obs2 = Eigen::Vector2d(10.5, -19.0);
  agent.observe(rl::singleEnvStep(obs1, Eigen::VectorXd::Constant(1, 4.0), 1.0, obs2, false, false));
  agent.observe(
      rl::singleEnvStep(obs2, Eigen::VectorXd::Constant(1, 9.0), 1.0, obs1, false, false));  // outside the box: clipped
  EXPECT_FLOAT_EQ(agent.replay().actionAt(0)(0), 0.5f);
  EXPECT_FLOAT_EQ(agent.replay().actionAt(1)(0), 1.0f);
  EXPECT_FLOAT_EQ(agent.replay().obsAt(0)(0), 10.0f);  // raw in the buffer

  // the statistics come from the observed transitions' observations, with SB3's prior
  RunningMeanStd rms(2);
  rms.update(obs1);
  rms.update(obs2);
  nn::Mlp<float> actor = agent.actor();
  for (const Eigen::Vector2d& query : {Eigen::Vector2d(10.2, -19.6), Eigen::Vector2d(12.0, -30.0)})
  {
    const Eigen::MatrixXf normalized = rms.normalize(query, 1e-8, 3.0).cast<float>();
    const double expected = 3.0 + 2.0 * actor.forward(normalized)(0, 0);
    EXPECT_NEAR(agent.predict(query, false)(0), expected, 1e-5) << query.transpose();
  }
  const Eigen::MatrixXf raw = Eigen::Vector2d(12.0, -30.0).cast<float>();
  EXPECT_GT(std::abs(agent.predict(Eigen::Vector2d(12.0, -30.0), false)(0) - (3.0 + 2.0 * actor.forward(raw)(0, 0))),
            1e-3)
      << "the test cannot tell normalized from raw inputs";

  // acting, deterministic or exploring, does not touch the statistics (only observe() does)
  const std::string before = bytesOf(agent);
  agent.predict(Eigen::Vector2d(50.0, 50.0), false);
  EXPECT_TRUE(bytesOf(agent) == before);
  const double query_before = agent.predict(Eigen::Vector2d(10.2, -19.6), false)(0);
  for (int k = 0; k < 10; ++k)
    agent.act(Eigen::Vector2d(50.0, 50.0));
  EXPECT_EQ(agent.predict(Eigen::Vector2d(10.2, -19.6), false)(0), query_before);
}

TEST(DdpgAgent, SameSeedGivesABitIdenticalRun)
{
  for (const std::string noise : {"ou", "gaussian", "param", "none"})
  {
    DdpgConfig c = smallConfig(noise);
    c.normalize_observations = noise == "param";
    DdpgAgent a(c, pendulumObs(), pendulumAct(), 21);
    DdpgAgent b(c, pendulumObs(), pendulumAct(), 21);
    DdpgAgent other(c, pendulumObs(), pendulumAct(), 22);
    auto env_a = env::makePendulumV0(5);
    auto env_b = env::makePendulumV0(5);
    auto env_o = env::makePendulumV0(5);
    drive(a, *env_a, 400);
    drive(b, *env_b, 400);
    drive(other, *env_o, 400);
    EXPECT_GT(a.updates(), 0u);
    EXPECT_TRUE(bytesOf(a) == bytesOf(b)) << noise;
    EXPECT_TRUE(bytesOf(a) != bytesOf(other)) << noise;
  }
}

TEST(DdpgAgent, RejectsDiscreteAndUnboundedSpaces)
{
  const DdpgConfig c = smallConfig();
  const auto build = [&c](const env::Space& obs, const env::Space& act) { DdpgAgent agent(c, obs, act, 1); };
  EXPECT_THROW(build(pendulumObs(), env::Space::discrete(3)), InvalidArgument);
  EXPECT_THROW(build(env::Space::discrete(3), pendulumAct()), InvalidArgument);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(build(pendulumObs(), box(1, -inf, inf)), InvalidArgument);
  EXPECT_THROW(build(pendulumObs(), box(1, 1, 1)), InvalidArgument);
  // unbounded observations are fine
  EXPECT_NO_THROW(build(box(3, -inf, inf), pendulumAct()));

  DdpgAgent agent(c, pendulumObs(), pendulumAct(), 1);
  EXPECT_THROW(agent.predict(Eigen::Vector2d::Zero(), false), ShapeError);
  EXPECT_THROW(agent.predict(Eigen::Vector3d(std::nan(""), 0, 0), false), InvalidArgument);
  EXPECT_THROW(agent.observe(rl::singleEnvStep(Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero(), 0,
                                               Eigen::Vector3d::Zero(), 0, 0)),
               ShapeError);
  EXPECT_THROW(agent.observe(rl::singleEnvStep(Eigen::Vector3d::Zero(), Eigen::VectorXd::Zero(1), std::nan(""),
                                               Eigen::Vector3d::Zero(), false, false)),
               InvalidArgument);
  EXPECT_EQ(agent.stepsObserved(), 0u);
  EXPECT_THROW(agent.adaptParamNoise(), InvalidArgument);  // noise is ou
}

TEST(DdpgConfig, DefaultsAreValid)
{
  EXPECT_NO_THROW(DdpgConfig().validate());
  for (const std::string noise : {"ou", "gaussian", "param", "none"})
    EXPECT_NO_THROW(smallConfig(noise).validate());
}

TEST(DdpgConfig, BadValuesNameTheKey)
{
  struct Case
  {
    const char* key;
    std::function<void(DdpgConfig&)> mutate;
  };
  const std::vector<Case> cases{
      {"agent.actor_hidden[1]",
       [](DdpgConfig& c) {
         c.actor_hidden = {64, 0};
       }},
      {"agent.critic_hidden", [](DdpgConfig& c) { c.critic_hidden = {}; }},
      {"agent.critic_hidden[0]", [](DdpgConfig& c) { c.critic_hidden = {-3}; }},
      {"agent.activation", [](DdpgConfig& c) { c.activation = "sigmoid"; }},
      {"agent.final_layer_init", [](DdpgConfig& c) { c.final_layer_init = 0; }},
      {"agent.actor_lr", [](DdpgConfig& c) { c.actor_lr = -1e-3; }},
      {"agent.critic_lr", [](DdpgConfig& c) { c.critic_lr = std::nan(""); }},
      {"agent.gamma", [](DdpgConfig& c) { c.gamma = 1.5; }},
      {"agent.tau", [](DdpgConfig& c) { c.tau = 0; }},
      {"agent.tau", [](DdpgConfig& c) { c.tau = 1.01; }},
      {"agent.critic_weight_decay", [](DdpgConfig& c) { c.critic_weight_decay = -1; }},
      {"agent.max_grad_norm", [](DdpgConfig& c) { c.max_grad_norm = -0.5; }},
      {"agent.reward_scale", [](DdpgConfig& c) { c.reward_scale = 0; }},
      {"agent.policy_delay", [](DdpgConfig& c) { c.policy_delay = 0; }},
      {"agent.target_noise", [](DdpgConfig& c) { c.target_noise = -0.1; }},
      {"agent.target_noise_clip", [](DdpgConfig& c) { c.target_noise_clip = std::nan(""); }},
      {"agent.buffer_size", [](DdpgConfig& c) { c.buffer_size = 0; }},
      {"agent.batch_size", [](DdpgConfig& c) { c.batch_size = 0; }},
      {"agent.batch_size", [](DdpgConfig& c) { c.buffer_size = 10; }},
      {"agent.train_frequency", [](DdpgConfig& c) { c.train_frequency = 0; }},
      {"agent.gradient_steps", [](DdpgConfig& c) { c.gradient_steps = -1; }},
      {"agent.observation_clip", [](DdpgConfig& c) { c.observation_clip = 0; }},
      {"agent.noise", [](DdpgConfig& c) { c.noise = "pink"; }},
      {"agent.ou_theta", [](DdpgConfig& c) { c.ou_theta = -0.1; }},
      {"agent.ou_theta", [](DdpgConfig& c) { c.ou_theta = 300; }},
      {"agent.ou_sigma", [](DdpgConfig& c) { c.ou_sigma = -0.2; }},
      {"agent.ou_dt", [](DdpgConfig& c) { c.ou_dt = 0; }},
      {"agent.gaussian_sigma", [](DdpgConfig& c) { c.gaussian_sigma = -1; }},
      {"agent.param_noise_initial_stddev", [](DdpgConfig& c) { c.param_noise_initial_stddev = 0; }},
      {"agent.param_noise_target", [](DdpgConfig& c) { c.param_noise_target = -0.2; }},
      {"agent.param_noise_adoption", [](DdpgConfig& c) { c.param_noise_adoption = 1.0; }},
      {"agent.param_noise_adapt_every", [](DdpgConfig& c) { c.param_noise_adapt_every = 0; }},
      {"agent.param_noise_reperturb_every", [](DdpgConfig& c) { c.param_noise_reperturb_every = -1; }},
  };
  for (const Case& k : cases)
  {
    const std::string message = configErrorOf(k.mutate);
    EXPECT_EQ(message.rfind(std::string(k.key) + ": ", 0), 0u)
        << "expected '" << k.key << ": ...', got '" << message << "'";
  }
  EXPECT_EQ(configErrorOf([](DdpgConfig& c) { c.tau = 0; }), "agent.tau: must be in (0, 1], got 0");
  // the constructor validates too
  DdpgConfig c;
  c.gamma = -1;
  EXPECT_THROW({ DdpgAgent agent(c, pendulumObs(), pendulumAct(), 1); }, ConfigError);
}
