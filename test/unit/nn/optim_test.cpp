// Adam against hand-computed steps, its state round trip, global-norm clipping, soft target updates and
// parameter noise on flat vectors.
#include <gtest/gtest.h>

#include <cmath>

#include "nn_test_util.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/nn/parameters.h"

using namespace snake_rl;
using namespace snake_rl::nn;

TEST(Adam, MatchesAHandComputedThreeStepSequence)
{
  // lr 0.1, beta1 0.9, beta2 0.999, eps 1e-8; p0 = (1, -0.5); gradients g1 = (1, -2), g2 = (0.5, 4), g3 = (-1, 0).
  // step t: m = 0.9 m + 0.1 g; v = 0.999 v + 0.001 g^2; p -= 0.1 * (m / (1 - 0.9^t)) / (sqrt(v / (1 - 0.999^t)) + eps)
  //
  // t = 1: m = (0.1, -0.2)          v = (0.001, 0.004)         m_hat = (1, -2)  v_hat = (1, 4)
  //        step = 0.1 * (1 / (1 + 1e-8), -2 / (2 + 1e-8)) = (0.099999999, -0.0999999995)
  //        p = (0.900000001, -0.4000000005)
  // t = 2: m = (0.09 + 0.05, -0.18 + 0.4) = (0.14, 0.22)
  //        v = (0.000999 + 0.00025, 0.003996 + 0.016) = (0.001249, 0.019996)
  //        1 - 0.9^2 = 0.19, 1 - 0.999^2 = 0.001999
  //        m_hat = (0.736842105263, 1.157894736842)  v_hat = (0.624812406203, 10.003001500750)
  //        sqrt(v_hat) = (0.790450761403, 3.162752203501)
  //        step = 0.1 * m_hat / sqrt(v_hat) = (0.093217962702, 0.036610352588)
  //        p = (0.806782038298, -0.436610353088)
  // t = 3: m = (0.126 - 0.1, 0.198 + 0) = (0.026, 0.198)
  //        v = (0.001247751 + 0.001, 0.019976004 + 0) = (0.002247751, 0.019976004)
  //        1 - 0.9^3 = 0.271, 1 - 0.999^3 = 0.002997001
  //        m_hat = (0.095940959410, 0.730627306273)  v_hat = (0.750000083417, 6.665331109332)
  //        sqrt(v_hat) = (0.866025451945, 2.581730254952)
  //        step = (0.011078307004, 0.028299908638)
  //        p = (0.795703731294, -0.464910261726)
  AdamConfig config;
  config.learning_rate = 0.1;
  config.beta1 = 0.9;
  config.beta2 = 0.999;
  config.epsilon = 1e-8;
  Adam<double> adam(2, config);
  Eigen::VectorXd p(2);
  p << 1.0, -0.5;
  const double g[3][2] = {{1.0, -2.0}, {0.5, 4.0}, {-1.0, 0.0}};
  const double expected_p[3][2] = {
      {0.900000001, -0.4000000005}, {0.806782038298, -0.436610353088}, {0.795703731294, -0.464910261726}};
  const double expected_m[3][2] = {{0.1, -0.2}, {0.14, 0.22}, {0.026, 0.198}};
  const double expected_v[3][2] = {{0.001, 0.004}, {0.001249, 0.019996}, {0.002247751, 0.019976004}};
  for (int t = 0; t < 3; ++t)
  {
    adam.step(p, Eigen::Vector2d(g[t][0], g[t][1]));
    EXPECT_EQ(adam.stepCount(), t + 1);
    for (int i = 0; i < 2; ++i)
    {
      EXPECT_NEAR(p(i), expected_p[t][i], 1e-11) << "step " << t + 1 << " parameter " << i;
      EXPECT_NEAR(adam.firstMoment()(i), expected_m[t][i], 1e-15);
      EXPECT_NEAR(adam.secondMoment()(i), expected_v[t][i], 1e-15);
    }
  }

  // The float instantiation follows the same arithmetic to float precision.
  Adam<float> adam_f(2, config);
  Eigen::VectorXf pf(2);
  pf << 1.0f, -0.5f;
  for (auto t : g)
    adam_f.step(pf, Eigen::Vector2f(static_cast<float>(t[0]), static_cast<float>(t[1])));
  EXPECT_NEAR(pf(0), expected_p[2][0], 1e-6);
  EXPECT_NEAR(pf(1), expected_p[2][1], 1e-6);
}

TEST(Adam, LearningRateIsSettableBetweenSteps)
{
  Adam<double> adam(1, AdamConfig{0.1, 0.9, 0.999, 1e-8});
  Eigen::VectorXd p = Eigen::VectorXd::Constant(1, 1.0);
  adam.setLearningRate(0.0);
  adam.step(p, Eigen::VectorXd::Constant(1, 3.0));
  EXPECT_EQ(p(0), 1.0);
  EXPECT_EQ(adam.stepCount(), 1);
  // The first step of Adam moves by lr * g / |g|: here the moments saw g = 3 twice, so m_hat = 3, v_hat = 9.
  adam.setLearningRate(0.05);
  adam.step(p, Eigen::VectorXd::Constant(1, 3.0));
  EXPECT_NEAR(p(0), 1.0 - 0.05 * 3.0 / (3.0 + 1e-8), 1e-12);
  EXPECT_THROW(adam.setLearningRate(-1.0), InvalidArgument);
  EXPECT_THROW(Adam<double>(2, AdamConfig{0.1, 1.0, 0.999, 1e-8}), InvalidArgument);
  EXPECT_THROW(adam.step(p, Eigen::VectorXd::Zero(2)), ShapeError);
}

