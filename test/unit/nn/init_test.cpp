// Orthogonal and fan-in uniform initialization: orthogonality with gain, bounds, and seeding.
#include <gtest/gtest.h>

#include <cmath>

#include "snake_rl/nn/init.h"
#include "snake_rl/nn/mlp.h"

using namespace snake_rl;
using namespace snake_rl::nn;

TEST(OrthogonalInit, RowsAreOrthogonalWithGainForSquareAndWideMatrices)
{
  for (const auto& shape : {std::pair<int, int>{6, 6}, {4, 9}, {1, 5}})
  {
    Rng rng(1);
    Eigen::MatrixXd w(shape.first, shape.second);
    orthogonalInit<double>(w, 1.5, rng);
    const Eigen::MatrixXd wwt = w * w.transpose();
    EXPECT_TRUE(wwt.isApprox(2.25 * Eigen::MatrixXd::Identity(shape.first, shape.first), 1e-12))
        << shape.first << "x" << shape.second << ":\n"
        << wwt;
  }
}

TEST(OrthogonalInit, ColumnsAreOrthogonalForTallMatrices)
{
  Rng rng(2);
  Eigen::MatrixXf w(10, 3);
  orthogonalInit<float>(w, std::sqrt(2.0), rng);
  EXPECT_TRUE((w.transpose() * w).isApprox(2.0f * Eigen::MatrixXf::Identity(3, 3), 1e-5f));
}

TEST(OrthogonalInit, IsUnbiasedLikeAHaarRandomRotation)
{
  // Householder QR alone leaves Q biased (its diagonal sign follows R's convention); with the sign fix every
  // entry of a Haar-random orthogonal n x n matrix has mean 0 and variance 1/n. 400 draws of 8 x 8: the mean
  // of the diagonal has a standard deviation of sqrt(1 / (8 * 8 * 400)) = 0.0063.
  Rng rng(7);
  Eigen::MatrixXd w(8, 8);
  double diagonal = 0.0;
  double square = 0.0;
  const int draws = 400;
  for (int i = 0; i < draws; ++i)
  {
    orthogonalInit<double>(w, 1.0, rng);
    diagonal += w.diagonal().mean();
    square += w.array().square().mean();
  }
  EXPECT_NEAR(diagonal / draws, 0.0, 0.025);
  EXPECT_NEAR(square / draws, 1.0 / 8.0, 1e-12);  // rows of unit norm
}

TEST(OrthogonalInit, SameSeedSameWeightsDifferentSeedDifferent)
{
  Eigen::MatrixXf a(8, 5);
  Eigen::MatrixXf b(8, 5);
  Eigen::MatrixXf c(8, 5);
  Rng r1(42);
  Rng r2(42);
  Rng r3(43);
  orthogonalInit<float>(a, 1.0, r1);
  orthogonalInit<float>(b, 1.0, r2);
  orthogonalInit<float>(c, 1.0, r3);
  EXPECT_TRUE((a.array() == b.array()).all());
  EXPECT_GT((a - c).norm(), 0.1f);
}

TEST(FanInUniformInit, StaysWithinGainOverSqrtFanInAndFillsTheRange)
{
  Rng rng(3);
  Eigen::MatrixXd w(200, 50);
  fanInUniformInit<double>(w, 2.0, rng);
  const double bound = 2.0 / std::sqrt(50.0);
  EXPECT_LE(w.cwiseAbs().maxCoeff(), bound);
  EXPECT_GT(w.cwiseAbs().maxCoeff(), 0.99 * bound);
  EXPECT_NEAR(w.mean(), 0.0, 0.01);
  // Variance of U(-b, b) is b^2 / 3.
  EXPECT_NEAR((w.array() - w.mean()).square().mean(), bound * bound / 3.0, 0.01 * bound * bound);
}

TEST(MlpInit, SameSeedSameNetworkAndTheBiasOptions)
{
  MlpConfig config{{4, 32, 32, 2}, Activation::Tanh};
  InitConfig init;
  init.weights = WeightInit::Orthogonal;
  init.bias = BiasInit::Zero;
  init.hidden_gain = std::sqrt(2.0);
  init.output_gain = 0.01;
  Rng r1(5);
  Rng r2(5);
  Rng r3(6);
  Mlp<float> a(config, init, r1);
  Mlp<float> b(config, init, r2);
  Mlp<float> c(config, init, r3);
  EXPECT_TRUE((a.params().array() == b.params().array()).all());
  EXPECT_GT((a.params() - c.params()).norm(), 0.1f);
  EXPECT_EQ(a.layer(1).bias().squaredNorm(), 0.0f);
  // The output layer (2 x 32) is wide: W W^T = 0.01^2 I.
  const Eigen::MatrixXf w = a.layer(2).weight();
  EXPECT_TRUE((w * w.transpose()).isApprox(1e-4f * Eigen::MatrixXf::Identity(2, 2), 1e-4f));

  // float and double networks from the same seed agree to rounding (the draws are made in double).
  Rng r4(5);
  Mlp<double> d(config, init, r4);
  EXPECT_LT((d.params().cast<float>() - a.params()).cwiseAbs().maxCoeff(), 1e-6f);

  init.bias = BiasInit::FanInUniform;
  Rng r5(5);
  Mlp<float> e(config, init, r5);
  EXPECT_GT(e.layer(0).bias().cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_LE(e.layer(0).bias().cwiseAbs().maxCoeff(), 0.5f);  // 1 / sqrt(4)
}
