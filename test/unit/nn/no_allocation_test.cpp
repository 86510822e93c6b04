// The hot path does not allocate: after a warm-up with each batch size, forward, backward, Adam, clipping and
// soft updates make no heap allocation. Counted by interposing malloc/calloc/realloc in this executable
// (glibc only; operator new and Eigen's aligned allocator both end in malloc).
#include <gtest/gtest.h>

#include <cstddef>

#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/nn/parameters.h"

#if defined(__GLIBC__)
extern "C" void* __libc_malloc(size_t size);
extern "C" void* __libc_calloc(size_t count, size_t size);
extern "C" void* __libc_realloc(void* ptr, size_t size);

namespace
{
bool g_counting = false;
long g_allocations = 0;
}  // namespace

extern "C" void* malloc(size_t size)
{
  if (g_counting)
    ++g_allocations;
  return __libc_malloc(size);
}

extern "C" void* calloc(size_t count, size_t size)
{
  if (g_counting)
    ++g_allocations;
  return __libc_calloc(count, size);
}

extern "C" void* realloc(void* ptr, size_t size)
{
  if (g_counting)
    ++g_allocations;
  return __libc_realloc(ptr, size);
}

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
  Eigen::MatrixXf x32, side32, x1, side1, grad32, grad1;

  explicit Workload(const MlpConfig& config, Rng& rng)
    : net(config, InitConfig(), rng),
      target(net),
      adam(net.numParams()),
      x32(Eigen::MatrixXf::Random(net.inputDim(), 32)),
      side32(Eigen::MatrixXf::Random(config.side_input_dim, 32)),
      x1(Eigen::MatrixXf::Random(net.inputDim(), 1)),
      side1(Eigen::MatrixXf::Random(config.side_input_dim, 1)),
      grad32(Eigen::MatrixXf::Random(net.outputDim(), 32)),
      grad1(Eigen::MatrixXf::Random(net.outputDim(), 1))
  {
  }

  void run()
  {
    const bool side = net.sideInputDim() > 0;
    side ? net.forward(x1, side1) : net.forward(x1);  // acting
    net.backward(grad1, Grads::Input);                // DDPG's dQ/da
    net.zeroGrad();
    side ? net.forward(x32, side32) : net.forward(x32);
    net.backward(grad32, Grads::Params);
    net.backward(grad32, Grads::All);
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
  const std::vector<MlpConfig> configs = {
      critic,
      MlpConfig{{8, 200, 200, 2}, Activation::Relu, Activation::Tanh},
      MlpConfig{{4, 20, 20, 2}, Activation::Relu, Activation::Identity, Head::Dueling},
      MlpConfig{{8, 100, 100, 2}, Activation::Tanh, Activation::Identity, Head::Gaussian},
  };
  for (const MlpConfig& config : configs)
  {
    SCOPED_TRACE(config.describe());
    Workload w(config, rng);
    w.run();  // warm-up: workspaces grow to batch 32 and 1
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
