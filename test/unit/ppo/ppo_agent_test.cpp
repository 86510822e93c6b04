// PpoAgent behaviour: config checks, acting, std modes, truncation bootstraps, normalizers, rollout lengths,
// metrics, determinism and exact checkpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "ppo_test_util.h"
#include "snake_rl/common/running_mean_std.h"
#include "snake_rl/nn/gaussian_head.h"
#include "snake_rl/nn/normal_uniform_mixture.h"
#include "snake_rl/train/config.h"

namespace snake_rl::rl::test
{
namespace
{
std::string configErrorOf(const PpoConfig& c)
{
  try
  {
    c.validate();
  }
  catch (const ConfigError& e)
  {
    return e.what();
  }
  return "<no ConfigError>";
}

bool contains(const std::string& text, const std::string& part)
{
  return text.find(part) != std::string::npos;
}
}  // namespace

// ---- config ----

TEST(PpoConfig, DefaultsAreValid)
{
  EXPECT_NO_THROW(PpoConfig().validate());
}

TEST(PpoConfig, BadValuesNameTheKey)
{
  struct Bad
  {
    const char* key;
    void (*apply)(PpoConfig&);
  };
  const std::vector<Bad> cases = {
      {"agent.clip_range", [](PpoConfig& c) { c.clip_range = 0.0; }},
      {"agent.clip_range_vf", [](PpoConfig& c) { c.clip_range_vf = -0.1; }},
      {"agent.gamma", [](PpoConfig& c) { c.gamma = 1.5; }},
      {"agent.gae_lambda", [](PpoConfig& c) { c.gae_lambda = -0.1; }},
      {"agent.lr_actor", [](PpoConfig& c) { c.lr_actor = 0.0; }},
      {"agent.lr_critic", [](PpoConfig& c) { c.lr_critic = std::nan(""); }},
      {"agent.n_steps", [](PpoConfig& c) { c.n_steps = 0; }},
      {"agent.rollout_episodes", [](PpoConfig& c) { c.rollout_episodes = -1; }},
      {"agent.n_epochs", [](PpoConfig& c) { c.n_epochs = 0; }},
      {"agent.minibatch_size", [](PpoConfig& c) { c.minibatch_size = -4; }},
      {"agent.max_grad_norm", [](PpoConfig& c) { c.max_grad_norm = -1.0; }},
      {"agent.target_kl", [](PpoConfig& c) { c.target_kl = -0.01; }},
      {"agent.adam_epsilon", [](PpoConfig& c) { c.adam_epsilon = 0.0; }},
      {"agent.obs_clip", [](PpoConfig& c) { c.obs_clip = 0.0; }},
      {"agent.reward_clip", [](PpoConfig& c) { c.reward_clip = -1.0; }},
      {"agent.actor_hidden_sizes[1]",
       [](PpoConfig& c) {
         c.actor_hidden_sizes = {64, 0};
       }},
      {"agent.critic_hidden_sizes[0]", [](PpoConfig& c) { c.critic_hidden_sizes = {-3}; }},
      {"agent.activation", [](PpoConfig& c) { c.activation = "sigmoid"; }},
      {"agent.init", [](PpoConfig& c) { c.init = "zeros"; }},
      {"agent.std_mode", [](PpoConfig& c) { c.std_mode = "wide"; }},
      {"agent.adaptive_std_rate",
       [](PpoConfig& c)
       {
         c.std_mode = "adaptive";
         c.adaptive_std_rate = 1.0;
       }},
      {"agent.adaptive_move_target",
       [](PpoConfig& c)
       {
         c.std_mode = "adaptive";
         c.adaptive_move_target = 0.0;
       }},
      {"agent.fixed_std",
       [](PpoConfig& c)
       {
         c.std_mode = "adaptive";
         c.fixed_std = 3.0;  // above adaptive_std_max
       }},
      {"agent.adaptive_std_max",
       [](PpoConfig& c)
       {
         c.std_mode = "adaptive";
         c.adaptive_std_max = 0.01;
       }},
      {"agent.fixed_std",
       [](PpoConfig& c)
       {
         c.std_mode = "fixed";
         c.fixed_std = 0.0;
       }},
      {"agent.morph_drive",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_drive = "cosine";
       }},
      {"agent.morph_std",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_std = -0.1;
       }},
      {"agent.morph_weight_init",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_weight_init = 0.95;  // above morph_weight_max
       }},
      {"agent.morph_weight_min",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_weight_min = 0.0;  // the odds rule cannot leave 0
       }},
      {"agent.morph_weight_max",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_weight_max = 1.0;  // a uniform policy has no gradient
       }},
      {"agent.morph_move_target",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_move_target = 0.0;
       }},
      {"agent.morph_rate",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_rate = 1.0;
       }},
      {"agent.morph_weight_final",
       [](PpoConfig& c)
       {
         c.std_mode = "morph";
         c.morph_drive = "schedule";
         c.morph_weight_final = 1.0;
       }},
      {"agent.uniform_std_high",
       [](PpoConfig& c)
       {
         c.std_mode = "uniform";
         c.uniform_std_low = 1.0;
         c.uniform_std_high = 0.5;
       }},
      {"agent.uniform_std_low",
       [](PpoConfig& c)
       {
         c.std_mode = "uniform";
         c.uniform_std_low = -1.0;
       }},
      {"agent.normal_std_min",
       [](PpoConfig& c)
       {
         c.std_mode = "normal";
         c.normal_std_min = 0.0;
       }},
      {"agent.normal_std_stddev",
       [](PpoConfig& c)
       {
         c.std_mode = "normal";
         c.normal_std_stddev = -0.5;
       }},
      {"agent.anneal_steps",
       [](PpoConfig& c)
       {
         c.anneal_lr = true;
         c.anneal_steps = 0;
       }},
      {"agent.log_std_init", [](PpoConfig& c) { c.log_std_init = INFINITY; }},
  };
  for (const Bad& b : cases)
  {
    PpoConfig c;
    b.apply(c);
    const std::string message = configErrorOf(c);
    EXPECT_TRUE(contains(message, std::string(b.key) + ":")) << b.key << " -> " << message;
    ToyEnv env;
    EXPECT_THROW(PpoAgent(c, env.observationSpace(), env.actionSpace(), 0), ConfigError) << b.key;
  }
}

