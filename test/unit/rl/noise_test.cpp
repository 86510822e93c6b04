// Exploration noise: OU mean reversion and stationary variance against the discrete AR(1) theory, Gaussian
// moments, parameter-noise adaptation, perturbation and distance, save/load.
#include <gtest/gtest.h>

#include <cmath>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/adaptive_param_noise.h"
#include "snake_rl/rl/noise.h"
#include "test_util.h"

using namespace snake_rl;
using namespace snake_rl::rl;
using snake_rl::rl::test::bytesOf;

TEST(OrnsteinUhlenbeckNoise, RevertsToTheMeanAtTheTheoreticalRate)
{
  // Each dimension is an independent run of the process, so 2000 dims are 2000 runs from x0 = 5.
  // E[x_n] = mu + (x0 - mu) a^n with a = 1 - theta dt; Var[x_n] = sigma^2 dt (1 - a^2n) / (1 - a^2).
  OrnsteinUhlenbeckConfig config;  // theta 0.15, mu 0, sigma 0.2, dt 0.01
  config.x0 = 5.0;
  constexpr int kRuns = 2000;
  OrnsteinUhlenbeckNoise ou(kRuns, 17, config);
  EXPECT_TRUE((ou.value().array() == 5.0).all());
  const double a = 1.0 - config.theta * config.dt;
  int n = 0;
  for (int checkpoint : {100, 500, 1000, 3000})
  {
    for (; n < checkpoint; ++n)
      ou.sample();
    const double expected = 5.0 * std::pow(a, n);
    const double var = config.sigma * config.sigma * config.dt * (1.0 - std::pow(a, 2 * n)) / (1.0 - a * a);
    const double se = std::sqrt(var / kRuns);
    EXPECT_NEAR(ou.value().mean(), expected, 5.0 * se) << "after " << n << " steps";
    // A drift that ignored dt (a = 1 - theta) would be at ~0 after 100 steps: far outside 5 standard errors.
  }
  ou.reset();
  EXPECT_TRUE((ou.value().array() == 5.0).all());
}

TEST(OrnsteinUhlenbeckNoise, StationaryVarianceMatchesTheDiscreteAr1)
{
  // a = 1 - theta dt = 0.9985; stationary variance sigma^2 dt / (1 - a^2) = 0.0004 / 0.00299775 = 0.13343
  // (continuous limit sigma^2 / (2 theta) = 0.1333). Burn in 4000 steps (a^8000 ~ 6e-6), then average x^2 over
  // 500 dims x 20000 steps; with a correlation time of ~670 steps that is ~7500 effective samples, a relative
  // standard error of ~1.6%.
  OrnsteinUhlenbeckConfig config;
  constexpr int kDims = 500;
  OrnsteinUhlenbeckNoise ou(kDims, 4, config);
  for (int n = 0; n < 4000; ++n)
    ou.sample();
  double sum_sq = 0.0, sum = 0.0;
  constexpr int kSteps = 20000;
  for (int n = 0; n < kSteps; ++n)
  {
    const Eigen::VectorXd& x = ou.sample();
    sum_sq += x.squaredNorm();
    sum += x.sum();
  }
  const double count = static_cast<double>(kDims) * kSteps;
  const double a = 1.0 - config.theta * config.dt;
  const double expected = config.sigma * config.sigma * config.dt / (1.0 - a * a);
  EXPECT_NEAR(sum_sq / count, expected, 0.06 * expected);
  EXPECT_NEAR(sum / count, 0.0, 0.03);
}

TEST(OrnsteinUhlenbeckNoise, ResetReturnsToX0AndSameSeedRepeats)
{
  OrnsteinUhlenbeckConfig config;
  config.x0 = -0.3;
  OrnsteinUhlenbeckNoise a(3, 8, config), b(3, 8, config), c(3, 9, config);
  for (int n = 0; n < 10; ++n)
  {
    const Eigen::VectorXd xa = a.sample();
    EXPECT_EQ(xa, b.sample());
    EXPECT_NE(xa, c.sample());
  }
  EXPECT_NE(a.value(), Eigen::VectorXd::Constant(3, -0.3));
  a.reset();
  EXPECT_EQ(a.value(), Eigen::VectorXd::Constant(3, -0.3));
  OrnsteinUhlenbeckNoise zero(2, 0);
  zero.sample();
  zero.reset();
  EXPECT_TRUE(zero.value().isZero(0.0));  // default x0: zeros, as baselines
}

TEST(GaussianNoise, HasZeroMeanAndTheGivenStd)
{
  GaussianNoise g(4, 3, 0.3);
  constexpr int kN = 50000;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(4), sum_sq = Eigen::VectorXd::Zero(4);
  Eigen::VectorXd prev = g.sample();
  double lag_sum = 0.0;
  for (int n = 0; n < kN; ++n)
  {
    const Eigen::VectorXd x = g.sample();
    sum += x;
    sum_sq += x.cwiseProduct(x);
    lag_sum += x.dot(prev);
    prev = x;
  }
  for (int i = 0; i < 4; ++i)
  {
    EXPECT_NEAR(sum(i) / kN, 0.0, 5.0 * 0.3 / std::sqrt(kN));
    EXPECT_NEAR(std::sqrt(sum_sq(i) / kN), 0.3, 0.3 * 0.02);
  }
  // Uncorrelated in time (unlike OU): lag-1 covariance ~ 0.
  EXPECT_NEAR(lag_sum / (4.0 * kN), 0.0, 5.0 * 0.09 / std::sqrt(4.0 * kN));
}

