// DqnAgent behaviour: TD targets (plain and double), the dueling head, the epsilon schedule, greedy acting
// without random draws, priorities from |TD|, config and space checks, determinism and exact checkpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dqn_test_util.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/dqn_agent.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using rl::test::agentBytes;
using rl::test::boxSpace;
using rl::test::CartPoleDriver;
using rl::test::networkBytes;
using rl::test::smallTrainingConfig;
using rl::test::tinyConfig;

namespace
{
// A batch of three transitions from a 1-d state: plain, terminated, truncated.
Batch threeTransitions()
{
  Batch b;
  b.obs = Eigen::MatrixXf::Zero(1, 3);
  b.actions = Eigen::MatrixXf::Zero(1, 3);
  b.next_obs.resize(1, 3);
  b.next_obs << 1.0f, 1.0f, 2.0f;
  b.rewards.resize(3);
  b.rewards << 1.0f, 1.0f, 0.5f;
  b.terminated.resize(3);
  b.terminated << 0.0f, 1.0f, 0.0f;
  b.truncated.resize(3);
  b.truncated << 0.0f, 0.0f, 1.0f;
  b.weights = Eigen::VectorXf::Ones(3);
  b.indices = {0, 1, 2};
  return b;
}

// Linear Q networks on a 1-d state, Q(s) = W s: the online network ranks action 1 first (W = [1, 2]), the target
// network action 0 (W = [5, 3]). So for s' > 0 the double target uses Q_target(s', 1) = 3 s', plain DQN 5 s'.
void setDisagreeingNetworks(DqnAgent& agent)
{
  agent.onlineNetwork().params() << 1.0f, 2.0f, 0.0f, 0.0f;  // W (2 x 1), then b (2)
  agent.targetNetwork().params() << 5.0f, 3.0f, 0.0f, 0.0f;
}

template <typename F>
std::string configErrorOf(F&& f)
{
  try
  {
    f();
  }
  catch (const ConfigError& e)
  {
    return e.what();
  }
  return "";
}
}  // namespace

// ---- targets ----

TEST(DqnTargets, DoubleDqnUsesOnlineArgmaxAndTargetValue)
{
  DqnConfig c = tinyConfig();
  c.double_dqn = true;
  c.gamma = 0.5;
  DqnAgent agent(c, boxSpace(1), env::Space::discrete(2), 1);
  setDisagreeingNetworks(agent);
  Eigen::VectorXf t;
  agent.computeTargets(threeTransitions(), t);
  ASSERT_EQ(t.size(), 3);
  EXPECT_FLOAT_EQ(t(0), 1.0f + 0.5f * 3.0f);         // Q_target(s'=1, argmax_online = 1) = 3
  EXPECT_FLOAT_EQ(t(1), 1.0f);                       // terminated: no bootstrap
  EXPECT_FLOAT_EQ(t(2), 0.5f + 0.5f * 3.0f * 2.0f);  // truncated: bootstraps from s' = 2
}

TEST(DqnTargets, PlainDqnUsesTargetMax)
{
  DqnConfig c = tinyConfig();
  c.gamma = 0.5;
  DqnAgent agent(c, boxSpace(1), env::Space::discrete(2), 1);
  setDisagreeingNetworks(agent);
  Eigen::VectorXf t;
  agent.computeTargets(threeTransitions(), t);
  ASSERT_EQ(t.size(), 3);
  EXPECT_FLOAT_EQ(t(0), 1.0f + 0.5f * 5.0f);
  EXPECT_FLOAT_EQ(t(1), 1.0f);
  EXPECT_FLOAT_EQ(t(2), 0.5f + 0.5f * 5.0f * 2.0f);
}