TEST(PpoConfig, YamlKeysMirrorTheStructAndUnknownKeysAreRejected)
{
  PpoConfig c;
  train::readFields(YAML::Load("{clip_range: 0.1, std_mode: normal, actor_hidden_sizes: [32], anneal_steps: 5}"), c,
                    "agent");
  EXPECT_DOUBLE_EQ(c.clip_range, 0.1);
  EXPECT_EQ(c.std_mode, "normal");
  EXPECT_EQ(c.actor_hidden_sizes, std::vector<int>{32});
  EXPECT_EQ(c.anneal_steps, 5u);
  try
  {
    train::readFields(YAML::Load("{clip_rnage: 0.1}"), c, "agent");
    ADD_FAILURE() << "unknown key accepted";
  }
  catch (const ConfigError& e)
  {
    EXPECT_TRUE(contains(e.what(), "agent.clip_rnage")) << e.what();
  }
}

TEST(PpoAgent, RejectsDiscreteActionsAndNonBoxObservations)
{
  ToyEnv env;
  EXPECT_THROW(PpoAgent(PpoConfig(), env.observationSpace(), env::Space::discrete(3), 0), InvalidArgument);
  EXPECT_THROW(PpoAgent(PpoConfig(), env::Space::discrete(4), env.actionSpace(), 0), InvalidArgument);
}

TEST(PpoAgent, APrivilegedTailFeedsTheCriticOnly)
{
  // The toy's step fraction as a privileged entry (as SwimmerParams::privileged_fluid marks the fluid): the critic
  // reads it, the actor does not, so two agents whose observations differ only there act identically until their first
  // update (their values, so their advantages, differ).
  ToyEnv env_a, env_b;
  env::Space privileged = env_a.observationSpace();
  privileged.privileged = 1;
  PpoConfig c = smallConfig();
  PpoAgent a(c, privileged, env_a.actionSpace(), 4);
  PpoAgent b(c, privileged, env_b.actionSpace(), 4);
  EXPECT_EQ(a.actor().inputDim(), 2);
  EXPECT_EQ(a.critic().inputDim(), 3);
  Eigen::VectorXd obs_a = env_a.reset(2), obs_b = env_b.reset(2);
  Eigen::VectorXd other = obs_a;
  other[2] = -7.0;
  EXPECT_EQ(a.predict(obs_a, false), a.predict(other, false));
  EXPECT_EQ(a.policyMean(obs_a), a.policyMean(other));
  EXPECT_NE(a.value(obs_a), a.value(other));
  for (int t = 0; t + 1 < c.n_steps; ++t)
  {
    Eigen::VectorXd shifted = obs_b;
    shifted[2] = 10.0 * obs_b[2] - 3.0;
    const Eigen::VectorXd act_a = a.act(obs_a);
    const Eigen::VectorXd act_b = b.act(shifted);
    ASSERT_EQ(act_a, act_b) << "step " << t;
    env::StepResult ra = env_a.step(act_a), rb = env_b.step(act_b);
    Eigen::VectorXd next_shifted = rb.observation;
    next_shifted[2] = 10.0 * rb.observation[2] - 3.0;
    a.observe(rl::singleEnvStep(obs_a, act_a, ra.reward, ra.observation, ra.terminated, ra.truncated));
    b.observe(rl::singleEnvStep(shifted, act_b, rb.reward, next_shifted, rb.terminated, rb.truncated));
    obs_a = ra.observation;
    obs_b = rb.observation;
    if (ra.truncated)
    {
      obs_a = env_a.reset();
      obs_b = env_b.reset();
      a.episodeStart(0);
      b.episodeStart(0);
    }
  }
  EXPECT_EQ(a.updates(), 0u);

  // A tail that leaves the actor nothing is refused.
  env::Space all = env_a.observationSpace();
  all.privileged = 3;
  EXPECT_THROW(PpoAgent(c, all, env_a.actionSpace(), 0), InvalidArgument);
}

// ---- acting ----

