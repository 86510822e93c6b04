// Finite-difference checks (double precision, central differences) of every analytic gradient of the nn
// layer: Dense, activations, MLPs (plain, with a side input, with both heads), the heads alone, PPO's
// normal/uniform mixture and the losses.
// Each check evaluates a scalar loss L = sum(R .* output) with a random R, so dL/doutput = R.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "nn_test_util.h"
#include "snake_rl/nn/activation.h"
#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/dueling_head.h"
#include "snake_rl/nn/gaussian_head.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/nn/normal_uniform_mixture.h"

using namespace snake_rl;
using namespace snake_rl::nn;
using nn::test::kGradTolerance;
using nn::test::maxGradientError;
using nn::test::randomMatrix;
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

namespace
{
const std::vector<Activation> kActivations = {Activation::Identity, Activation::Relu, Activation::Tanh};

double dot(const Eigen::Ref<const Mat>& a, const Eigen::Ref<const Mat>& b)
{
  return (a.array() * b.array()).sum();
}
}  // namespace

TEST(GradientCheck, DetectsAWrongGradient)
{
  // The checker itself must be able to fail: a gradient 1% off is far above the tolerance.
  Rng rng(1);
  Vec x = randomMatrix(10, 1, rng);
  const Vec wrong = 2.02 * x;
  const double error = maxGradientError([&] { return x.squaredNorm(); }, x.data(), wrong.data(), x.size(), 10, rng);
  EXPECT_GT(error, 100 * kGradTolerance);
  const Vec right = 2.0 * x;
  EXPECT_LT(maxGradientError([&] { return x.squaredNorm(); }, x.data(), right.data(), x.size(), 10, rng),
            kGradTolerance);
}

TEST(GradientCheck, DenseInputWeightsAndBiasForEveryActivation)
{
  for (const Activation act : kActivations)
  {
    SCOPED_TRACE(activationName(act));
    Rng rng(2);
    Dense<double> layer(6, 4, act);
    Vec params = randomMatrix(layer.numParams(), 1, rng);
    Vec grads = Vec::Zero(layer.numParams());
    layer.bind(params.data(), grads.data());
    Mat x = randomMatrix(6, 5, rng);
    const Mat r = randomMatrix(4, 5, rng);
    auto loss = [&] { return dot(layer.forward(x), r); };

    layer.forward(x);
    const Mat dx = layer.backward(r);
    std::string worst;
    EXPECT_LT(maxGradientError(loss, x.data(), dx.data(), x.size(), 100, rng, &worst), kGradTolerance) << worst;
    // W is the first out*in entries of the bound storage, b the last out.
    const Eigen::Index nw = 4 * 6;
    EXPECT_LT(maxGradientError(loss, params.data(), grads.data(), nw, 100, rng, &worst), kGradTolerance) << worst;
    EXPECT_LT(maxGradientError(loss, params.data() + nw, grads.data() + nw, 4, 100, rng, &worst), kGradTolerance)
        << worst;
  }
}

TEST(GradientCheck, StandAloneActivations)
{
  for (const Activation act : kActivations)
  {
    SCOPED_TRACE(activationName(act));
    Rng rng(3);
    Mat x = randomMatrix(5, 4, rng);
    const Mat r = randomMatrix(5, 4, rng);
    Mat y(5, 4);
    auto loss = [&]
    {
      activate<double>(act, x, y);
      return dot(y, r);
    };
    loss();
    Mat dx(5, 4);
    activationBackward<double>(act, y, r, dx);
    std::string worst;
    EXPECT_LT(maxGradientError(loss, x.data(), dx.data(), x.size(), 100, rng, &worst), kGradTolerance) << worst;
  }
}

TEST(GradientCheck, ThreeLayerMlpInputAndAllParameters)
{
  for (const Activation hidden : kActivations)
    for (const Activation output : {Activation::Identity, Activation::Tanh})
    {
      SCOPED_TRACE(activationName(hidden) + "/" + activationName(output));
      Rng rng(4);
      MlpConfig config{{5, 7, 6, 3}};
      config.hidden = hidden;
      config.output = output;
      Mlp<double> net(config, InitConfig(), rng);
      net.params() += 0.1 * randomMatrix(net.numParams(), 1, rng);  // nonzero biases
      Mat x = randomMatrix(5, 4, rng);
      const Mat r = randomMatrix(3, 4, rng);
      auto loss = [&] { return dot(net.forward(x), r); };

      net.zeroGrad();
      net.forward(x);
      const Mat dx = net.backward(r);
      std::string worst;
      EXPECT_LT(maxGradientError(loss, x.data(), dx.data(), x.size(), 1000, rng, &worst), kGradTolerance) << worst;
      EXPECT_LT(maxGradientError(loss, net.params().data(), net.grads().data(), net.numParams(), 1000, rng, &worst),
                kGradTolerance)
          << worst;
    }
}