TEST(DqnLoss, GradientIsTheLossDerivativeAtTheTakenActionsAndZeroElsewhere)
{
  // Three transitions over three actions; the loss's gradient against central differences in Q(s, a).
  Batch batch;
  batch.actions.resize(1, 3);
  batch.actions << 2.0f, 0.0f, 1.0f;
  batch.weights.resize(3);
  batch.weights << 1.0f, 0.5f, 2.0f;
  Eigen::MatrixXf q(3, 3);
  q << 0.1f, -2.0f, 0.3f,  //
      0.4f, 0.5f, 4.0f,    //
      -1.5f, 0.2f, 0.9f;
  const Eigen::VectorXf targets = Eigen::Vector3f(0.5f, 0.4f, 1.2f);
  for (const char* loss : {"huber", "mse"})
  {
    DqnConfig c = tinyConfig();
    c.loss = loss;
    c.huber_delta = 1.0;
    DqnLossWork work;
    Eigen::MatrixXf grad;
    dqnLoss(c, q, batch, targets, work, grad);
    ASSERT_EQ(grad.rows(), 3);
    ASSERT_EQ(grad.cols(), 3);
    for (Eigen::Index j = 0; j < 3; ++j)
      for (Eigen::Index a = 0; a < 3; ++a)
      {
        if (a != static_cast<Eigen::Index>(batch.actions(0, j)))
        {
          EXPECT_EQ(grad(a, j), 0.0f) << loss << ": an action not taken got a gradient";
          continue;
        }
        EXPECT_FLOAT_EQ(work.q_taken(0, j), q(a, j));
        const float h = 1e-2f;
        Eigen::MatrixXf up = q, down = q, g;
        up(a, j) += h;
        down(a, j) -= h;
        DqnLossWork w;
        const float numeric = (dqnLoss(c, up, batch, targets, w, g) - dqnLoss(c, down, batch, targets, w, g)) / (2 * h);
        EXPECT_NEAR(grad(a, j), numeric, 1e-3f) << loss << " transition " << j;
      }
  }
}

TEST(DqnTargets, UpdateMovesQOfTheTakenActionTowardsTheTarget)
{
  // A batch of one transition repeated: only Q(s, a) of the taken action may change.
  DqnConfig c = tinyConfig();
  c.batch_size = 4;
  c.learning_rate = 0.01;
  c.gamma = 0.0;  // target = reward
  DqnAgent agent(c, boxSpace(2), env::Space::discrete(3), 1);
  const Eigen::Vector2d s(0.5, -1.0);
  agent.observe(rl::singleEnvStep(s, Eigen::VectorXd::Constant(1, 2.0), 10.0, s, true, false));
  const Eigen::VectorXd before = agent.qValues(s);
  for (int i = 0; i < 20; ++i)
    agent.update();
  const Eigen::VectorXd after = agent.qValues(s);
  EXPECT_LT(std::abs(after(2) - 10.0), std::abs(before(2) - 10.0));
  // A linear network shares no weights between actions: the other two outputs do not move.
  EXPECT_DOUBLE_EQ(after(0), before(0));
  EXPECT_DOUBLE_EQ(after(1), before(1));
}

// ---- network ----

TEST(DqnNetwork, DuelingHeadGivesValuePlusCenteredAdvantage)
{
  DqnConfig c = tinyConfig();
  c.dueling = true;
  DqnAgent agent(c, boxSpace(2), env::Space::discrete(3), 7);
  auto& net = agent.onlineNetwork();
  ASSERT_EQ(net.config().head, nn::Head::Dueling);
  // One dueling layer: W ((1 + 3) x 2), then b (4); row 0 is V, rows 1..3 are A.
  ASSERT_EQ(net.numParams(), 4 * 2 + 4);
  Eigen::Map<Eigen::MatrixXf> w(net.params().data(), 4, 2);
  Eigen::Map<Eigen::VectorXf> b(net.params().data() + 8, 4);
  w << 0.5f, -1.0f, 1.0f, 2.0f, -0.5f, 0.25f, 3.0f, 1.0f;  // column-major fill of W (4 x 2)
  b << 0.1f, 0.2f, -0.3f, 0.4f;
  const Eigen::Vector2d s(0.7, -0.2);
  const Eigen::VectorXf va = w * s.cast<float>() + b;
  const float mean_a = va.tail(3).mean();
  const Eigen::VectorXd q = agent.qValues(s);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(q(i), va(0) + va(1 + i) - mean_a, 1e-5) << "action " << i;
  EXPECT_NEAR(q.mean(), va(0), 1e-5);  // mean(A) is subtracted: Q averages to V
}