TEST(PpoAgent, DeterministicActIsTheClippedMeanAndDrawsNothing)
{
  PpoConfig c = smallConfig();
  ToyEnv env_a, env_b;
  PpoAgent a(c, env_a.observationSpace(), env_a.actionSpace(), 9);
  PpoAgent b(c, env_b.observationSpace(), env_b.actionSpace(), 9);
  // A mean far outside the bounds.
  a.actor().layer(a.actor().numLayers() - 1).bias() << 5.0f, -5.0f;
  b.actor().layer(b.actor().numLayers() - 1).bias() << 5.0f, -5.0f;
  Eigen::VectorXd obs_a = env_a.reset(1), obs_b = env_b.reset(1);
  const Eigen::VectorXd det = a.predict(obs_a, false);
  EXPECT_EQ(det, (Eigen::VectorXd(2) << 1.0, -1.0).finished());
  const Eigen::VectorXd mean = a.policyMean(obs_a);
  EXPECT_GT(mean[0], 4.0);

  // Interleaving deterministic calls changes nothing: no draws, no statistics.
  std::vector<Eigen::VectorXd> acts_a, acts_b;
  for (int t = 0; t < 50; ++t)
  {
    for (int k = 0; k < 3; ++k)
      a.predict(Eigen::VectorXd::Random(3), false);
    acts_a.push_back(drive(a, env_a, obs_a, 1)[0]);
    acts_b.push_back(drive(b, env_b, obs_b, 1)[0]);
  }
  EXPECT_TRUE(bitIdentical(acts_a, acts_b));
  EXPECT_EQ(agentBytes(a), agentBytes(b));
}

TEST(PpoAgent, ExploreSendsTheClippedSampleAndStoresTheUnclippedOne)
{
  PpoConfig c = smallConfig();
  c.log_std_init = std::log(3.0);    // wide: many samples leave [-1, 1]
  c.normalize_observations = false;  // value() and policyMean() afterwards see what act() saw
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 2);
  Eigen::VectorXd obs = env.reset(0);
  int outside = 0;
  for (int t = 0; t < 20; ++t)
  {
    const Eigen::VectorXd a = agent.act(obs);
    EXPECT_TRUE((a.array() >= -1.0).all() && (a.array() <= 1.0).all());
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    const Eigen::VectorXf stored = agent.rolloutBuffer().actions().col(t);
    outside += (stored.array().abs() > 1.0f).any() ? 1 : 0;
    EXPECT_TRUE(((stored.cast<double>().array().max(-1.0).min(1.0)) == a.array()).all()) << t;
    // The stored log-prob is the unclipped sample's under the acting policy.
    const Eigen::MatrixXf mean = agent.policyMean(obs).cast<float>();
    Eigen::RowVectorXf lp;
    nn::GaussianHead<float>::logProb(mean, agent.actor().gaussianHead().logStd(), stored, lp);
    EXPECT_NEAR(lp(0), agent.rolloutBuffer().logProbs()(t), 1e-5f);
    EXPECT_NEAR(agent.value(obs), agent.rolloutBuffer().values()(t), 1e-6);
    obs = r.observation;
    if (r.truncated)
      obs = env.reset();
  }
  EXPECT_GT(outside, 5);
}

TEST(PpoAgent, ObserveWithoutActOrWithAnotherObservationThrows)
{
  ToyEnv env;
  PpoAgent agent(smallConfig(), env.observationSpace(), env.actionSpace(), 0);
  const Eigen::VectorXd obs = env.reset(0);
  const Eigen::VectorXd a = Eigen::VectorXd::Zero(2);
  EXPECT_THROW(agent.observe(rl::singleEnvStep(obs, a, 0.0, obs, false, false)), InvalidArgument);
  agent.act(obs);
  EXPECT_THROW(agent.observe(rl::singleEnvStep(obs + Eigen::VectorXd::Constant(3, 0.1), a, 0.0, obs, false, false)),
               InvalidArgument);
  EXPECT_THROW(agent.act(Eigen::VectorXd::Zero(4)), ShapeError);
  EXPECT_THROW(agent.predict(Eigen::VectorXd::Constant(3, NAN), false), InvalidArgument);
}

// ---- std modes ----

TEST(PpoStdModes, UniformStdIsConstantWithinAnEpisodeAndChangesBetweenEpisodes)
{
  PpoConfig c = smallConfig();
  c.std_mode = "uniform";
  c.n_steps = 200;
  ToyEnv env(10);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 5);
  Eigen::VectorXd obs = env.reset(0);
  agent.episodeStart(0);
  drive(agent, env, obs, 150);  // 15 episodes, no update yet
  const Eigen::MatrixXf log_std = agent.sampleLogStd();
  ASSERT_EQ(log_std.cols(), 150);
  std::set<float> per_episode;
  for (int e = 0; e < 15; ++e)
  {
    const float s = log_std(0, e * 10);
    for (int t = 0; t < 10; ++t)
      for (int i = 0; i < 2; ++i)
        EXPECT_EQ(log_std(i, e * 10 + t), s) << "episode " << e << " step " << t;
    EXPECT_GE(std::exp(s), 0.5f - 1e-6f);
    EXPECT_LE(std::exp(s), 1.5f + 1e-6f);
    per_episode.insert(s);
  }
  EXPECT_EQ(per_episode.size(), 15u);
  // The stored log-prob uses the trajectory's std.
  const Eigen::MatrixXf obs0 = agent.rolloutBuffer().observations().col(0);
  const Eigen::MatrixXf mean = agent.actor().forward(obs0);
  Eigen::RowVectorXf lp;
  nn::GaussianHead<float>::logProb(mean, log_std.col(0), agent.rolloutBuffer().actions().col(0), lp);
  EXPECT_NEAR(lp(0), agent.rolloutBuffer().logProbs()(0), 1e-5f);
}

