// The PPO losses: where the clipped surrogate passes gradient, and finite-difference checks of the full policy
// and value losses against the agent's backward passes.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ppo_test_util.h"
#include "snake_rl/nn/gaussian_head.h"

namespace snake_rl::rl::test
{
namespace
{
Eigen::MatrixXf randomMatrix(Eigen::Index rows, Eigen::Index cols, Rng& rng, double scale = 1.0)
{
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r)
      m(r, c) = static_cast<float>(scale * normal(rng));
  return m;
}

struct Case
{
  float advantage;
  float ratio;
  bool clipped;  // the clip is active: no gradient
};
}  // namespace

TEST(PpoSurrogate, GradientVanishesExactlyWhereTheClipIsActive)
{
  const std::vector<Case> cases = {
      {1.0f, 1.5f, true},    // A > 0, r > 1 + eps
      {2.0f, 1.25f, true},   // just beyond the upper bound
      {-1.0f, 0.5f, true},   // A < 0, r < 1 - eps
      {-0.5f, 0.75f, true},  // just below the lower bound
      {1.0f, 0.5f, false},   // A > 0, r < 1 - eps: the unclipped term is the minimum
      {-1.0f, 1.5f, false},  // A < 0, r > 1 + eps
      {1.0f, 1.1f, false},   // inside the trust region
      {-1.0f, 0.9f, false}, {0.7f, 1.0f, false}, {-0.3f, 1.19f, false},
  };
  const float eps = 0.2f;
  const auto m = static_cast<Eigen::Index>(cases.size());
  Rng rng(7);
  const Eigen::MatrixXf mean = randomMatrix(2, m, rng);
  const Eigen::MatrixXf log_std = randomMatrix(2, m, rng, 0.3);
  const Eigen::MatrixXf actions = mean + randomMatrix(2, m, rng);
  Eigen::RowVectorXf log_probs;
  nn::GaussianHead<float>::logProb(mean, log_std, actions, log_probs);
  Eigen::VectorXf old_log_probs(m), advantages(m);
  double expected_loss = 0.0;
  int outside = 0;
  for (Eigen::Index j = 0; j < m; ++j)
  {
    const Case& c = cases[static_cast<size_t>(j)];
    old_log_probs(j) = log_probs(j) - std::log(c.ratio);
    advantages(j) = c.advantage;
    const double r = std::exp(static_cast<double>(log_probs(j)) - old_log_probs(j));
    expected_loss -= std::min(r * c.advantage, std::clamp(r, 0.8, 1.2) * c.advantage);
    outside += std::abs(r - 1.0) > eps ? 1 : 0;
  }
  expected_loss /= static_cast<double>(m);

  Eigen::MatrixXf grad_mean, grad_log_std;
  const SurrogateStats stats =
      clippedSurrogateGaussian(mean, log_std, actions, old_log_probs, advantages, eps, grad_mean, grad_log_std);
  EXPECT_NEAR(stats.loss, expected_loss, 1e-5);
  EXPECT_DOUBLE_EQ(stats.clip_fraction, static_cast<double>(outside) / static_cast<double>(m));
  EXPECT_GT(stats.approx_kl, 0.0);
  for (Eigen::Index j = 0; j < m; ++j)
  {
    const Case& c = cases[static_cast<size_t>(j)];
    if (c.clipped)
    {
      EXPECT_EQ(grad_mean.col(j).norm(), 0.0f) << "sample " << j;
      EXPECT_EQ(grad_log_std.col(j).norm(), 0.0f) << "sample " << j;
    }
    else
    {
      EXPECT_GT(grad_mean.col(j).norm(), 1e-4f) << "sample " << j;
      EXPECT_GT(grad_log_std.col(j).norm(), 1e-4f) << "sample " << j;
    }
  }
}

TEST(PpoSurrogate, GradientOfTheUnclippedSamplesIsMinusAdvantageTimesRatio)
{
  Eigen::RowVectorXf new_lp(3);
  new_lp << 0.0f, 0.1f, -0.1f;
  Eigen::VectorXf old_lp = Eigen::VectorXf::Zero(3);
  Eigen::VectorXf adv(3);
  adv << 1.0f, -2.0f, 0.5f;
  Eigen::RowVectorXf grad;
  clippedSurrogate(new_lp, old_lp, adv, 0.2f, grad);
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(grad(j), -adv(j) * std::exp(new_lp(j)) / 3.0f, 1e-7f);
  EXPECT_THROW(clippedSurrogate(new_lp, Eigen::VectorXf::Zero(2), adv, 0.2f, grad), ShapeError);
}

