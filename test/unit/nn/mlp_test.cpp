// Mlp behaviour: it learns a regression, matches a hand-written forward pass, copies and moves safely,
// handles changing batch sizes, rejects wrong shapes naming layer and sizes, and the float kernels agree
// with a double reference on awkward shapes.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "nn_test_util.h"
#include "snake_rl/common/error.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/dueling_head.h"
#include "snake_rl/nn/gaussian_head.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/mlp.h"

using namespace snake_rl;
using namespace snake_rl::nn;
using nn::test::randomMatrix;

namespace
{
// Runs `f` and returns the ShapeError message ("" if nothing or something else was thrown).
template <typename F>
std::string shapeErrorOf(F&& f)
{
  try
  {
    f();
  }
  catch (const ShapeError& e)
  {
    return e.what();
  }
  catch (...)
  {
    return "";
  }
  return "";
}
}  // namespace

TEST(Mlp, FitsSinWithAdamBelowTheStatedError)
{
  // y = sin(x) on [-pi, pi], 1-32-32-1 tanh, float, full batch of 128 points, 2000 Adam steps with the learning
  // rate annealed linearly from 0.01 to 0 (without annealing the end point depends on where Adam's last
  // oscillation stops). Both kernel paths reach ~1e-6; the bound is 1e-4.
  Rng rng(2024);
  MlpConfig config{{1, 32, 32, 1}, Activation::Tanh};
  Mlp<float> net(config, InitConfig(), rng);
  Adam<float> adam(net.numParams(), AdamConfig{0.01});
  const int n = 128;
  const int steps = 2000;
  Eigen::MatrixXf x(1, n);
  Eigen::MatrixXf y(1, n);
  for (int i = 0; i < n; ++i)
  {
    x(0, i) = static_cast<float>(-M_PI + 2.0 * M_PI * i / (n - 1));
    y(0, i) = std::sin(x(0, i));
  }
  Eigen::MatrixXf grad;
  float loss = 0.0f;
  for (int step = 0; step < steps; ++step)
  {
    adam.setLearningRate(0.01 * (1.0 - static_cast<double>(step) / steps));
    net.zeroGrad();
    loss = mseLoss<float>(net.forward(x), y, grad);
    net.backward(grad, Grads::Params);
    adam.step(net);
  }
  // Evaluate between the training points.
  Eigen::MatrixXf xt(1, 100);
  Eigen::MatrixXf yt(1, 100);
  for (int i = 0; i < 100; ++i)
  {
    xt(0, i) = static_cast<float>(-M_PI + 2.0 * M_PI * (i + 0.5) / 100);
    yt(0, i) = std::sin(xt(0, i));
  }
  const float test_mse = (net.forward(xt) - yt).squaredNorm() / 100.0f;
  EXPECT_LT(loss, 1e-4f);
  EXPECT_LT(test_mse, 1e-4f);
}

TEST(Mlp, ForwardMatchesAHandWrittenComputation)
{
  Rng rng(1);
  MlpConfig config{{3, 5, 4, 2}, Activation::Relu, Activation::Tanh};
  Mlp<double> net(config, InitConfig(), rng);
  const Eigen::MatrixXd x = randomMatrix(3, 6, rng);
  auto layer = [&](int k, const Eigen::MatrixXd& in) -> Eigen::MatrixXd
  { return (net.layer(k).weight() * in).colwise() + Eigen::VectorXd(net.layer(k).bias()); };
  const Eigen::MatrixXd h1 = layer(0, x).cwiseMax(0.0);
  const Eigen::MatrixXd h2 = layer(1, h1).cwiseMax(0.0);
  const Eigen::MatrixXd y = layer(2, h2).array().tanh();
  EXPECT_TRUE(net.forward(x).isApprox(y, 1e-14));
  // The flat layout: layer 0's W (5 x 3, column-major), then its b, then layer 1's ...
  EXPECT_EQ(net.numParams(), 5 * 3 + 5 + 4 * 5 + 4 + 2 * 4 + 2);
  EXPECT_EQ(net.layer(0).weight().data(), net.params().data());
  EXPECT_EQ(net.layer(0).bias().data(), net.params().data() + 15);
  EXPECT_EQ(net.layer(1).weight().data(), net.params().data() + 20);
  EXPECT_EQ(net.layer(2).biasGrad().data(), net.grads().data() + net.numParams() - 2);
}