TEST(PpoStdModes, NormalStdIsClippedAtItsMinimumAndSpreadsAroundItsMean)
{
  PpoConfig c = smallConfig();
  c.std_mode = "normal";
  c.normal_std_mean = 0.3;
  c.normal_std_stddev = 0.4;
  c.normal_std_min = 0.1;
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 6);
  int at_min = 0;
  double sum = 0.0;
  const int n = 2000;
  for (int k = 0; k < n; ++k)
  {
    agent.episodeStart(0);
    const double s = agent.currentStd()[0];
    EXPECT_GE(s, 0.1 - 1e-6);
    at_min += std::abs(s - 0.1) < 1e-6 ? 1 : 0;
    sum += s;
  }
  // P(N(0.3, 0.4) < 0.1) = Phi(-0.5) = 0.31
  EXPECT_NEAR(static_cast<double>(at_min) / n, 0.31, 0.05);
  EXPECT_GT(sum / n, 0.3);
}

namespace
{
/// Log-std parameters before and after a few updates in `mode`.
std::pair<Eigen::VectorXf, Eigen::VectorXf> logStdAcrossUpdates(const std::string& mode)
{
  PpoConfig c = smallConfig();
  c.std_mode = mode;
  c.ent_coef = 0.01;
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 1);
  const Eigen::VectorXf before = agent.actor().gaussianHead().logStd();
  const Eigen::VectorXf mean_params_before = agent.actor().params().head(agent.actor().numParams() - 2);
  Eigen::VectorXd obs = env.reset(0);
  agent.episodeStart(0);
  drive(agent, env, obs, 4 * c.n_steps);
  EXPECT_EQ(agent.updates(), 4u);
  // Every mode trains the mean.
  EXPECT_FALSE(bitIdentical(mean_params_before, agent.actor().params().head(agent.actor().numParams() - 2)));
  return {before, agent.actor().gaussianHead().logStd()};
}
}  // namespace

TEST(PpoStdModes, FixedStdIsNotTrainedLearnedStdIs)
{
  const auto [fixed_before, fixed_after] = logStdAcrossUpdates("fixed");
  EXPECT_TRUE(bitIdentical(fixed_before, fixed_after));
  EXPECT_FLOAT_EQ(fixed_before[0], 0.0f);  // log(fixed_std = 1)
  const auto [learned_before, learned_after] = logStdAcrossUpdates("learned");
  EXPECT_GT((learned_after - learned_before).norm(), 1e-4f);
  const auto [normal_before, normal_after] = logStdAcrossUpdates("normal");
  EXPECT_TRUE(bitIdentical(normal_before, normal_after));
}

// The thesis's proposal: the std follows how far each update moves the policy mean (RMS over the rollout).
TEST(PpoStdModes, AdaptiveStdGrowsWhenThePolicyBarelyMovesAndShrinksWhenItMovesFast)
{
  const auto run = [](double lr, double target, double max_std)
  {
    PpoConfig c = smallConfig();
    c.std_mode = "adaptive";
    c.fixed_std = 0.5;
    c.lr_actor = lr;
    c.adaptive_move_target = target;
    c.adaptive_std_rate = 1.1;
    c.adaptive_std_max = max_std;
    ToyEnv env;
    PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 1);
    EXPECT_NEAR(agent.currentStd()[0], 0.5, 1e-6);
    Eigen::VectorXd obs = env.reset(0);
    agent.episodeStart(0);
    drive(agent, env, obs, 4 * c.n_steps);
    EXPECT_EQ(agent.updates(), 4u);
    EXPECT_EQ(agent.metrics().count("charts/policy_move"), 1u);
    return std::make_pair(agent.currentStd(), agent.metrics().at("charts/policy_move"));
  };
  // A tiny learning rate barely moves the mean: below the target, the std grows by the rate at each update.
  const auto [slow, slow_move] = run(1e-9, 0.05, 2.0);
  EXPECT_LT(slow_move, 0.05);
  EXPECT_NEAR(slow[0], 0.5 * std::pow(1.1, 4), 1e-5);
  EXPECT_NEAR(slow[1], slow[0], 1e-7);
  // A target no update can stay under: the std shrinks at each update.
  const auto [fast, fast_move] = run(3e-3, 1e-12, 2.0);
  EXPECT_GT(fast_move, 1e-12);
  EXPECT_NEAR(fast[0], 0.5 / std::pow(1.1, 4), 1e-5);
  // Bounded: it stops at adaptive_std_max.
  const auto [capped, capped_move] = run(1e-9, 0.05, 0.5 * 1.1 * 1.1);
  EXPECT_NEAR(capped[0], 0.5 * 1.1 * 1.1, 1e-5);
  (void)capped_move;
}