TEST(DqnNetwork, BuildsTheConfiguredArchitecture)
{
  DqnConfig c = tinyConfig();
  c.hidden_sizes = {8, 5};
  c.activation = "tanh";
  DqnAgent plain(c, boxSpace(4), env::Space::discrete(2), 1);
  EXPECT_EQ(plain.onlineNetwork().config().describe(), nn::MlpConfig({{4, 8, 5, 2}, nn::Activation::Tanh}).describe());
  EXPECT_EQ(plain.onlineNetwork().numParams(), (4 * 8 + 8) + (8 * 5 + 5) + (5 * 2 + 2));
  c.dueling = true;
  DqnAgent dueling(c, boxSpace(4), env::Space::discrete(2), 1);
  EXPECT_EQ(dueling.onlineNetwork().config().head, nn::Head::Dueling);
  EXPECT_EQ(dueling.onlineNetwork().numParams(), (4 * 8 + 8) + (8 * 5 + 5) + (5 * 3 + 3));
  // The target network starts as an exact copy.
  EXPECT_EQ(networkBytes(dueling.onlineNetwork()), networkBytes(dueling.targetNetwork()));
}

// ---- exploration ----

TEST(DqnExploration, EpsilonDecaysLinearlyThenStays)
{
  DqnConfig c = tinyConfig();
  c.epsilon_start = 1.0;
  c.epsilon_end = 0.1;
  c.epsilon_decay_steps = 100;
  DqnAgent agent(c, boxSpace(1), env::Space::discrete(2), 1);
  EXPECT_DOUBLE_EQ(agent.epsilonAt(0), 1.0);
  EXPECT_DOUBLE_EQ(agent.epsilonAt(25), 0.775);
  EXPECT_DOUBLE_EQ(agent.epsilonAt(50), 0.55);
  EXPECT_DOUBLE_EQ(agent.epsilonAt(100), 0.1);
  EXPECT_DOUBLE_EQ(agent.epsilonAt(100000), 0.1);
  // The schedule follows the observed steps.
  EXPECT_DOUBLE_EQ(agent.epsilon(), 1.0);
  const Eigen::VectorXd s = Eigen::VectorXd::Zero(1);
  for (int i = 0; i < 50; ++i)
    agent.observe(rl::singleEnvStep(s, Eigen::VectorXd::Zero(1), 0.0, s, false, false));
  EXPECT_DOUBLE_EQ(agent.epsilon(), 0.55);
}

TEST(DqnExploration, EpsilonIsConstantWhenStartEqualsEnd)
{
  DqnConfig c = tinyConfig();
  c.epsilon_start = c.epsilon_end = 0.1;
  c.epsilon_decay_steps = 1000;
  DqnAgent agent(c, boxSpace(1), env::Space::discrete(2), 1);
  for (uint64_t step : {0, 1, 500, 999, 1000, 123456})
    EXPECT_DOUBLE_EQ(agent.epsilonAt(step), 0.1) << step;
  c.epsilon_start = 1.0;
  c.epsilon_decay_steps = 0;  // no decay: the end value from the start
  DqnAgent no_decay(c, boxSpace(1), env::Space::discrete(2), 1);
  EXPECT_DOUBLE_EQ(no_decay.epsilonAt(0), 0.1);
}

TEST(DqnExploration, GreedyActIsDeterministicAndDrawsNothing)
{
  DqnConfig c = smallTrainingConfig();
  DqnAgent agent(c, boxSpace(4), env::Space::discrete(2), 3);
  CartPoleDriver driver(3);
  driver.run(agent, 100);  // some updates, so the network is not at its initial state
  const std::string before = agentBytes(agent);
  Rng rng(11);
  std::vector<Eigen::VectorXd> states;
  std::vector<double> first;
  for (int i = 0; i < 50; ++i)
  {
    states.emplace_back(
        Eigen::Vector4d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -0.2, 0.2), uniform(rng, -1, 1)));
    first.push_back(agent.predict(states.back(), false)(0));
  }
  for (int i = 0; i < 50; ++i)
  {
    const Eigen::VectorXd q = agent.qValues(states[i]);
    Eigen::Index best;
    q.maxCoeff(&best);
    EXPECT_EQ(agent.predict(states[i], false)(0), first[i]);
    EXPECT_EQ(first[i], static_cast<double>(best));
  }
  EXPECT_EQ(agentBytes(agent), before) << "greedy act changed the agent's state (an RNG draw?)";
  agent.act(states[0]);
  EXPECT_NE(agentBytes(agent), before) << "exploring act drew nothing from the agent's RNG";
}