TEST(GradientCheck, MlpWithSideInputAtTheSecondLayer)
{
  // The DDPG critic: Q(s, a) with the action joining layer 1's input.
  Rng rng(5);
  MlpConfig config{{4, 8, 6, 1}};
  config.hidden = Activation::Relu;
  config.side_input_dim = 2;
  config.side_input_layer = 1;
  Mlp<double> net(config, InitConfig(), rng);
  net.params() += 0.1 * randomMatrix(net.numParams(), 1, rng);
  Mat s = randomMatrix(4, 3, rng);
  Mat a = randomMatrix(2, 3, rng);
  const Mat r = randomMatrix(1, 3, rng);
  auto loss = [&] { return dot(net.forward(s, a), r); };

  net.zeroGrad();
  net.forward(s, a);
  const Mat ds = net.backward(r);
  const Mat da = net.sideInputGrad();
  ASSERT_EQ(da.rows(), 2);
  ASSERT_EQ(da.cols(), 3);
  std::string worst;
  EXPECT_LT(maxGradientError(loss, s.data(), ds.data(), s.size(), 100, rng, &worst), kGradTolerance) << worst;
  EXPECT_LT(maxGradientError(loss, a.data(), da.data(), a.size(), 100, rng, &worst), kGradTolerance) << worst;
  EXPECT_LT(maxGradientError(loss, net.params().data(), net.grads().data(), net.numParams(), 1000, rng, &worst),
            kGradTolerance)
      << worst;
}

TEST(GradientCheck, BackwardModesAgreeWithTheFullPass)
{
  Rng rng(6);
  MlpConfig config{{3, 5, 2}};
  config.hidden = Activation::Tanh;
  Mlp<double> net(config, InitConfig(), rng);
  const Mat x = randomMatrix(3, 4, rng);
  const Mat r = randomMatrix(2, 4, rng);

  net.zeroGrad();
  net.forward(x);
  const Mat dx_all = net.backward(r, Grads::All);
  const Vec g_all = net.grads();

  net.zeroGrad();
  net.forward(x);
  EXPECT_EQ(net.backward(r, Grads::Params).size(), 0);
  EXPECT_TRUE(net.grads().isApprox(g_all, 1e-14));

  net.zeroGrad();
  net.forward(x);
  const Mat dx_input = net.backward(r, Grads::Input);
  EXPECT_TRUE(dx_input.isApprox(dx_all, 1e-14));
  EXPECT_EQ(net.grads().squaredNorm(), 0.0) << "Grads::Input must leave parameter gradients untouched";

  // Parameter gradients accumulate: two backward passes give twice the gradient.
  net.zeroGrad();
  net.forward(x);
  net.backward(r);
  net.backward(r);
  EXPECT_TRUE(net.grads().isApprox(2.0 * g_all, 1e-14));
}

TEST(GradientCheck, DuelingHeadFeaturesAndStreams)
{
  Rng rng(7);
  DuelingHead<double> head(6, 4);
  Vec params = randomMatrix(head.numParams(), 1, rng);
  Vec grads = Vec::Zero(head.numParams());
  head.bind(params.data(), grads.data());
  Mat f = randomMatrix(6, 5, rng);
  const Mat r = randomMatrix(4, 5, rng);
  auto loss = [&] { return dot(head.forward(f), r); };

  head.forward(f);
  const Mat df = head.backward(r);
  std::string worst;
  EXPECT_LT(maxGradientError(loss, f.data(), df.data(), f.size(), 100, rng, &worst), kGradTolerance) << worst;
  EXPECT_LT(maxGradientError(loss, params.data(), grads.data(), params.size(), 100, rng, &worst), kGradTolerance)
      << worst;
}

TEST(GradientCheck, MlpWithDuelingHead)
{
  Rng rng(8);
  MlpConfig config{{4, 10, 10, 3}};
  config.head = Head::Dueling;
  Mlp<double> net(config, InitConfig(), rng);
  net.params() += 0.1 * randomMatrix(net.numParams(), 1, rng);
  Mat x = randomMatrix(4, 6, rng);
  const Mat r = randomMatrix(3, 6, rng);
  auto loss = [&] { return dot(net.forward(x), r); };
  net.zeroGrad();
  net.forward(x);
  const Mat dx = net.backward(r);
  std::string worst;
  EXPECT_LT(maxGradientError(loss, x.data(), dx.data(), x.size(), 100, rng, &worst), kGradTolerance) << worst;
  EXPECT_LT(maxGradientError(loss, net.params().data(), net.grads().data(), net.numParams(), 1000, rng, &worst),
            kGradTolerance)
      << worst;
}