TEST(Mlp, CopiesAreIndependentAndMovesKeepTheLayersBound)
{
  Rng rng(2);
  MlpConfig config{{4, 8, 3}};
  Mlp<float> online(config, InitConfig(), rng);
  const Eigen::MatrixXf x = randomMatrix<float>(4, 5, rng);
  const Eigen::MatrixXf y = online.forward(x);

  Mlp<float> target = online;  // the copy must view its own storage
  EXPECT_NE(target.layer(0).weight().data(), online.layer(0).weight().data());
  EXPECT_EQ(target.layer(0).weight().data(), target.params().data());
  online.params().setZero();
  EXPECT_TRUE(target.forward(x).isApprox(y));

  Mlp<float> moved = std::move(target);
  EXPECT_EQ(moved.layer(1).weight().data(), moved.params().data() + moved.layer(0).numParams());
  EXPECT_TRUE(moved.forward(x).isApprox(y));
  Mlp<float> twice = std::move(target);  // NOLINT(bugprone-use-after-move): moves are noexcept, even from a husk
  target = moved;                        // and a moved-from network can be assigned again
  EXPECT_TRUE(target.forward(x).isApprox(y));

  Mlp<float> assigned(MlpConfig{{2, 2}});
  assigned = moved;
  EXPECT_EQ(assigned.config(), config);
  EXPECT_EQ(assigned.layer(0).weight().data(), assigned.params().data());
  EXPECT_TRUE(assigned.forward(x).isApprox(y));

  online.copyFrom(assigned);
  EXPECT_TRUE((online.params().array() == assigned.params().array()).all());
  EXPECT_THROW(online.copyFrom(Mlp<float>(MlpConfig{{4, 9, 3}})), ShapeError);
}

TEST(Mlp, AlternatingBatchSizesGiveTheSameColumns)
{
  Rng rng(3);
  MlpConfig config{{6, 20, 20, 2}, Activation::Relu};
  Mlp<float> net(config, InitConfig(), rng);
  const Eigen::MatrixXf x = randomMatrix<float>(6, 32, rng);
  const Eigen::MatrixXf batch = net.forward(x);
  for (int j : {0, 17, 31})
  {
    const Eigen::MatrixXf one = net.forward(x.col(j));
    EXPECT_TRUE(one.isApprox(batch.col(j), 1e-5f)) << "column " << j;
  }
  EXPECT_TRUE(net.forward(x).isApprox(batch));
  EXPECT_EQ(net.forward(x.leftCols(0)).cols(), 0);
}