TEST(DqnExploration, EpsilonOneIsUniformAndEpsilonZeroIsGreedy)
{
  DqnConfig c = tinyConfig();
  c.epsilon_start = c.epsilon_end = 1.0;
  DqnAgent random_agent(c, boxSpace(1), env::Space::discrete(4), 5);
  std::map<int, int> counts;
  const Eigen::VectorXd s = Eigen::VectorXd::Constant(1, 0.3);
  const int n = 4000;
  for (int i = 0; i < n; ++i)
    ++counts[static_cast<int>(random_agent.act(s)(0))];
  ASSERT_EQ(counts.size(), 4u);
  for (const auto& kv : counts)
    EXPECT_NEAR(kv.second, n / 4.0, 5 * std::sqrt(n * 0.25 * 0.75)) << "action " << kv.first;

  c.epsilon_start = c.epsilon_end = 0.0;
  DqnAgent greedy(c, boxSpace(1), env::Space::discrete(4), 5);
  for (int i = 0; i < 100; ++i)
  {
    const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.05 * i - 2.5);
    EXPECT_EQ(greedy.act(x)(0), greedy.predict(x, false)(0));
  }
}

// ---- prioritized replay ----

TEST(DqnPrioritized, UpdateSetsPrioritiesFromAbsoluteTdErrors)
{
  DqnConfig c = tinyConfig();
  c.prioritized = true;
  c.prioritized_alpha = 0.7;
  c.prioritized_epsilon = 1e-3;
  c.batch_size = 16;
  c.hidden_sizes = {8};
  DqnAgent agent(c, boxSpace(4), env::Space::discrete(2), 9);
  CartPoleDriver driver(9);
  driver.run(agent, 60);
  PrioritizedReplayBuffer* per = agent.prioritizedReplay();
  ASSERT_NE(per, nullptr);
  for (size_t i = 0; i < per->size(); ++i)
    ASSERT_DOUBLE_EQ(per->priorityAt(i), 1.0);  // new transitions enter at the max priority, 1 before updates

  // The TD errors the update reports are Q(s, a) - target of the pre-update networks: recompute them on a twin
  // that samples the same batch.
  const std::string bytes = agentBytes(agent);
  DqnAgent twin(c, boxSpace(4), env::Space::discrete(2), 1);
  BinaryReader reader(bytes, "twin");
  twin.load(reader);
  agent.update();
  const Batch& batch = agent.lastBatch();
  const Eigen::VectorXf td = agent.lastTdErrors();
  ASSERT_EQ(static_cast<Eigen::Index>(batch.size()), td.size());

  Batch same;
  twin.prioritizedReplay()->setBeta(twin.prioritizedReplay()->betaAt(twin.stepsObserved()));
  twin.replay().sample(batch.size(), same);
  ASSERT_EQ(same.indices, batch.indices);
  Eigen::VectorXf targets;
  twin.computeTargets(same, targets);
  for (size_t j = 0; j < batch.size(); ++j)
  {
    const Eigen::VectorXd q = twin.qValues(same.obs.col(static_cast<Eigen::Index>(j)).cast<double>());
    const double expected = q(static_cast<Eigen::Index>(same.actions(0, static_cast<Eigen::Index>(j)))) - targets(j);
    EXPECT_NEAR(td(static_cast<Eigen::Index>(j)), expected, 1e-4) << "sample " << j;
  }

  // p_i = (|td_i| + eps)^alpha; for a slot sampled twice the later entry wins.
  std::map<size_t, double> expected;
  for (size_t j = 0; j < batch.size(); ++j)
    expected[batch.indices[j]] = std::pow(std::abs(td(static_cast<Eigen::Index>(j))) + 1e-3, 0.7);
  for (const auto& kv : expected)
  {
    EXPECT_NEAR(per->priorityAt(kv.first), kv.second, 1e-9 + 1e-6 * kv.second) << "slot " << kv.first;
    EXPECT_NE(per->priorityAt(kv.first), 1.0);
  }
  // Slots the batch did not touch keep the max priority.
  for (size_t i = 0; i < per->size(); ++i)
    if (!expected.count(i))
    {
      EXPECT_DOUBLE_EQ(per->priorityAt(i), 1.0) << "slot " << i;
    }
}