// The thesis's second proposal: a normal/uniform mixture whose uniform weight is the exploration rate.
TEST(PpoStdModes, MorphActsWithTheMixtureStoresItsLogProbAndEvaluatesWithTheMean)
{
  PpoConfig c = smallConfig();
  c.std_mode = "morph";
  c.morph_std = 0.05;
  c.morph_weight_init = 0.5;
  c.normalize_observations = false;  // policyMean() afterwards sees what act() saw
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 4);
  EXPECT_DOUBLE_EQ(agent.morphWeight(), 0.5);
  EXPECT_FLOAT_EQ(agent.actor().gaussianHead().logStd()(0), std::log(0.05f));
  // The mixture's std: sqrt(0.5 * 0.05^2 + 0.5 * 2^2 / 12).
  EXPECT_NEAR(agent.currentStd()[1], std::sqrt(0.5 * 0.0025 + 0.5 * 4.0 / 12.0), 1e-6);
  Eigen::VectorXd obs = env.reset(0);
  int far = 0;
  const Eigen::VectorXf low = Eigen::VectorXf::Constant(2, -1.0f);
  const Eigen::VectorXf high = Eigen::VectorXf::Constant(2, 1.0f);
  for (int t = 0; t < 30; ++t)
  {
    const Eigen::MatrixXf mean = agent.policyMean(obs).cast<float>();
    const Eigen::VectorXd greedy = agent.predict(obs, false);
    EXPECT_TRUE(greedy.isApprox(mean.cast<double>().array().max(-1.0).min(1.0).matrix(), 1e-12));
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    const Eigen::VectorXf stored = agent.rolloutBuffer().actions().col(t);
    // With a std of 0.05, a draw more than 0.5 from the mean came from the uniform part (1 in 1e23 otherwise).
    far += ((stored - mean).array().abs() > 0.5f).cast<int>().sum();
    Eigen::RowVectorXf lp;
    nn::NormalUniformMixture<float>::logProb(mean, agent.actor().gaussianHead().logStd(), 0.5f, low, high, stored, lp);
    EXPECT_NEAR(lp(0), agent.rolloutBuffer().logProbs()(t), 1e-5f) << t;
    obs = r.observation;
    if (r.truncated)
      obs = env.reset();
  }
  // 60 draws, each uniform with probability 0.5 and then far with probability about 0.5: expect about 15.
  EXPECT_GT(far, 5);
  EXPECT_LT(far, 30);
}

TEST(PpoStdModes, MorphWeightFollowsTheMoveOrTheScheduleAndTheNormalStdStays)
{
  const auto run = [](const std::string& drive_mode, double lr, double target, double max_weight)
  {
    PpoConfig c = smallConfig();
    c.std_mode = "morph";
    c.morph_drive = drive_mode;
    c.morph_weight_init = 0.2;
    c.morph_weight_max = max_weight;
    c.morph_rate = 1.5;
    c.morph_weight_final = 0.04;
    c.anneal_steps = 8 * static_cast<uint64_t>(c.n_steps);
    c.lr_actor = lr;
    c.morph_move_target = target;
    ToyEnv env;
    PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 1);
    const Eigen::VectorXf log_std_before = agent.actor().gaussianHead().logStd();
    Eigen::VectorXd obs = env.reset(0);
    agent.episodeStart(0);
    drive(agent, env, obs, 4 * c.n_steps);
    EXPECT_EQ(agent.updates(), 4u);
    EXPECT_TRUE(bitIdentical(log_std_before, agent.actor().gaussianHead().logStd()));
    EXPECT_DOUBLE_EQ(agent.metrics().at("charts/morph_weight"), agent.morphWeight());
    return agent.morphWeight();
  };
  const auto odds = [](double w) { return w / (1.0 - w); };
  // Barely moving: the odds grow by the rate at each update; a target no update stays under: they shrink.
  EXPECT_NEAR(odds(run("adaptive", 1e-9, 0.05, 0.9)), odds(0.2) * std::pow(1.5, 4), 1e-9);
  EXPECT_NEAR(odds(run("adaptive", 3e-3, 1e-12, 0.9)), odds(0.2) / std::pow(1.5, 4), 1e-9);
  // Bounded by morph_weight_max.
  EXPECT_DOUBLE_EQ(run("adaptive", 1e-9, 0.05, 0.3), 0.3);
  // The schedule: halfway through anneal_steps after 4 of 8 rollouts.
  EXPECT_NEAR(run("schedule", 3e-3, 0.05, 0.9), 0.2 + (0.04 - 0.2) * 0.5, 1e-12);
}

TEST(PpoStdModes, MorphNeedsABoundedActionSpace)
{
  PpoConfig c = smallConfig();
  c.std_mode = "morph";
  const env::Space obs = env::Space::box(Eigen::VectorXd::Constant(3, -1.0), Eigen::VectorXd::Constant(3, 1.0));
  Eigen::VectorXd high = Eigen::VectorXd::Constant(2, 1.0);
  high[1] = std::numeric_limits<double>::infinity();
  const env::Space act = env::Space::box(Eigen::VectorXd::Constant(2, -1.0), high);
  try
  {
    PpoAgent agent(c, obs, act, 1);
    FAIL() << "an unbounded action space was taken";
  }
  catch (const ConfigError& e)
  {
    EXPECT_TRUE(contains(e.what(), "agent.std_mode")) << e.what();
    EXPECT_TRUE(contains(e.what(), "action 1")) << e.what();
  }
}