namespace
{
/// A batch of M samples whose ratios under `agent`'s current policy are `ratios` (well away from the clip
/// boundaries, so finite differences never cross a kink).
RolloutBatch makeBatch(PpoAgent& agent, const std::vector<float>& ratios, uint64_t seed)
{
  Rng rng(seed);
  const auto m = static_cast<Eigen::Index>(ratios.size());
  RolloutBatch b;
  b.obs = randomMatrix(3, m, rng);
  const Eigen::MatrixXf mean = agent.actor().forward(b.obs);
  b.actions = mean + randomMatrix(2, m, rng, 0.8);
  const Eigen::VectorXf log_std = agent.actor().gaussianHead().logStd();
  Eigen::RowVectorXf lp;
  nn::GaussianHead<float>::logProb(mean, log_std, b.actions, lp);
  b.old_log_probs.resize(m);
  b.advantages.resize(m);
  b.returns.resize(m);
  b.old_values.resize(m);
  for (Eigen::Index j = 0; j < m; ++j)
  {
    b.old_log_probs(j) = lp(j) - std::log(ratios[static_cast<size_t>(j)]);
    b.advantages(j) = static_cast<float>(normal(rng));
    b.returns(j) = static_cast<float>(normal(rng));
    b.old_values(j) = static_cast<float>(normal(rng, 0.0, 0.3));
    b.indices.push_back(static_cast<size_t>(j));
  }
  return b;
}

/// Central differences of `loss` over every entry of `params`, against `analytic`.
template <typename Loss>
void expectGradientMatches(Eigen::Map<Eigen::VectorXf> params, const Eigen::VectorXf& analytic, Loss loss, double h,
                           double abs_tol, double rel_tol)
{
  int checked_nonzero = 0;
  for (Eigen::Index i = 0; i < params.size(); ++i)
  {
    const float saved = params(i);
    params(i) = static_cast<float>(saved + h);
    const double up = loss();
    params(i) = static_cast<float>(saved - h);
    const double down = loss();
    params(i) = saved;
    const double numeric = (up - down) / (2.0 * h);
    EXPECT_NEAR(numeric, analytic(i), abs_tol + rel_tol * std::abs(analytic(i))) << "parameter " << i;
    checked_nonzero += std::abs(analytic(i)) > 1e-3 ? 1 : 0;
  }
  // A check of zeros against zeros would prove nothing.
  EXPECT_GT(checked_nonzero, params.size() / 4);
}
}  // namespace

TEST(PpoPolicyLoss, GradientMatchesFiniteDifferencesLearnedStd)
{
  PpoConfig c = smallConfig();
  c.actor_hidden_sizes = {8, 8};
  c.ent_coef = 0.05;
  c.log_std_init = -0.3;
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 3);
  // Make the mean depend visibly on the parameters (the 0.01 output gain makes its gradients tiny).
  agent.actor().layer(agent.actor().numLayers() - 1).weight() *= 50.0f;
  const RolloutBatch batch =
      makeBatch(agent, {1.0f, 1.5f, 0.6f, 1.05f, 0.95f, 1.6f, 0.5f, 1.0f, 1.1f, 0.9f, 1.4f, 0.7f}, 11);

  const PpoAgent::PolicyLossStats stats = agent.policyLoss(batch, true);
  EXPECT_GT(stats.surrogate.clip_fraction, 0.2);  // the batch exercises the clipped branch
  const Eigen::VectorXf analytic = agent.actor().grads();
  // The log-std parameters (the last act_dim entries) get gradient in the learned mode.
  EXPECT_GT(analytic.tail(2).norm(), 1e-3f);
  expectGradientMatches(
      agent.actor().params(), analytic, [&] { return agent.policyLoss(batch, false).total; }, 1e-3, 2e-3, 3e-2);
}

TEST(PpoPolicyLoss, GradientMatchesFiniteDifferencesSampledStd)
{
  PpoConfig c = smallConfig();
  c.actor_hidden_sizes = {8};
  c.std_mode = "normal";
  c.ent_coef = 0.05;  // constant in the sampled modes: it must not reach the gradient
  ToyEnv env;
  PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 4);
  agent.actor().layer(agent.actor().numLayers() - 1).weight() *= 50.0f;
  // The sampled modes read each sample's std from the agent's per-sample storage, zero (std 1) here; the
  // batch's old log-probs are computed with the head's log std, also 0.
  const RolloutBatch batch = makeBatch(agent, {1.0f, 1.5f, 0.6f, 1.05f, 0.95f, 1.0f, 1.1f, 0.7f}, 12);
  agent.policyLoss(batch, true);
  const Eigen::VectorXf analytic = agent.actor().grads();
  EXPECT_EQ(analytic.tail(2).norm(), 0.0f);  // only the mean is trained
  expectGradientMatches(
      agent.actor().params(), analytic, [&] { return agent.policyLoss(batch, false).total; }, 1e-3, 2e-3, 3e-2);
}

TEST(PpoValueLoss, GradientMatchesFiniteDifferencesWithValueClipping)
{
  for (double clip_vf : {0.0, 0.2})
  {
    PpoConfig c = smallConfig();
    c.critic_hidden_sizes = {8, 8};
    c.clip_range_vf = clip_vf;
    ToyEnv env;
    PpoAgent agent(c, env.observationSpace(), env.actionSpace(), 5);
    RolloutBatch batch = makeBatch(agent, std::vector<float>(12, 1.0f), 13);
    // Keep every old value at least 0.05 from the clip edges so no difference crosses a kink.
    const Eigen::MatrixXf v = agent.critic().forward(batch.obs);
    for (Eigen::Index j = 0; j < batch.old_values.size(); ++j)
      batch.old_values(j) = v(0, j) + (j % 3 == 0 ? 0.5f : j % 3 == 1 ? -0.6f : 0.05f);
    const double loss = agent.valueLoss(batch, true);
    EXPECT_GT(loss, 0.0);
    const Eigen::VectorXf analytic = agent.critic().grads();
    expectGradientMatches(
        agent.critic().params(), analytic, [&] { return agent.valueLoss(batch, false); }, 1e-3, 2e-3, 3e-2);
  }
}

}  // namespace snake_rl::rl::test