TEST(DqnPrioritized, BetaAnnealsWithStepsAndIsReported)
{
  DqnConfig c = smallTrainingConfig();
  c.prioritized_beta0 = 0.4;
  c.prioritized_beta_steps = 1000;
  DqnAgent agent(c, boxSpace(4), env::Space::discrete(2), 2);
  EXPECT_TRUE(agent.metrics().empty());  // nothing before the first update
  CartPoleDriver driver(2);
  driver.run(agent, 500);
  const Metrics m = agent.metrics();
  ASSERT_TRUE(m.count("charts/beta"));
  EXPECT_DOUBLE_EQ(m.at("charts/beta"), 0.4 + 0.6 * 0.5);
  for (const char* key : {"losses/q_loss", "losses/q_values", "charts/epsilon"})
  {
    ASSERT_TRUE(m.count(key)) << key;
    EXPECT_TRUE(std::isfinite(m.at(key))) << key;
  }
  EXPECT_DOUBLE_EQ(m.at("charts/epsilon"), agent.epsilonAt(500));
  // Importance weights are in (0, 1] and not all 1 once priorities differ.
  const Eigen::VectorXf& w = agent.lastBatch().weights;
  EXPECT_GT(w.minCoeff(), 0.0f);
  EXPECT_LE(w.maxCoeff(), 1.0f);
  EXPECT_LT(w.minCoeff(), 1.0f);

  c.prioritized = false;
  DqnAgent uniform_agent(c, boxSpace(4), env::Space::discrete(2), 2);
  CartPoleDriver driver2(2);
  driver2.run(uniform_agent, 100);
  EXPECT_FALSE(uniform_agent.metrics().count("charts/beta"));
  EXPECT_EQ(uniform_agent.prioritizedReplay(), nullptr);
  EXPECT_TRUE((uniform_agent.lastBatch().weights.array() == 1.0f).all());
}

// ---- schedule ----

TEST(DqnSchedule, UpdatesAndTargetCopiesHappenWhenDue)
{
  DqnConfig c = tinyConfig();
  c.hidden_sizes = {8};
  c.learning_starts = 20;
  c.train_frequency = 4;
  c.gradient_steps = 3;
  c.target_update_interval = 10;
  DqnAgent agent(c, boxSpace(4), env::Space::discrete(2), 4);
  CartPoleDriver driver(4);
  driver.run(agent, 19);
  EXPECT_EQ(agent.updates(), 0u);
  driver.run(agent, 1);  // step 20: due (20 % 4 == 0), and a target copy (20 % 10 == 0)
  EXPECT_EQ(agent.updates(), 3u);
  EXPECT_EQ(networkBytes(agent.onlineNetwork()), networkBytes(agent.targetNetwork()));
  driver.run(agent, 4);  // step 24: 3 more updates, target untouched since 20
  EXPECT_EQ(agent.updates(), 6u);
  EXPECT_NE(networkBytes(agent.onlineNetwork()), networkBytes(agent.targetNetwork()));
  driver.run(agent, 6);  // step 30: copy again
  EXPECT_EQ(networkBytes(agent.onlineNetwork()), networkBytes(agent.targetNetwork()));
  EXPECT_EQ(agent.updates(), 9u);  // rounds at 20, 24, 28
}

