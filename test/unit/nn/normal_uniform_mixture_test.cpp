// PPO's morph distribution, the normal/uniform mixture: it is a density (integrates to 1), it is the normal
// at w = 0, its samples follow it, and bad arguments are refused. The gradients are checked in
// gradient_check_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/nn/gaussian_head.h"
#include "snake_rl/nn/normal_uniform_mixture.h"

using namespace snake_rl;
using namespace snake_rl::nn;
using Mix = NormalUniformMixture<double>;
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

namespace
{
double density1d(double a, double mean, double log_std, double w, double low, double high)
{
  Eigen::RowVectorXd lp;
  Mix::logProb(Mat::Constant(1, 1, mean), Mat::Constant(1, 1, log_std), w, Vec::Constant(1, low),
               Vec::Constant(1, high), Mat::Constant(1, 1, a), lp);
  return std::exp(lp(0));
}
}  // namespace

TEST(NormalUniformMixture, IntegratesToOneForEveryWeightAndMean)
{
  // The midpoint rule over [-12, 12], fine enough for a std of 0.2; the box [-1, 2] has jumps at its bounds,
  // which fall on cell edges.
  const double step = 1e-3;
  for (double w : {0.0, 0.3, 0.8, 0.99})
    for (double mean : {0.0, 1.9, -3.0})
    {
      double sum = 0.0;
      for (double a = -12.0 + step / 2; a < 12.0; a += step)
        sum += density1d(a, mean, std::log(0.2), w, -1.0, 2.0) * step;
      EXPECT_NEAR(sum, 1.0, 1e-6) << "w " << w << ", mean " << mean;
    }
  // Inside the box far from the mean the density is the uniform's share alone.
  EXPECT_NEAR(density1d(1.9, -0.5, std::log(0.1), 0.3, -1.0, 2.0), 0.3 / 3.0, 1e-12);
  // Outside the box only the normal part is left.
  EXPECT_NEAR(density1d(2.1, 2.0, 0.0, 0.3, -1.0, 2.0), 0.7 * std::exp(-0.005) / std::sqrt(2 * M_PI), 1e-12);
}

TEST(NormalUniformMixture, IsTheGaussianAtWeightZero)
{
  Rng rng(3);
  Mat mean(2, 5), log_std(2, 5), actions(2, 5);
  for (Eigen::Index k = 0; k < mean.size(); ++k)
  {
    mean(k) = normal(rng);
    log_std(k) = 0.3 * normal(rng);
    actions(k) = 2.0 * normal(rng);
  }
  Eigen::RowVectorXd mix, gauss;
  Mix::logProb(mean, log_std, 0.0, Vec::Constant(2, -1.0), Vec::Constant(2, 1.0), actions, mix);
  GaussianHead<double>::logProb(mean, log_std, actions, gauss);
  EXPECT_TRUE(mix.isApprox(gauss, 1e-12));
  Mat grad_mix, grad_gauss;
  const Eigen::RowVectorXd c = Eigen::RowVectorXd::LinSpaced(5, -1.0, 1.0);
  Mix::logProbBackward(mean, log_std, 0.0, Vec::Constant(2, -1.0), Vec::Constant(2, 1.0), actions, c,
                       {&grad_mix, nullptr, nullptr});
  GaussianHead<double>::logProbGradMean(mean, log_std, actions, c, grad_gauss);
  EXPECT_TRUE(grad_mix.isApprox(grad_gauss, 1e-12));
}

TEST(NormalUniformMixture, SamplesFollowTheMixture)
{
  // 200,000 draws of one dimension, mean 0.5, std 0.1, w 0.4, box [-1, 1]: the share in [0.8, 1] (almost all
  // uniform mass: 0.4 * 0.2 / 2 plus the normal's tail beyond 3 std, 0.6 * 0.00135) and the mean and variance.
  Rng rng(7);
  const int n = 200000;
  Mat draws;
  Mix::sample(Mat::Constant(1, n, 0.5), Mat::Constant(1, 1, std::log(0.1)), 0.4, Vec::Constant(1, -1.0),
              Vec::Constant(1, 1.0), rng, draws);
  const double share = ((draws.array() >= 0.8) && (draws.array() <= 1.0)).cast<double>().mean();
  EXPECT_NEAR(share, 0.4 * 0.1 + 0.6 * 0.00135, 0.003);
  const double mean = draws.mean();
  // E = 0.6 * 0.5 + 0.4 * 0; Var = E[a^2] - E^2 with E[a^2] = 0.6 (0.25 + 0.01) + 0.4 / 3.
  EXPECT_NEAR(mean, 0.3, 0.005);
  EXPECT_NEAR((draws.array() - mean).square().mean(), 0.6 * 0.26 + 0.4 / 3.0 - 0.09, 0.005);
  // The uniform part never leaves the box; with w = 0 the draws are mean + std eps, as GaussianHead's.
  Rng a(9), b(9);
  Mat mix;
  Mix::sample(Mat::Constant(1, 4, 0.5), Mat::Constant(1, 1, std::log(0.1)), 0.0, Vec::Constant(1, -1.0),
              Vec::Constant(1, 1.0), a, mix);
  for (int k = 0; k < 4; ++k)
  {
    (void)uniform01(b);
    EXPECT_DOUBLE_EQ(mix(0, k), 0.5 + 0.1 * normal(b));
  }
  // The stddev summary agrees with the sampled spread at the box's centre.
  Mix::sample(Mat::Constant(1, n, 0.0), Mat::Constant(1, 1, std::log(0.1)), 0.4, Vec::Constant(1, -1.0),
              Vec::Constant(1, 1.0), rng, draws);
  EXPECT_NEAR(std::sqrt(draws.array().square().mean()), Mix::stddev(std::log(0.1), 0.4, -1.0, 1.0), 0.005);
}

TEST(NormalUniformMixture, RefusesBadArguments)
{
  const Mat mean = Mat::Zero(2, 3);
  const Mat log_std = Mat::Zero(2, 1);
  const Vec low = Vec::Constant(2, -1.0);
  const Vec high = Vec::Constant(2, 1.0);
  Eigen::RowVectorXd lp;
  EXPECT_THROW(Mix::logProb(mean, log_std, 1.0, low, high, mean, lp), InvalidArgument);
  EXPECT_THROW(Mix::logProb(mean, log_std, -0.1, low, high, mean, lp), InvalidArgument);
  EXPECT_THROW(Mix::logProb(mean, log_std, std::nan(""), low, high, mean, lp), InvalidArgument);
  Vec open = high;
  open[1] = std::numeric_limits<double>::infinity();
  try
  {
    Mix::logProb(mean, log_std, 0.5, low, open, mean, lp);
    FAIL() << "an unbounded box was taken";
  }
  catch (const InvalidArgument& e)
  {
    EXPECT_NE(std::string(e.what()).find("dimension 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Mix::logProb(mean, log_std, 0.5, high, low, mean, lp), InvalidArgument);
  EXPECT_THROW(Mix::logProb(mean, Mat::Zero(2, 2), 0.5, low, high, mean, lp), ShapeError);
  EXPECT_THROW(Mix::logProb(mean, log_std, 0.5, Vec::Zero(3), high, mean, lp), ShapeError);
  EXPECT_THROW(Mix::logProb(mean, log_std, 0.5, low, high, Mat::Zero(2, 2), lp), ShapeError);
  Mat g;
  EXPECT_THROW(Mix::logProbBackward(mean, log_std, 0.5, low, high, mean, Eigen::RowVectorXd::Zero(2), {&g}),
               ShapeError);
}