TEST(GradientCheck, GaussianLogProbWithRespectToMeanAndLogStd)
{
  Rng rng(9);
  GaussianHead<double> head(3);
  Vec log_std = 0.3 * randomMatrix(3, 1, rng);
  Vec log_std_grad = Vec::Zero(3);
  head.bind(log_std.data(), log_std_grad.data());
  Mat mean = randomMatrix(3, 7, rng);
  const Mat actions = randomMatrix(3, 7, rng, 1.5);
  const Eigen::RowVectorXd c = randomMatrix(1, 7, rng);
  Eigen::RowVectorXd logp;
  auto loss = [&]
  {
    head.logProb(mean, actions, logp);
    return logp.dot(c);
  };
  Mat dmean;
  head.logProbBackward(mean, actions, c, dmean);
  std::string worst;
  EXPECT_LT(maxGradientError(loss, mean.data(), dmean.data(), mean.size(), 100, rng, &worst), kGradTolerance) << worst;
  EXPECT_LT(maxGradientError(loss, log_std.data(), log_std_grad.data(), 3, 100, rng, &worst), kGradTolerance) << worst;

  // The per-sample-std form gives the same mean gradient for a broadcast log-std.
  Mat dmean2;
  GaussianHead<double>::logProbGradMean(mean, log_std, actions, c, dmean2);
  EXPECT_TRUE(dmean2.isApprox(dmean, 1e-14));
  // ... and its own mean gradient is right with a different log-std per column.
  const Mat per_sample = 0.3 * randomMatrix(3, 7, rng);
  auto loss2 = [&]
  {
    GaussianHead<double>::logProb(mean, per_sample, actions, logp);
    return logp.dot(c);
  };
  GaussianHead<double>::logProbGradMean(mean, per_sample, actions, c, dmean2);
  EXPECT_LT(maxGradientError(loss2, mean.data(), dmean2.data(), mean.size(), 100, rng, &worst), kGradTolerance)
      << worst;
}

TEST(GradientCheck, GaussianEntropyWithRespectToLogStd)
{
  Rng rng(10);
  GaussianHead<double> head(4);
  Vec log_std = randomMatrix(4, 1, rng);
  Vec log_std_grad = Vec::Zero(4);
  head.bind(log_std.data(), log_std_grad.data());
  head.entropyBackward(-0.7);  // dL/dentropy for L = -0.7 * entropy
  std::string worst;
  EXPECT_LT(
      maxGradientError([&] { return -0.7 * head.entropy(); }, log_std.data(), log_std_grad.data(), 4, 10, rng, &worst),
      kGradTolerance)
      << worst;
}

TEST(GradientCheck, MlpWithGaussianHeadEndToEnd)
{
  // PPO's actor loss shape: L = c . log_prob(actions | mean(x), log_std) + k * entropy.
  Rng rng(11);
  MlpConfig config{{3, 8, 2}};
  config.hidden = Activation::Tanh;
  config.head = Head::Gaussian;
  InitConfig init;
  init.log_std = -0.5;
  Mlp<double> net(config, init, rng);
  net.gaussianHead().logStd() += 0.2 * randomMatrix(2, 1, rng);
  Mat x = randomMatrix(3, 5, rng);
  const Mat actions = randomMatrix(2, 5, rng);
  const Eigen::RowVectorXd c = randomMatrix(1, 5, rng);
  const double k = 0.01;
  Eigen::RowVectorXd logp;
  auto loss = [&]
  {
    const Mat mean = net.forward(x);
    net.gaussianHead().logProb(mean, actions, logp);
    return logp.dot(c) + k * net.gaussianHead().entropy();
  };
  net.zeroGrad();
  const Mat mean = net.forward(x);
  Mat dmean;
  net.gaussianHead().logProbBackward(mean, actions, c, dmean);
  net.gaussianHead().entropyBackward(k);
  const Mat dx = net.backward(dmean);
  std::string worst;
  EXPECT_LT(maxGradientError(loss, x.data(), dx.data(), x.size(), 100, rng, &worst), kGradTolerance) << worst;
  EXPECT_LT(maxGradientError(loss, net.params().data(), net.grads().data(), net.numParams(), 1000, rng, &worst),
            kGradTolerance)
      << worst;
}