TEST(Mlp, ShapeMismatchesThrowShapeErrorNamingLayerAndSizes)
{
  Rng rng(4);
  MlpConfig config{{4, 8, 2}};
  Mlp<float> net(config, InitConfig(), rng);
  const std::string input_error = shapeErrorOf([&] { net.forward(Eigen::MatrixXf::Zero(5, 3)); });
  EXPECT_NE(input_error.find("layer 0"), std::string::npos) << input_error;
  EXPECT_NE(input_error.find("5x3"), std::string::npos) << input_error;
  EXPECT_NE(input_error.find("4 rows"), std::string::npos) << input_error;
  EXPECT_THROW(net.forward(Eigen::MatrixXf::Zero(3, 3)), ShapeError);

  net.forward(Eigen::MatrixXf::Zero(4, 3));
  const std::string grad_error = shapeErrorOf([&] { net.backward(Eigen::MatrixXf::Zero(2, 4)); });
  EXPECT_NE(grad_error.find("layer 1"), std::string::npos) << grad_error;
  EXPECT_NE(grad_error.find("2x4"), std::string::npos) << grad_error;
  EXPECT_NE(grad_error.find("2x3"), std::string::npos) << grad_error;

  const std::string sizes_error = shapeErrorOf([] { Mlp<float>(MlpConfig{{4, 0, 2}}); });
  EXPECT_NE(sizes_error.find("sizes[1] = 0"), std::string::npos) << sizes_error;
  EXPECT_THROW(Mlp<float>(MlpConfig{{4}}), ShapeError);

  MlpConfig side{{4, 8, 1}};
  side.side_input_dim = 2;
  side.side_input_layer = 1;
  Mlp<float> critic(side, InitConfig(), rng);
  EXPECT_THROW(critic.forward(Eigen::MatrixXf::Zero(4, 3)), ShapeError);
  const std::string side_error =
      shapeErrorOf([&] { critic.forward(Eigen::MatrixXf::Zero(4, 3), Eigen::MatrixXf::Zero(3, 3)); });
  EXPECT_NE(side_error.find("layer 1"), std::string::npos) << side_error;
  EXPECT_THROW(net.forward(Eigen::MatrixXf::Zero(4, 3), Eigen::MatrixXf::Zero(2, 3)), ShapeError);
  side.side_input_layer = 0;
  EXPECT_THROW(Mlp<float>{side}, ShapeError);
  side.side_input_layer = 2;
  EXPECT_THROW(Mlp<float>{side}, ShapeError);

  Mlp<float> fresh(config);
  EXPECT_THROW(fresh.backward(Eigen::MatrixXf::Zero(2, 1)), InvalidArgument);
  MlpConfig dueling{{4, 8, 2}, Activation::Relu, Activation::Tanh, Head::Dueling};
  EXPECT_THROW(Mlp<float>{dueling}, InvalidArgument);

  Dense<float> dense(3, 2);
  Eigen::VectorXf storage = Eigen::VectorXf::Zero(dense.numParams() * 2);
  dense.bind(storage.data(), storage.data() + dense.numParams());
  EXPECT_THROW(dense.forward(Eigen::MatrixXf::Zero(4, 1)), ShapeError);
  dense.forward(Eigen::MatrixXf::Zero(3, 1));
  EXPECT_THROW(dense.backward(Eigen::MatrixXf::Zero(2, 2)), ShapeError);
  Eigen::MatrixXf grad;
  EXPECT_THROW(mseLoss<float>(Eigen::MatrixXf::Zero(1, 3), Eigen::MatrixXf::Zero(1, 4), grad), ShapeError);
  EXPECT_THROW(mseLoss<float>(Eigen::MatrixXf::Zero(1, 3), Eigen::MatrixXf::Zero(1, 3), Eigen::VectorXf::Ones(2), grad),
               ShapeError);
}