TEST(DqnSchedule, SoftTargetUpdateMixesByTau)
{
  DqnConfig c = tinyConfig();
  c.learning_starts = 1;
  c.target_update_interval = 1;
  c.tau = 0.25;
  DqnAgent agent(c, boxSpace(4), env::Space::discrete(2), 4);
  CartPoleDriver driver(4);
  driver.run(agent, 5);
  const Eigen::VectorXf target_before = agent.targetNetwork().params();
  driver.run(agent, 1);
  const Eigen::VectorXf online_after = agent.onlineNetwork().params();
  const Eigen::VectorXf expected = 0.25f * online_after + 0.75f * target_before;
  EXPECT_TRUE(agent.targetNetwork().params().isApprox(expected, 1e-6f));
  EXPECT_FALSE(agent.targetNetwork().params().isApprox(online_after, 1e-3f));
}

// ---- config and spaces ----

TEST(DqnConfigCheck, BadValuesNameTheKey)
{
  const std::vector<std::pair<std::string, std::function<void(DqnConfig&)>>> cases = {
      {"agent.batch_size", [](DqnConfig& c) { c.batch_size = 0; }},
      {"agent.hidden_sizes[1]",
       [](DqnConfig& c) {
         c.hidden_sizes = {64, -3};
       }},
      {"agent.activation", [](DqnConfig& c) { c.activation = "sigmoid"; }},
      {"agent.init", [](DqnConfig& c) { c.init = "xavier"; }},
      {"agent.learning_rate", [](DqnConfig& c) { c.learning_rate = 0.0; }},
      {"agent.adam_epsilon", [](DqnConfig& c) { c.adam_epsilon = -1.0; }},
      {"agent.loss", [](DqnConfig& c) { c.loss = "l1"; }},
      {"agent.huber_delta", [](DqnConfig& c) { c.huber_delta = 0.0; }},
      {"agent.max_grad_norm", [](DqnConfig& c) { c.max_grad_norm = -1.0; }},
      {"agent.gamma", [](DqnConfig& c) { c.gamma = 1.5; }},
      {"agent.buffer_size", [](DqnConfig& c) { c.buffer_size = 0; }},
      {"agent.train_frequency", [](DqnConfig& c) { c.train_frequency = 0; }},
      {"agent.gradient_steps", [](DqnConfig& c) { c.gradient_steps = -2; }},
      {"agent.target_update_interval", [](DqnConfig& c) { c.target_update_interval = 0; }},
      {"agent.tau", [](DqnConfig& c) { c.tau = 0.0; }},
      {"agent.epsilon_start", [](DqnConfig& c) { c.epsilon_start = 1.1; }},
      {"agent.epsilon_end", [](DqnConfig& c) { c.epsilon_end = -0.1; }},
      {"agent.prioritized_alpha", [](DqnConfig& c) { c.prioritized_alpha = -0.5; }},
      {"agent.prioritized_beta0", [](DqnConfig& c) { c.prioritized_beta0 = 2.0; }},
      {"agent.prioritized_beta_steps", [](DqnConfig& c) { c.prioritized_beta_steps = 0; }},
      {"agent.prioritized_epsilon", [](DqnConfig& c) { c.prioritized_epsilon = 0.0; }},
      {"agent.learning_rate", [](DqnConfig& c) { c.learning_rate = std::nan(""); }},
  };
  EXPECT_NO_THROW(DqnConfig().validate());
  for (const auto& [key, mutate] : cases)
  {
    DqnConfig c;
    mutate(c);
    const std::string msg = configErrorOf([&] { c.validate(); });
    EXPECT_EQ(msg.rfind(key + ":", 0), 0u) << "expected an error naming " << key << ", got '" << msg << "'";
    // The constructor validates too.
    const std::string from_ctor = configErrorOf([&] { DqnAgent(c, boxSpace(4), env::Space::discrete(2), 1); });
    EXPECT_EQ(from_ctor.rfind(key + ":", 0), 0u) << from_ctor;
  }
}

TEST(DqnConfigCheck, PrioritizedKeysAreIgnoredWhenOff)
{
  DqnConfig c;
  c.prioritized = false;
  c.prioritized_beta_steps = 0;
  EXPECT_NO_THROW(c.validate());
}