TEST(ActionNoise, SaveLoadContinuesTheStreamAndRejectsMismatches)
{
  OrnsteinUhlenbeckNoise a(3, 1);
  for (int n = 0; n < 7; ++n)
    a.sample();
  const std::string bytes = bytesOf(a);
  OrnsteinUhlenbeckNoise b(3, 2);
  BinaryReader r(bytes, "ou");
  b.load(r);
  EXPECT_TRUE(r.atEnd());
  EXPECT_EQ(b.value(), a.value());
  for (int n = 0; n < 5; ++n)
    EXPECT_EQ(a.sample(), b.sample());

  OrnsteinUhlenbeckNoise wrong_dim(2, 0);
  wrong_dim.sample();
  test::expectLoadRejected(wrong_dim, bytes, "dim");
  GaussianNoise gauss(3, 0);
  test::expectLoadRejected(gauss, bytes, "kind");
  test::expectTruncationsRejected(b, bytes);

  GaussianNoise g1(2, 5, 0.2), g2(2, 6, 0.2);
  g1.sample();
  const std::string g_bytes = bytesOf(g1);
  BinaryReader rg(g_bytes, "gauss");
  g2.load(rg);
  EXPECT_EQ(g1.sample(), g2.sample());
}

TEST(AdaptiveParamNoise, AdaptLowersStddevAboveTheTargetAndRaisesItBelow)
{
  AdaptiveParamNoise noise(0);  // initial 0.1, target 0.2, coefficient 1.01
  EXPECT_EQ(noise.current(), 0.1);
  EXPECT_DOUBLE_EQ(noise.adapt(0.3), 0.1 / 1.01);  // perturbed actions too far apart: less noise
  EXPECT_DOUBLE_EQ(noise.current(), 0.1 / 1.01);
  noise.adapt(0.3);
  EXPECT_DOUBLE_EQ(noise.current(), 0.1 / 1.01 / 1.01);
  noise.adapt(0.1);  // too close: more noise
  EXPECT_DOUBLE_EQ(noise.current(), 0.1 / 1.01 / 1.01 * 1.01);
  const double before = noise.current();
  noise.adapt(0.2);  // at the target exactly: baselines raises (only "distance > desired" lowers)
  EXPECT_DOUBLE_EQ(noise.current(), before * 1.01);
  EXPECT_THROW(noise.adapt(-1.0), InvalidArgument);
  EXPECT_THROW(noise.adapt(std::nan("")), InvalidArgument);
  noise.reset();
  EXPECT_EQ(noise.current(), 0.1);
}

TEST(AdaptiveParamNoise, ActionSpaceDistanceIsTheRmsDifference)
{
  Eigen::MatrixXf a(2, 2), b(2, 2);
  a << 0.0f, 1.0f, 2.0f, 3.0f;
  b << 1.0f, 1.0f, 2.0f, 1.0f;
  // differences (-1, 0, 0, 2), squares (1, 0, 0, 4), mean 1.25, sqrt 1.1180340
  EXPECT_NEAR(actionSpaceDistance(a, b), std::sqrt(1.25), 1e-12);
  EXPECT_EQ(actionSpaceDistance(a, a), 0.0);
  EXPECT_THROW(actionSpaceDistance(a, Eigen::MatrixXf::Zero(2, 3)), ShapeError);
}

TEST(AdaptiveParamNoise, PerturbAddsNoiseOfTheCurrentStddev)
{
  AdaptiveParamNoiseConfig config;
  config.initial_stddev = 0.05;
  AdaptiveParamNoise noise(3, config);
  constexpr int kN = 200000;
  Eigen::VectorXf params = Eigen::VectorXf::LinSpaced(kN, -1.0f, 1.0f);
  Eigen::VectorXf out(kN);
  noise.perturb(params, out);
  const Eigen::VectorXd d = (out - params).cast<double>();
  EXPECT_NEAR(d.mean(), 0.0, 5.0 * 0.05 / std::sqrt(kN));
  EXPECT_NEAR(std::sqrt(d.squaredNorm() / kN), 0.05, 0.05 * 0.01);

  // In place, and the free function with the same engine state gives the same numbers.
  Rng rng(42);
  Eigen::VectorXf x = params;
  perturbParameters(x.data(), x.data(), kN, 0.05, rng);
  Rng rng2(42);
  Eigen::VectorXf y(kN);
  perturbParameters(params.data(), y.data(), kN, 0.05, rng2);
  EXPECT_EQ(x, y);
  EXPECT_THROW(perturbParameters(params.data(), y.data(), kN, -0.1, rng), InvalidArgument);
  Eigen::VectorXf short_out(3);
  EXPECT_THROW(noise.perturb(params, short_out), ShapeError);
}

TEST(AdaptiveParamNoise, SaveLoadKeepsStddevAndRng)
{
  AdaptiveParamNoise a(5);
  a.adapt(1.0);
  a.adapt(1.0);
  std::vector<float> p(10, 0.0f), pa(10), pb(10);
  a.perturb(p.data(), pa.data(), 10);
  const std::string bytes = bytesOf(a);
  AdaptiveParamNoise b(6);
  BinaryReader r(bytes, "param_noise");
  b.load(r);
  EXPECT_EQ(b.current(), a.current());
  a.perturb(p.data(), pa.data(), 10);
  b.perturb(p.data(), pb.data(), 10);
  EXPECT_EQ(pa, pb);
  test::expectTruncationsRejected(b, bytes);
  std::string corrupt = bytes;
  corrupt[12] ^= 0x01;
  test::expectLoadRejected(b, corrupt, "expected section");
}