TEST(Mlp, FloatKernelsAgreeWithADoubleReferenceOnAwkwardShapes)
{
  struct Case
  {
    std::vector<Index> sizes;
    Index batch;
    Index side;
  };
  // Row counts around the kernels' 16-row vectors and 48-row panels, column counts around their 8- and
  // 12-column blocks, batches from 1 to 100, narrow output layers and side inputs (also into a narrow layer).
  const std::vector<Case> cases = {{{37, 53, 19, 5}, 7, 0},    {{200, 200, 200, 3}, 32, 0}, {{1, 1, 1}, 1, 0},
                                   {{20, 20, 20, 2}, 20, 0},   {{100, 100, 100, 1}, 64, 0}, {{8, 200, 200, 1}, 32, 2},
                                   {{17, 33, 65, 129}, 31, 3}, {{3, 16, 48, 2}, 49, 0},     {{16, 15, 49, 16}, 16, 0},
                                   {{5, 47, 17, 48}, 3, 1},    {{2, 64, 2}, 100, 0},        {{12, 96, 14}, 13, 0},
                                   {{5, 20, 3}, 9, 2},         {{6, 40, 5}, 17, 3}};
  for (const Case& c : cases)
  {
    for (const Activation act : {Activation::Relu, Activation::Tanh})
    {
      SCOPED_TRACE(MlpConfig{c.sizes}.describe() + " batch " + std::to_string(c.batch) + " " + activationName(act));
      Rng rng(5);
      MlpConfig config{c.sizes, act, Activation::Tanh};
      config.side_input_dim = c.side;
      Mlp<double> ref(config, InitConfig(), rng);
      ref.params() += 0.05 * randomMatrix(ref.numParams(), 1, rng);
      Mlp<float> net(config);
      net.params() = ref.params().cast<float>();
      const Eigen::MatrixXd x = randomMatrix(c.sizes.front(), c.batch, rng);
      const Eigen::MatrixXd a = randomMatrix(c.side, c.batch, rng);
      const Eigen::MatrixXd r = randomMatrix(c.sizes.back(), c.batch, rng);
      const Eigen::MatrixXf xf = x.cast<float>();
      const Eigen::MatrixXf af = a.cast<float>();

      const Eigen::MatrixXd y = c.side ? ref.forward(x, a) : ref.forward(x);
      const Eigen::MatrixXf yf = c.side ? net.forward(xf, af) : net.forward(xf);
      // Two backward passes: the parameter gradients must accumulate on every kernel path.
      ref.zeroGrad();
      net.zeroGrad();
      ref.backward(r);
      net.backward(r.cast<float>());
      const Eigen::MatrixXd dx = ref.backward(r);
      const Eigen::MatrixXf dxf = net.backward(r.cast<float>());
      const double scale_y = std::max(1.0, y.cwiseAbs().maxCoeff());
      EXPECT_LT((yf.cast<double>() - y).cwiseAbs().maxCoeff() / scale_y, 1e-5);
      EXPECT_LT((dxf.cast<double>() - dx).cwiseAbs().maxCoeff() / std::max(1.0, dx.cwiseAbs().maxCoeff()), 1e-4);
      EXPECT_LT((net.grads().cast<double>() - ref.grads()).cwiseAbs().maxCoeff() /
                    std::max(1.0, ref.grads().cwiseAbs().maxCoeff()),
                1e-4);
      if (c.side)
      {
        const Eigen::MatrixXd da = ref.sideInputGrad();
        EXPECT_LT(
            (net.sideInputGrad().cast<double>() - da).cwiseAbs().maxCoeff() / std::max(1.0, da.cwiseAbs().maxCoeff()),
            1e-4);
      }
    }
  }
}

TEST(DuelingHead, QIsValuePlusAdvantageMinusItsMean)
{
  Rng rng(6);
  MlpConfig config{{5, 16, 4}, Activation::Relu, Activation::Identity, Head::Dueling};
  Mlp<double> net(config, InitConfig(), rng);
  const Eigen::MatrixXd x = randomMatrix(5, 3, rng);
  const Eigen::MatrixXd q = net.forward(x);
  ASSERT_EQ(q.rows(), 4);
  // Recompute the streams from the head layer: row 0 is V, rows 1..4 are A.
  const Eigen::MatrixXd h =
      ((net.layer(0).weight() * x).colwise() + Eigen::VectorXd(net.layer(0).bias())).cwiseMax(0.0);
  const Eigen::MatrixXd va = (net.layer(1).weight() * h).colwise() + Eigen::VectorXd(net.layer(1).bias());
  for (int j = 0; j < 3; ++j)
  {
    const Eigen::VectorXd a = va.col(j).tail(4);
    const Eigen::VectorXd expected = (a.array() + va(0, j) - a.mean()).matrix();
    EXPECT_TRUE(q.col(j).isApprox(expected, 1e-14));
    EXPECT_NEAR(q.col(j).mean(), va(0, j), 1e-12);  // mean(Q) = V
  }
}