TEST(PpoStdModes, FixedStdIsTheConfiguredOne)
{
  PpoConfig c = smallConfig();
  c.std_mode = "fixed";
  c.fixed_std = 0.3;
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 1);
  EXPECT_NEAR(agent.currentStd()[0], 0.3, 1e-6);
  EXPECT_NEAR(agent.currentStd()[1], 0.3, 1e-6);
}

// ---- truncation and bootstraps ----

TEST(PpoBootstrap, TruncationStoresTheValueOfTheFinalObservation)
{
  PpoConfig c = smallConfig();
  c.n_steps = 64;
  ToyEnv env(5, false);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 3);
  // A critic with a visibly state-dependent output.
  agent.critic().layer(agent.critic().numLayers() - 1).bias()(0) = 2.0f;
  Eigen::VectorXd obs = env.reset(0);
  for (int t = 0; t < 5; ++t)
  {
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    if (t == 4)
    {
      ASSERT_TRUE(r.truncated);
      const double v_final = agent.value(r.observation);
      EXPECT_NE(v_final, 0.0);
      EXPECT_FLOAT_EQ(agent.lastTruncationValue(), static_cast<float>(v_final));
      // The buffer bootstraps the cut step with that value: A = r + gamma V(final) - V(s) (lambda carry 0).
      RolloutBuffer copy = agent.rolloutBuffer();
      copy.computeReturnsAndAdvantage(123.0f, c.gamma, c.gae_lambda);
      const float expected = copy.rewards()(4) + static_cast<float>(c.gamma * v_final) - copy.values()(4);
      EXPECT_NEAR(copy.advantages()(4), expected, 1e-5f);
    }
    obs = r.observation;
  }
}

TEST(PpoBootstrap, TerminationGetsNoBootstrap)
{
  PpoConfig c = smallConfig();
  c.n_steps = 64;
  ToyEnv env(5, true);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 3);
  agent.critic().layer(agent.critic().numLayers() - 1).bias()(0) = 2.0f;
  Eigen::VectorXd obs = env.reset(0);
  drive(agent, env, obs, 5);
  RolloutBuffer copy = agent.rolloutBuffer();
  copy.computeReturnsAndAdvantage(123.0f, c.gamma, c.gae_lambda);
  EXPECT_NEAR(copy.advantages()(4), copy.rewards()(4) - copy.values()(4), 1e-5f);
}

TEST(PpoBootstrap, UpdateBootstrapsAMidEpisodeRolloutWithTheNextObservation)
{
  PpoConfig c = smallConfig();
  c.n_steps = 7;                     // episodes of 5: the first rollout ends mid-episode
  c.normalize_observations = false;  // so V(next obs) can be taken before observe() updates the statistics
  ToyEnv env(5, false);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 3);
  agent.critic().layer(agent.critic().numLayers() - 1).bias()(0) = 2.0f;
  Eigen::VectorXd obs = env.reset(0);
  for (int t = 0; t < 7; ++t)
  {
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    if (t == 6)
    {
      // V(next obs) before the update changes the critic.
      const double v_next = agent.value(r.observation);
      agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
      EXPECT_EQ(agent.updates(), 1u);
      EXPECT_FLOAT_EQ(agent.lastBootstrapValue(), static_cast<float>(v_next));
      break;
    }
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    obs = r.observation;
    if (r.truncated)
      obs = env.reset();
  }

  // A rollout that ends exactly at an episode end gets no bootstrap.
  PpoConfig c2 = c;
  c2.n_steps = 10;
  ToyEnv env2(5, false);
  PpoAgent agent2(c2, env2.observationSpace(), env2.actionSpace(), 3);
  agent2.critic().layer(agent2.critic().numLayers() - 1).bias()(0) = 2.0f;
  Eigen::VectorXd obs2 = env2.reset(0);
  drive(agent2, env2, obs2, 10);
  EXPECT_EQ(agent2.updates(), 1u);
  EXPECT_EQ(agent2.lastBootstrapValue(), 0.0f);
}

// ---- rollouts, normalizers, metrics ----

TEST(PpoRollout, EpisodeModeUpdatesAfterTheConfiguredNumberOfEpisodes)
{
  PpoConfig c = smallConfig();
  c.rollout_episodes = 3;
  c.n_steps = 100;
  ToyEnv env(7);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 0);
  Eigen::VectorXd obs = env.reset(0);
  drive(agent, env, obs, 20);
  EXPECT_EQ(agent.updates(), 0u);
  EXPECT_EQ(agent.rolloutEpisodes(), 2);
  drive(agent, env, obs, 1);
  EXPECT_EQ(agent.updates(), 1u);
  EXPECT_EQ(agent.metrics().at("charts/rollout_steps"), 21.0);
  EXPECT_EQ(agent.rolloutBuffer().steps(), 0u);
  // n_steps still caps a rollout whose episodes are too long.
  PpoConfig c2 = c;
  c2.n_steps = 10;
  PpoAgent capped(c2, env.observationSpace(), env.actionSpace(), 0);
  obs = env.reset(0);
  drive(capped, env, obs, 10);
  EXPECT_EQ(capped.updates(), 1u);
}