TEST(Adam, StateRoundTripContinuesBitExactly)
{
  Rng rng(1);
  Adam<float> a(50, AdamConfig{3e-4, 0.9, 0.99, 1e-7});
  Eigen::VectorXf p = nn::test::randomMatrix<float>(50, 1, rng);
  for (int i = 0; i < 5; ++i)
    a.step(p, nn::test::randomMatrix<float>(50, 1, rng));

  BinaryWriter w;
  a.save(w);
  Adam<float> b(50);
  BinaryReader r(w.buffer(), "adam");
  b.load(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_EQ(b.stepCount(), 5);
  EXPECT_EQ(b.learningRate(), 3e-4);

  Eigen::VectorXf pa = p;
  Eigen::VectorXf pb = p;
  for (int i = 0; i < 3; ++i)
  {
    const Eigen::VectorXf g = nn::test::randomMatrix<float>(50, 1, rng);
    a.step(pa, g);
    b.step(pb, g);
  }
  EXPECT_TRUE((pa.array() == pb.array()).all());

  // A state for another parameter count is rejected and leaves the optimizer as it was.
  Adam<float> wrong(49);
  BinaryReader r2(w.buffer(), "adam");
  EXPECT_THROW(wrong.load(r2), SerializationError);
  EXPECT_EQ(wrong.stepCount(), 0);
}

TEST(ClipGradNorm, ScalesToTheMaxNormAndReturnsTheOriginalNorm)
{
  Eigen::VectorXf g(2);
  g << 3.0f, 4.0f;
  EXPECT_FLOAT_EQ(clipGradNorm(g, 1.0f), 5.0f);
  EXPECT_FLOAT_EQ(g(0), 0.6f);
  EXPECT_FLOAT_EQ(g(1), 0.8f);
  EXPECT_NEAR(g.norm(), 1.0f, 1e-6);

  // Below the limit nothing changes.
  Eigen::VectorXd h(3);
  h << 1.0, -2.0, 2.0;
  EXPECT_DOUBLE_EQ(clipGradNorm(h, 10.0), 3.0);
  EXPECT_EQ(h, Eigen::Vector3d(1.0, -2.0, 2.0));
  EXPECT_THROW(clipGradNorm(h, 0.0), InvalidArgument);

  // On a network's gradient vector.
  Rng rng(2);
  Mlp<float> net(MlpConfig{{3, 4, 2}}, InitConfig(), rng);
  net.grads().setConstant(1.0f);
  const float before = clipGradNorm(net.grads(), 0.5f);
  EXPECT_NEAR(before, std::sqrt(static_cast<float>(net.numParams())), 1e-4);
  EXPECT_NEAR(net.grads().norm(), 0.5f, 1e-6);
}

TEST(SoftUpdate, MixesTargetAndOnlineByTau)
{
  Eigen::VectorXd target(2);
  target << 1.0, 2.0;
  const Eigen::Vector2d online(3.0, 6.0);
  softUpdate(target, online, 0.25);  // 0.25 * online + 0.75 * target
  EXPECT_DOUBLE_EQ(target(0), 1.5);
  EXPECT_DOUBLE_EQ(target(1), 3.0);
  EXPECT_THROW(softUpdate(target, Eigen::Vector3d::Zero(), 0.5), ShapeError);
  EXPECT_THROW(softUpdate(target, online, 1.5), InvalidArgument);

  Rng rng(3);
  MlpConfig config{{4, 5, 1}};
  Mlp<float> a(config, InitConfig(), rng);
  Mlp<float> b(config, InitConfig(), rng);
  const Eigen::VectorXf before = b.params();
  b.softUpdateFrom(a, 0.001f);
  EXPECT_TRUE(b.params().isApprox(0.001f * a.params() + 0.999f * before, 1e-6f));
  b.softUpdateFrom(a, 1.0f);
  EXPECT_TRUE((b.params().array() == a.params().array()).all());
  EXPECT_THROW(b.softUpdateFrom(Mlp<float>(MlpConfig{{4, 6, 1}}), 0.5f), ShapeError);
}

TEST(ParameterNoise, PerturbsACopyDeterministically)
{
  Rng rng(4);
  const MlpConfig config{{3, 16, 2}, Activation::Relu, Activation::Tanh};
  Mlp<float> actor(config, InitConfig(), rng);
  Mlp<float> perturbed(config);
  Rng noise_a(7);
  perturbed.perturbFrom(actor, 0.1, noise_a);
  const Eigen::VectorXf diff = perturbed.params() - actor.params();
  EXPECT_NEAR(std::sqrt(diff.squaredNorm() / diff.size()), 0.1, 0.02);  // ~N(0, 0.1^2) per parameter

  Mlp<float> again(config);
  Rng noise_b(7);
  again.perturbFrom(actor, 0.1, noise_b);
  EXPECT_TRUE((again.params().array() == perturbed.params().array()).all());
  EXPECT_THROW(again.perturbFrom(actor, -1.0, noise_b), InvalidArgument);
}