TEST(GaussianHead, LogProbEntropyAndSamplingMatchTheClosedForms)
{
  GaussianHead<double> head(2);
  Eigen::Vector2d log_std(std::log(0.5), std::log(2.0));
  Eigen::Vector2d grad = Eigen::Vector2d::Zero();
  head.bind(log_std.data(), grad.data());
  const double half_log_2pi = 0.5 * std::log(2.0 * M_PI);

  Eigen::MatrixXd mean(2, 2);
  mean << 0.0, 1.0, 0.0, -1.0;
  Eigen::MatrixXd actions(2, 2);
  actions << 0.0, 2.0, 0.0, 1.0;  // column 1 lies (1, 2) from its mean (1, -1)
  Eigen::RowVectorXd logp;
  head.logProb(mean, actions, logp);
  // Column 0 at the mean: -sum(log_std) - d/2 log(2 pi) = -(log 0.5 + log 2) - log(2 pi) = -log(2 pi).
  EXPECT_NEAR(logp(0), -2.0 * half_log_2pi, 1e-14);
  // Column 1: z = (1 / 0.5, 2 / 2) = (2, 1) -> -0.5 (4 + 1) - log(2 pi).
  EXPECT_NEAR(logp(1), -2.5 - 2.0 * half_log_2pi, 1e-14);
  EXPECT_NEAR(head.entropy(), 2.0 * (0.5 + half_log_2pi), 1e-14);

  Rng rng(7);
  Eigen::MatrixXd samples;
  const Eigen::MatrixXd m = Eigen::MatrixXd::Constant(2, 20000, 3.0);
  head.sample(m, rng, samples);
  EXPECT_NEAR(samples.row(0).mean(), 3.0, 0.02);
  EXPECT_NEAR(samples.row(1).mean(), 3.0, 0.05);
  EXPECT_NEAR(std::sqrt((samples.row(0).array() - 3.0).square().mean()), 0.5, 0.01);
  EXPECT_NEAR(std::sqrt((samples.row(1).array() - 3.0).square().mean()), 2.0, 0.04);
  Rng rng2(7);
  Eigen::MatrixXd again;
  head.sample(m.leftCols(10), rng2, again);
  EXPECT_TRUE((again.array() == samples.leftCols(10).array()).all());
  EXPECT_THROW(head.logProb(mean, actions.leftCols(1), logp), ShapeError);

  // A Gaussian Mlp carries the log-std at the end of its flat vector.
  MlpConfig config{{3, 8, 2}, Activation::Tanh, Activation::Identity, Head::Gaussian};
  InitConfig init;
  init.log_std = -0.5;
  Rng rng3(8);
  Mlp<float> policy(config, init, rng3);
  EXPECT_EQ(policy.numParams(), 8 * 3 + 8 + 2 * 8 + 2 + 2);
  EXPECT_EQ(policy.gaussianHead().logStd().data(), policy.params().data() + policy.numParams() - 2);
  EXPECT_EQ(policy.gaussianHead().logStd()(1), -0.5f);
  Mlp<float> copy = policy;
  EXPECT_EQ(copy.gaussianHead().logStd().data(), copy.params().data() + copy.numParams() - 2);
  EXPECT_THROW(Mlp<float>(MlpConfig{{3, 2}}).gaussianHead(), InvalidArgument);
}

TEST(Losses, ValuesOfMseAndHuber)
{
  Eigen::MatrixXd p(1, 3);
  p << 0.5, 3.0, -2.0;
  const Eigen::MatrixXd t = Eigen::MatrixXd::Zero(1, 3);
  Eigen::MatrixXd g;
  EXPECT_DOUBLE_EQ(mseLoss<double>(p, t, g), (0.25 + 9.0 + 4.0) / 3.0);
  EXPECT_DOUBLE_EQ(g(1), 2.0 * 3.0 / 3.0);
  // Huber, delta 1: 0.5 * 0.25, 1 * (3 - 0.5), 1 * (2 - 0.5).
  EXPECT_DOUBLE_EQ(huberLoss<double>(p, t, 1.0, g), (0.125 + 2.5 + 1.5) / 3.0);
  EXPECT_DOUBLE_EQ(g(0), 0.5 / 3.0);
  EXPECT_DOUBLE_EQ(g(1), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(g(2), -1.0 / 3.0);
  const Eigen::Vector3d w(2.0, 0.0, 1.0);
  EXPECT_DOUBLE_EQ(huberLoss<double>(p, t, 1.0, w, g), (2.0 * 0.125 + 1.5) / 3.0);
  EXPECT_DOUBLE_EQ(g(1), 0.0);
  EXPECT_DOUBLE_EQ(mseLoss<double>(p, t, w, g), (2.0 * 0.25 + 4.0) / 3.0);
  EXPECT_THROW(huberLoss<double>(p, t, 0.0, g), InvalidArgument);
}