TEST(GradientCheck, NormalUniformMixtureLogProbWithRespectToMeanLogStdAndWeight)
{
  // PPO's morph distribution. Actions inside and outside the box (outside only the normal part has mass), a
  // log-std shared by the batch and one per sample; none within 1e-3 of a bound, where the density jumps.
  using Mix = NormalUniformMixture<double>;
  Rng rng(12);
  const Vec low = (Vec(3) << -1.0, -0.5, -2.0).finished();
  const Vec high = (Vec(3) << 1.0, 1.5, 0.0).finished();
  Mat mean = randomMatrix(3, 9, rng, 0.7);
  Mat actions = randomMatrix(3, 9, rng, 1.3);
  int outside = 0;
  for (Eigen::Index j = 0; j < actions.cols(); ++j)
    for (Eigen::Index i = 0; i < 3; ++i)
    {
      if (std::abs(actions(i, j) - low[i]) < 1e-3 || std::abs(actions(i, j) - high[i]) < 1e-3)
        actions(i, j) += 0.01;
      outside += (actions(i, j) < low[i] || actions(i, j) > high[i]) ? 1 : 0;
    }
  ASSERT_GT(outside, 0);
  ASSERT_LT(outside, actions.size());
  const Eigen::RowVectorXd c = randomMatrix(1, 9, rng);
  for (const Mat& start : {Mat(-0.4 + 0.3 * randomMatrix(3, 1, rng).array()), Mat(0.3 * randomMatrix(3, 9, rng))})
  {
    Mat log_std = start;
    for (double w : {0.0, 0.2, 0.9})
    {
      SCOPED_TRACE("weight " + std::to_string(w) + ", log-std columns " + std::to_string(log_std.cols()));
      double weight = w;
      Eigen::RowVectorXd logp;
      auto loss = [&]
      {
        Mix::logProb(mean, log_std, weight, low, high, actions, logp);
        return logp.dot(c);
      };
      Mat dmean;
      Mat dlog_std;
      double dweight = 0.0;
      Mix::logProbBackward(mean, log_std, weight, low, high, actions, c, {&dmean, &dlog_std, &dweight});
      // The loss sums 27 log-densities of up to ~10 each: its rounding (~1e-14) gives the central difference an
      // absolute error near 1e-8, so gradients below 1e-2 (a normal part with a small share) compare absolutely.
      const double floor = 1e-2;
      std::string worst;
      EXPECT_LT(maxGradientError(loss, mean.data(), dmean.data(), mean.size(), 100, rng, &worst, floor), kGradTolerance)
          << worst;
      EXPECT_LT(maxGradientError(loss, log_std.data(), dlog_std.data(), log_std.size(), 100, rng, &worst, floor),
                kGradTolerance)
          << worst;
      if (w > 0.0)  // at w = 0 the central difference would step outside [0, 1)
      {
        EXPECT_LT(maxGradientError(loss, &weight, &dweight, 1, 1, rng, &worst, floor), kGradTolerance) << worst;
      }
    }
  }
}

TEST(GradientCheck, MseAndHuberLossesPlainAndWeighted)
{
  Rng rng(12);
  Mat p = randomMatrix(2, 9, rng, 2.0);
  const Mat t = randomMatrix(2, 9, rng);
  const Vec w = randomMatrix(9, 1, rng).cwiseAbs();
  const double delta = 1.0;
  // Keep every |p - t| at least 1e-3 from the Huber kink, where the second derivative jumps.
  for (Eigen::Index i = 0; i < p.size(); ++i)
    if (std::abs(std::abs(p(i) - t(i)) - delta) < 1e-3)
      p(i) += 0.01;
  Mat grad;
  Mat scratch;
  std::string worst;

  mseLoss<double>(p, t, grad);
  EXPECT_LT(maxGradientError([&] { return mseLoss<double>(p, t, scratch); }, p.data(), grad.data(), p.size(), 100, rng,
                             &worst),
            kGradTolerance)
      << worst;
  mseLoss<double>(p, t, w, grad);
  EXPECT_LT(maxGradientError([&] { return mseLoss<double>(p, t, w, scratch); }, p.data(), grad.data(), p.size(), 100,
                             rng, &worst),
            kGradTolerance)
      << worst;
  huberLoss<double>(p, t, delta, grad);
  EXPECT_LT(maxGradientError([&] { return huberLoss<double>(p, t, delta, scratch); }, p.data(), grad.data(), p.size(),
                             100, rng, &worst),
            kGradTolerance)
      << worst;
  huberLoss<double>(p, t, delta, w, grad);
  EXPECT_LT(maxGradientError([&] { return huberLoss<double>(p, t, delta, w, scratch); }, p.data(), grad.data(),
                             p.size(), 100, rng, &worst),
            kGradTolerance)
      << worst;
  // Both Huber regimes were exercised.
  const Eigen::ArrayXXd d = (p - t).array().abs();
  EXPECT_GT((d > delta).count(), 0);
  EXPECT_GT((d < delta).count(), 0);
}
