// The hot path does not allocate: after a warm-up with each batch size, forward, backward, Adam, clipping and
// soft updates make no heap allocation. Counted by interposing malloc/calloc/realloc in this executable
// (glibc only; operator new and Eigen's aligned allocator both end in malloc).
#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/nn/parameters.h"

// Not under a sanitizer: it owns malloc, and the counter would replace it (SNAKE_RL_SANITIZED: run_sanitizers.sh).
#if defined(__GLIBC__) && !defined(SNAKE_RL_SANITIZED)
#include "../malloc_counter.h"

using namespace snake_rl;
using namespace snake_rl::nn;

namespace
{
// One training update and one acting step of an agent, on preallocated inputs.
struct Workload
{
  Mlp<float> net;
  Mlp<float> target;
  Adam<float> adam;
  Eigen::MatrixXf xb, sideb, x1, side1, gradb, grad1;

  // `batch` is the learning batch (32 for the agents, 1024 for a PPO-sized epoch); acting uses batch 1.
  Workload(const MlpConfig& config, Rng& rng, Index batch)
    : net(config, InitConfig(), rng),
      target(net),
      adam(net.numParams()),
      xb(Eigen::MatrixXf::Random(net.inputDim(), batch)),
      sideb(Eigen::MatrixXf::Random(config.side_input_dim, batch)),
      x1(Eigen::MatrixXf::Random(net.inputDim(), 1)),
      side1(Eigen::MatrixXf::Random(config.side_input_dim, 1)),
      gradb(Eigen::MatrixXf::Random(net.outputDim(), batch)),
      grad1(Eigen::MatrixXf::Random(net.outputDim(), 1))
  {
  }

  void run()
  {
    const bool side = net.sideInputDim() > 0;
    side ? net.forward(x1, side1) : net.forward(x1);  // acting
    net.backward(grad1, Grads::Input);                // DDPG's dQ/da
    net.zeroGrad();
    side ? net.forward(xb, sideb) : net.forward(xb);
    net.backward(gradb, Grads::Params);
    net.backward(gradb, Grads::All);
    if (side)
      net.sideInputGrad();
    clipGradNorm(net.grads(), 0.5f);
    adam.step(net);
    target.softUpdateFrom(net, 0.001f);
  }
};
}  // namespace

TEST(NoAllocation, ForwardBackwardAndUpdatesAfterWarmUp)
{
  Rng rng(1);
  MlpConfig critic{{8, 200, 200, 1}, Activation::Relu};
  critic.side_input_dim = 2;
  const std::vector<std::pair<MlpConfig, Index>> configs = {
      {critic, 32},
      {MlpConfig{{8, 200, 200, 2}, Activation::Relu, Activation::Tanh}, 32},
      {MlpConfig{{4, 20, 20, 2}, Activation::Relu, Activation::Identity, Head::Dueling}, 32},
      {MlpConfig{{8, 100, 100, 2}, Activation::Tanh, Activation::Identity, Head::Gaussian}, 32},
      {MlpConfig{{8, 100, 100, 2}, Activation::Tanh, Activation::Identity, Head::Gaussian}, 1024},
      {MlpConfig{{8, 100, 100, 1}, Activation::Tanh}, 1024},
  };
  for (const auto& [config, batch] : configs)
  {
    SCOPED_TRACE(config.describe() + " batch " + std::to_string(batch));
    Workload w(config, rng, batch);
    w.run();  // warm-up: workspaces grow to the learning batch and to 1
    g_allocations = 0;
    g_counting = true;
    for (int i = 0; i < 3; ++i)
      w.run();
    g_counting = false;
    EXPECT_EQ(g_allocations, 0);
  }
}

TEST(NoAllocation, TheCounterSeesAllocations)
{
  // The interposed malloc is really the one in use: a growing matrix is counted.
  g_allocations = 0;
  g_counting = true;
  Eigen::MatrixXf m(64, 64);
  m.setZero();
  g_counting = false;
  EXPECT_GT(g_allocations, 0);
  EXPECT_EQ(m.sum(), 0.0f);
}
#endif