TEST(PpoNormalization, ObservationStatisticsMatchRunningMeanStdOverTrainingObservations)
{
  PpoConfig c = smallConfig();
  c.normalize_observations = true;
  ToyEnv env(6);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 0);
  RunningMeanStd reference(3);
  Eigen::VectorXd obs = env.reset(0);
  for (int t = 0; t < 50; ++t)
  {
    reference.update(obs);
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    obs = r.truncated ? env.reset() : r.observation;
    agent.predict(Eigen::VectorXd::Constant(3, 50.0), false);  // evaluation inputs do not count
  }
  EXPECT_NEAR(agent.obsCount(), reference.count(), 1e-12);
  for (int i = 0; i < 3; ++i)
  {
    EXPECT_NEAR(agent.obsMean()[i], reference.mean()[i], 1e-12);
    EXPECT_NEAR(agent.obsVar()[i], reference.var()[i], 1e-12);
  }
  // The buffer holds what the networks saw: the normalized, clipped observation.
  const Eigen::VectorXd last = agent.rolloutBuffer()
                                   .observations()
                                   .col(static_cast<Eigen::Index>(agent.rolloutBuffer().steps()) - 1)
                                   .cast<double>();
  EXPECT_TRUE((last.array().abs() <= c.obs_clip).all());
}

TEST(PpoNormalization, RewardScalingDividesByTheStdOfTheDiscountedReturn)
{
  PpoConfig c = smallConfig();
  c.normalize_reward = true;
  c.n_steps = 64;
  ToyEnv env(8);
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 0);
  RunningMeanStd ret_rms(1);
  double ret = 0.0;
  Eigen::VectorXd obs = env.reset(0);
  for (int t = 0; t < 30; ++t)
  {
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    ret = ret * c.gamma + r.reward;
    ret_rms.update(Eigen::VectorXd::Constant(1, ret));
    const double expected = std::clamp(r.reward / std::sqrt(ret_rms.var()[0] + 1e-8), -10.0, 10.0);
    EXPECT_NEAR(agent.rolloutBuffer().rewards()(t), expected, 1e-5 * std::max(1.0, std::abs(expected))) << t;
    if (r.truncated)
    {
      ret = 0.0;
      obs = env.reset();
    }
    else
      obs = r.observation;
  }
}

TEST(PpoMetrics, UpdateReportsTheFixedNames)
{
  PpoConfig c = smallConfig();
  c.anneal_lr = true;
  c.anneal_steps = 320;
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 0);
  EXPECT_TRUE(agent.metrics().empty());
  Eigen::VectorXd obs = env.reset(0);
  drive(agent, env, obs, 2 * c.n_steps);
  const Metrics m = agent.metrics();
  for (const char* name : {"losses/policy_loss", "losses/value_loss", "losses/entropy", "losses/approx_kl",
                           "losses/clip_fraction", "losses/explained_variance", "charts/learning_rate", "charts/std"})
  {
    ASSERT_TRUE(m.count(name)) << name;
    EXPECT_TRUE(std::isfinite(m.at(name))) << name;
  }
  // Linear annealing: at step 64 of 320 the rate is 80% of lr_actor.
  EXPECT_NEAR(m.at("charts/learning_rate"), 0.8 * c.lr_actor, 1e-12);
  EXPECT_NEAR(m.at("charts/std"), agent.currentStd().mean(), 1e-6);
  EXPECT_EQ(agent.stepsObserved(), 64u);
}

TEST(PpoMetrics, TargetKlStopsTheEpochsEarly)
{
  PpoConfig c = smallConfig();
  c.n_epochs = 50;
  c.lr_actor = 0.01;
  ToyEnv env;
  PpoAgent free_run(c, env.observationSpace(), env.actionSpace(), 0);
  c.target_kl = 1e-4;
  PpoAgent stopped(c, env.observationSpace(), env.actionSpace(), 0);
  Eigen::VectorXd obs = env.reset(0);
  drive(free_run, env, obs, c.n_steps);
  obs = env.reset(0);
  drive(stopped, env, obs, c.n_steps);
  EXPECT_LT(stopped.actorOptimizer().stepCount(), free_run.actorOptimizer().stepCount());
  EXPECT_EQ(free_run.actorOptimizer().stepCount(), 50 * 4);
}

// ---- determinism and checkpoints ----

TEST(PpoDeterminism, SameSeedGivesABitIdenticalRun)
{
  for (const char* mode : {"learned", "normal"})
  {
    PpoConfig c = smallConfig();
    c.std_mode = mode;
    c.normalize_reward = true;
    ToyEnv env_a(9), env_b(9);
    PpoAgent a(c, env_a.observationSpace(), env_a.actionSpace(), 42);
    PpoAgent b(c, env_b.observationSpace(), env_b.actionSpace(), 42);
    Eigen::VectorXd obs_a = env_a.reset(1), obs_b = env_b.reset(1);
    a.episodeStart(0);
    b.episodeStart(0);
    EXPECT_TRUE(bitIdentical(drive(a, env_a, obs_a, 150), drive(b, env_b, obs_b, 150))) << mode;
    EXPECT_EQ(agentBytes(a), agentBytes(b)) << mode;
    EXPECT_GE(a.updates(), 4u);
    PpoAgent other(c, env_a.observationSpace(), env_a.actionSpace(), 43);
    EXPECT_FALSE(bitIdentical(a.actor().params(), other.actor().params()));
  }
}