TEST(DqnSpaces, BoxActionSpaceIsRejectedWithAHint)
{
  try
  {
    DqnAgent agent(DqnConfig(), boxSpace(3), boxSpace(1), 1);
    FAIL() << "a Box action space was accepted";
  }
  catch (const InvalidArgument& e)
  {
    EXPECT_NE(std::string(e.what()).find("DiscretizeAction"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DqnAgent(DqnConfig(), env::Space::discrete(3), env::Space::discrete(2), 1), InvalidArgument);
}

TEST(DqnSpaces, WrongSizesAreRejected)
{
  DqnAgent agent(tinyConfig(), boxSpace(4), env::Space::discrete(2), 1);
  const Eigen::VectorXd s4 = Eigen::VectorXd::Zero(4);
  EXPECT_THROW(agent.predict(Eigen::VectorXd::Zero(3), false), ShapeError);
  EXPECT_THROW(agent.observe(rl::singleEnvStep(s4, Eigen::VectorXd::Constant(1, 2.0), 0.0, s4, false, false)),
               InvalidArgument);
  EXPECT_THROW(agent.observe(rl::singleEnvStep(s4, Eigen::VectorXd::Constant(1, 0.5), 0.0, s4, false, false)),
               InvalidArgument);
  EXPECT_THROW(
      agent.observe(rl::singleEnvStep(s4, Eigen::VectorXd::Zero(1), 0.0, Eigen::VectorXd::Zero(5), false, false)),
      ShapeError);
  EXPECT_EQ(agent.stepsObserved(), 0u);
}

// ---- determinism and checkpoints ----

TEST(DqnDeterminism, SameSeedSameRunBitForBit)
{
  const DqnConfig c = smallTrainingConfig();
  DqnAgent a(c, boxSpace(4), env::Space::discrete(2), 42);
  DqnAgent b(c, boxSpace(4), env::Space::discrete(2), 42);
  CartPoleDriver da(42), db(42);
  for (int i = 0; i < 600; ++i)
    ASSERT_EQ(da.step(a)(0), db.step(b)(0)) << "step " << i;
  EXPECT_GT(a.updates(), 500u);
  EXPECT_EQ(agentBytes(a), agentBytes(b));

  DqnAgent other(c, boxSpace(4), env::Space::discrete(2), 43);
  EXPECT_NE(networkBytes(other.onlineNetwork()), networkBytes(a.onlineNetwork()));
}

TEST(DqnCheckpoint, LoadedAgentContinuesExactly)
{
  const DqnConfig c = smallTrainingConfig();
  DqnAgent a(c, boxSpace(4), env::Space::discrete(2), 5);
  CartPoleDriver driver(5);
  driver.run(a, 300);
  const std::string bytes = agentBytes(a);

  DqnAgent b(c, boxSpace(4), env::Space::discrete(2), 999);  // another seed: everything must come from the file
  BinaryReader reader(bytes, "checkpoint");
  b.load(reader);
  EXPECT_TRUE(reader.atEnd());
  EXPECT_EQ(agentBytes(b), bytes);
  EXPECT_EQ(b.stepsObserved(), a.stepsObserved());
  EXPECT_EQ(b.metrics(), a.metrics());

  // Both continue on the same transitions: the same actions, the same parameters after further training.
  auto cart = env::makeCartPoleV0(77);
  Eigen::VectorXd obs = cart->reset(77);
  for (int i = 0; i < 300; ++i)
  {
    const Eigen::VectorXd act_a = a.act(obs);
    const Eigen::VectorXd act_b = b.act(obs);
    ASSERT_EQ(act_a(0), act_b(0)) << "step " << i;
    ASSERT_EQ(a.predict(obs, false)(0), b.predict(obs, false)(0));
    env::StepResult r = cart->step(act_a);
    a.observe(rl::singleEnvStep(obs, act_a, r.reward, r.observation, r.terminated, r.truncated));
    b.observe(rl::singleEnvStep(obs, act_b, r.reward, r.observation, r.terminated, r.truncated));
    obs = (r.terminated || r.truncated) ? cart->reset() : r.observation;
  }
  EXPECT_EQ(networkBytes(a.onlineNetwork()), networkBytes(b.onlineNetwork()));
  EXPECT_EQ(networkBytes(a.targetNetwork()), networkBytes(b.targetNetwork()));
  EXPECT_EQ(agentBytes(a), agentBytes(b));
}

TEST(DqnCheckpoint, TheLoadingAgentsLearningRateApplies)
{
  // `train --resume CKPT --set agent.learning_rate=...` steps with the new rate, not the file's.
  const DqnConfig c = smallTrainingConfig();
  DqnAgent a(c, boxSpace(4), env::Space::discrete(2), 5);
  CartPoleDriver driver(5);
  driver.run(a, 300);
  DqnConfig slower = c;
  slower.learning_rate = c.learning_rate / 4.0;
  DqnAgent b(slower, boxSpace(4), env::Space::discrete(2), 5);
  const std::string bytes = agentBytes(a);
  BinaryReader reader(bytes, "checkpoint");
  b.load(reader);
  EXPECT_EQ(b.optimizer().learningRate(), slower.learning_rate);
  EXPECT_EQ(a.optimizer().learningRate(), c.learning_rate);
}

TEST(DqnCheckpoint, WithoutReplayLoadsWithAnEmptyBuffer)
{
  const DqnConfig c = smallTrainingConfig();
  DqnAgent a(c, boxSpace(4), env::Space::discrete(2), 5);
  CartPoleDriver driver(5);
  driver.run(a, 200);
  const std::string small = agentBytes(a, false);
  EXPECT_LT(small.size(), agentBytes(a, true).size());
  DqnAgent b(c, boxSpace(4), env::Space::discrete(2), 6);
  BinaryReader reader(small, "checkpoint");
  b.load(reader);
  EXPECT_EQ(b.replay().size(), 0u);
  EXPECT_EQ(b.stepsObserved(), 200u);
  EXPECT_EQ(networkBytes(a.onlineNetwork()), networkBytes(b.onlineNetwork()));
  const Eigen::Vector4d s(0.01, 0.0, -0.02, 0.1);
  EXPECT_EQ(a.predict(s, false)(0), b.predict(s, false)(0));
}

TEST(DqnCheckpoint, MismatchesAreRejectedAndLeaveTheAgentUntouched)
{
  const DqnConfig c = smallTrainingConfig();
  DqnAgent a(c, boxSpace(4), env::Space::discrete(2), 5);
  CartPoleDriver driver(5);
  driver.run(a, 100);
  const std::string bytes = agentBytes(a);

  auto expect_rejected = [](DqnAgent& agent, const std::string& data, const std::string& needle)
  {
    const std::string before = agentBytes(agent);
    BinaryReader reader(data, "ckpt");
    try
    {
      agent.load(reader);
      ADD_FAILURE() << "load did not throw (expected '" << needle << "')";
    }
    catch (const SerializationError& e)
    {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_EQ(agentBytes(agent), before) << "a failed load changed the agent";
  };

  DqnConfig wider = c;
  wider.hidden_sizes = {16, 17};
  DqnAgent b(wider, boxSpace(4), env::Space::discrete(2), 1);
  expect_rejected(b, bytes, "");  // the architecture differs (nn names both)

  DqnConfig uniform = c;
  uniform.prioritized = false;
  DqnAgent u(uniform, boxSpace(4), env::Space::discrete(2), 1);
  expect_rejected(u, bytes, "prioritized");

  DqnAgent three(c, boxSpace(4), env::Space::discrete(3), 1);
  expect_rejected(three, bytes, "actions");

  DqnConfig smaller = c;
  smaller.buffer_size = 1000;
  DqnAgent s(smaller, boxSpace(4), env::Space::discrete(2), 1);
  expect_rejected(s, bytes, "");  // replay capacity

  BinaryWriter foreign;
  foreign.writeTag("ddpg");
  foreign.write<uint32_t>(1);
  DqnAgent d(c, boxSpace(4), env::Space::discrete(2), 1);
  expect_rejected(d, foreign.buffer(), "dqn");

  // Truncations anywhere, sampled: each fails cleanly.
  for (size_t n : {size_t(0), size_t(3), size_t(20), bytes.size() / 4, bytes.size() / 2, bytes.size() - 1})
    expect_rejected(d, bytes.substr(0, n), "");
}