TEST(PpoCheckpoint, RoundTripMidRolloutContinuesBitExactly)
{
  for (const char* mode : {"learned", "uniform", "adaptive", "morph"})
  {
    PpoConfig c = smallConfig();
    c.std_mode = mode;
    c.normalize_reward = true;
    c.clip_range_vf = 0.2;
    ToyEnv env_a(9);
    PpoAgent a(c, env_a.observationSpace(), env_a.actionSpace(), 1);
    Eigen::VectorXd obs_a = env_a.reset(1);
    a.episodeStart(0);
    drive(a, env_a, obs_a, 2 * c.n_steps + 13);  // two updates, then 13 steps into a rollout
    ASSERT_EQ(a.updates(), 2u);
    ASSERT_EQ(a.rolloutBuffer().steps(), 13u);
    // A transition in flight is part of the state too.
    const Eigen::VectorXd pending_action = a.act(obs_a);

    const std::string bytes = agentBytes(a);
    BinaryWriter env_state;
    env_a.saveState(env_state);
    const std::string env_bytes = env_state.release();

    ToyEnv env_b(9);
    PpoAgent b(c, env_b.observationSpace(), env_b.actionSpace(), 777);  // another seed: load must replace it all
    BinaryReader in(bytes, "checkpoint");
    b.load(in);
    EXPECT_TRUE(in.atEnd());
    BinaryReader env_in(env_bytes, "env");
    env_b.loadState(env_in);
    EXPECT_EQ(agentBytes(b), bytes);
    Eigen::VectorXd obs_b = obs_a;

    for (PpoAgent* agent : {&a, &b})
    {
      ToyEnv& env = agent == &a ? env_a : env_b;
      Eigen::VectorXd& obs = agent == &a ? obs_a : obs_b;
      env::StepResult r = env.step(pending_action);
      agent->observe(rl::singleEnvStep(obs, pending_action, r.reward, r.observation, r.terminated, r.truncated));
      obs = r.observation;
      if (r.truncated)
      {
        obs = env.reset();
        agent->episodeStart(0);
      }
    }
    const auto acts_a = drive(a, env_a, obs_a, 3 * c.n_steps);
    const auto acts_b = drive(b, env_b, obs_b, 3 * c.n_steps);
    EXPECT_TRUE(bitIdentical(acts_a, acts_b)) << mode;
    EXPECT_EQ(a.updates(), 5u);
    EXPECT_TRUE(bitIdentical(a.actor().params(), b.actor().params())) << mode;
    EXPECT_TRUE(bitIdentical(a.critic().params(), b.critic().params())) << mode;
    EXPECT_EQ(agentBytes(a), agentBytes(b)) << mode;
    EXPECT_EQ(a.metrics(), b.metrics());
  }
}

TEST(PpoCheckpoint, MismatchedOrTruncatedDataIsRejectedAndLeavesTheAgentUntouched)
{
  PpoConfig c = smallConfig();
  ToyEnv env;
  PpoAgent a(c, env.observationSpace(), env.actionSpace(), 1);
  Eigen::VectorXd obs = env.reset(0);
  drive(a, env, obs, 40);
  const std::string bytes = agentBytes(a);

  PpoAgent b(c, env.observationSpace(), env.actionSpace(), 2);
  const std::string before = agentBytes(b);
  for (size_t n = 0; n < bytes.size(); n += 97)
  {
    BinaryReader r(bytes.data(), n, "prefix");
    EXPECT_THROW(b.load(r), SerializationError) << n;
    ASSERT_EQ(agentBytes(b), before) << "a failed load of " << n << " bytes changed the agent";
  }

  const auto expect_rejected =
      [&](const PpoConfig& other, const env::Space& obs_space, const env::Space& act_space, const std::string& needle)
  {
    PpoAgent x(other, obs_space, act_space, 3);
    const std::string x_before = agentBytes(x);
    BinaryReader r(bytes, "ckpt");
    try
    {
      x.load(r);
      ADD_FAILURE() << "load did not throw (expected '" << needle << "')";
    }
    catch (const SerializationError& e)
    {
      EXPECT_TRUE(contains(e.what(), needle)) << e.what();
    }
    EXPECT_EQ(agentBytes(x), x_before);
  };
  PpoConfig wider = c;
  wider.actor_hidden_sizes = {16, 17};
  expect_rejected(wider, env.observationSpace(), env.actionSpace(), "architecture mismatch");
  PpoConfig normal = c;
  normal.std_mode = "normal";
  expect_rejected(normal, env.observationSpace(), env.actionSpace(), "std_mode");
  PpoConfig longer = c;
  longer.n_steps = 33;
  expect_rejected(longer, env.observationSpace(), env.actionSpace(), "n_steps");
  const env::Space obs4 = env::Space::box(Eigen::VectorXd::Constant(4, -1.0), Eigen::VectorXd::Constant(4, 1.0));
  expect_rejected(c, obs4, env.actionSpace(), "obs_dim");

  std::string wrong_tag = bytes;
  wrong_tag[8] = 'x';
  BinaryReader r(wrong_tag, "ckpt");
  EXPECT_THROW(b.load(r), SerializationError);
  EXPECT_EQ(agentBytes(b), before);
}

}  // namespace snake_rl::rl::test
