// The run-time SIMD paths (include/snake_rl/nn/simd.h): every path this CPU supports is forced in turn and
// checked against the generic (Eigen) path on the same float inputs: the dense kernels on their own (random
// and awkward shapes, batch 1, sizes off the 8- and 16-lane vectors, padded leading dimensions, the DDPG
// critic's side input below a layer's output, sentinels around every output), whole networks (forward, all
// gradients, the side input's gradient) and Adam steps. The gradient checks and the other nn tests run on
// whichever path is active: scripts/check_portable.sh runs this binary once per path (SNAKE_RL_SIMD).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "../../../src/nn/kernels.h"
#include "nn_test_util.h"
#include "snake_rl/common/random.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/nn/simd.h"

using namespace snake_rl;
using namespace snake_rl::nn;

namespace
{
constexpr double kTolerance = 1e-5;  // relative to the largest magnitude of the generic result
constexpr float kSentinel = 12345.0f;
const std::vector<Activation> kActivations = {Activation::Identity, Activation::Relu, Activation::Tanh};

// Restores the path that was active when the test started.
class PathGuard
{
public:
  PathGuard() : saved_(simdPath()) {}
  ~PathGuard() { setSimdPath(saved_); }
  PathGuard(const PathGuard&) = delete;
  PathGuard& operator=(const PathGuard&) = delete;

private:
  std::string saved_;
};

// Every supported path but generic: the ones compared against it.
std::vector<std::string> simdPaths()
{
  std::vector<std::string> paths = supportedSimdPaths();
  paths.erase(std::remove(paths.begin(), paths.end(), "generic"), paths.end());
  return paths;
}

void force(const std::string& path)
{
  ASSERT_TRUE(setSimdPath(path)) << path;
  ASSERT_EQ(std::string(simdPath()), path);
}

// A column-major (rows x cols) buffer with leading dimension ld >= rows; the padding rows hold `pad`.
struct Buffer
{
  Index rows = 0;
  Index cols = 0;
  Index ld = 0;
  std::vector<float> data;

  Buffer(Index r, Index c, Index l, float pad) : rows(r), cols(c), ld(l), data(static_cast<size_t>(l * c), pad) {}
  float& at(Index i, Index j) { return data[static_cast<size_t>(i + j * ld)]; }
  float at(Index i, Index j) const { return data[static_cast<size_t>(i + j * ld)]; }
  detail::View<float> view() { return {data.data(), rows, cols, ld}; }
  detail::ConstView<float> cview() const { return {data.data(), rows, cols, ld}; }
};

Buffer randomBuffer(Index rows, Index cols, Index ld, Rng& rng, float pad, double scale = 1.0)
{
  Buffer b(rows, cols, ld, pad);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i)
      b.at(i, j) = static_cast<float>(scale * normal(rng));
  return b;
}

// max |a - ref| over the live elements <= kTolerance * max(1, max |ref|), and the padding of `a` untouched.
::testing::AssertionResult agree(const Buffer& a, const Buffer& ref, const std::string& what)
{
  double scale = 1.0;
  for (Index j = 0; j < ref.cols; ++j)
    for (Index i = 0; i < ref.rows; ++i)
      scale = std::max(scale, std::abs(static_cast<double>(ref.at(i, j))));
  double worst = 0.0;
  Index wi = 0;
  Index wj = 0;
  for (Index j = 0; j < a.cols; ++j)
  {
    for (Index i = 0; i < a.rows; ++i)
    {
      const double d = std::abs(static_cast<double>(a.at(i, j)) - ref.at(i, j));
      if (!(d <= worst))  // also catches NaN
      {
        worst = std::isnan(d) ? std::numeric_limits<double>::infinity() : d;
        wi = i;
        wj = j;
      }
    }
    for (Index i = a.rows; i < a.ld; ++i)
      if (a.at(i, j) != kSentinel)
        return ::testing::AssertionFailure() << what << ": wrote padding element (" << i << ", " << j << ")";
  }
  if (worst <= kTolerance * scale)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << ": max |diff| " << worst << " at (" << wi << ", " << wj
                                       << "): " << a.at(wi, wj) << " vs generic " << ref.at(wi, wj) << ", scale "
                                       << scale;
}

::testing::AssertionResult agree(const float* a, const float* ref, Index n, const std::string& what)
{
  Buffer ba(n, 1, n, kSentinel);
  Buffer br(n, 1, n, kSentinel);
  std::copy(a, a + n, ba.data.begin());
  std::copy(ref, ref + n, br.data.begin());
  return agree(ba, br, what);
}

struct Shape
{
  Index out;
  Index in;
  Index batch;
};

// Around the kernels' 8- and 16-lane vectors, 16- and 48-row panels and 4-, 6-, 8- and 12-column blocks;
// batch 1; one output (the critic's Q); the critic's 200 x (200 + 2) layer; a batch beyond the generic
// path's 64-column chunks; then random shapes.
std::vector<Shape> kernelShapes(Rng& rng)
{
  std::vector<Shape> shapes = {{1, 1, 1},     {1, 200, 32},   {2, 200, 32}, {200, 202, 32}, {200, 8, 32},
                               {200, 200, 1}, {200, 202, 33}, {7, 5, 3},    {8, 8, 8},      {9, 17, 15},
                               {15, 16, 17},  {16, 15, 49},   {17, 33, 31}, {31, 47, 2},    {33, 65, 13},
                               {47, 3, 100},  {48, 48, 48},   {49, 50, 65}, {100, 100, 64}, {129, 17, 7},
                               {5, 300, 130}, {24, 23, 6},    {40, 41, 20}, {20, 4, 20},    {2, 20, 20}};
  for (int i = 0; i < 25; ++i)
    shapes.push_back({1 + static_cast<Index>(uniformIndex(rng, 130)), 1 + static_cast<Index>(uniformIndex(rng, 130)),
                      1 + static_cast<Index>(uniformIndex(rng, 70))});
  return shapes;
}

// One shape's inputs and the outputs of the three kernels on the path in use.
struct KernelRun
{
  Buffer y;       // forward output (out x batch)
  Buffer dw;      // weight gradient, accumulated onto a random start
  Buffer db;      // bias gradient, likewise
  Buffer dx;      // input gradient times act'(yprev) in its top rows
  Buffer dx_pad;  // the same with a leading dimension and y rows both padded
};

KernelRun runKernels(const Shape& s, Activation act, uint64_t seed)
{
  Rng rng(seed);
  const Index pad = static_cast<Index>(uniformIndex(rng, 4));
  const Buffer w = randomBuffer(s.out, s.in, s.out + pad, rng, std::nanf(""), 1.0 / std::sqrt(double(s.in)));
  const Buffer b = randomBuffer(s.out, 1, s.out, rng, std::nanf(""));
  const Buffer x = randomBuffer(s.in, s.batch, s.in + pad + 1, rng, std::nanf(""));
  const Buffer delta = randomBuffer(s.out, s.batch, s.out + 2 * pad, rng, std::nanf(""));
  // The previous layer's output: the top in - side rows of dx get its derivative (the side input's rows below
  // keep the plain gradient), stored like Mlp stores it, in its own buffer with a padded leading dimension.
  const Index side = std::min<Index>(s.in - 1, static_cast<Index>(uniformIndex(rng, 4)));
  Buffer yprev = randomBuffer(s.in - side, s.batch, s.in + 1, rng, std::nanf(""));
  for (float& v : yprev.data)
    if (!std::isnan(v))
      v = act == Activation::Tanh ? std::tanh(v) : std::max(v, 0.0f);

  KernelRun r{Buffer(s.out, s.batch, s.out + pad, kSentinel), randomBuffer(s.out, s.in, s.out + pad, rng, kSentinel),
              randomBuffer(s.out, 1, s.out, rng, kSentinel), Buffer(s.in, s.batch, s.in, kSentinel),
              Buffer(s.in, s.batch, s.in + 3, kSentinel)};
  detail::denseForward<float>(w.cview(), b.data.data(), x.cview(), r.y.view(), act);
  detail::denseParamGrads<float>(delta.cview(), x.cview(), r.dw.view(), r.db.data.data());
  detail::denseInputGrad<float>(w.cview(), delta.cview(), r.dx.view());  // layer 0: no derivative
  detail::denseInputGrad<float>(w.cview(), delta.cview(), r.dx_pad.view(), act, yprev.cview());
  return r;
}
}  // namespace

TEST(SimdPaths, ForcingAPathSelectsItAndSimdPathReportsIt)
{
  const PathGuard guard;
  const std::vector<std::string> paths = supportedSimdPaths();
  ASSERT_FALSE(paths.empty());
  EXPECT_EQ(paths.front(), "generic");
  for (const std::string& p : paths)
  {
    EXPECT_TRUE(simdPathSupported(p)) << p;
    force(p);
  }
  // Unknown names change nothing; "auto" is the best path.
  force("generic");
  EXPECT_FALSE(setSimdPath("sse9"));
  EXPECT_FALSE(simdPathSupported("sse9"));
  EXPECT_EQ(std::string(simdPath()), "generic");
  EXPECT_TRUE(setSimdPath("auto"));
  EXPECT_EQ(std::string(simdPath()), paths.back());
  for (const std::string p : {"generic", "avx2", "avx512"})
    if (std::find(paths.begin(), paths.end(), p) == paths.end())
    {
      EXPECT_FALSE(simdPathSupported(p));
      EXPECT_FALSE(setSimdPath(p)) << p << " is not supported here, yet forcing it succeeded";
    }
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  // The detection agrees with the compiler's view of this CPU.
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
  EXPECT_EQ(simdPathSupported("avx2"), avx2);
  EXPECT_EQ(simdPathSupported("avx512"), avx512);
#endif
  std::printf("simd paths on this CPU:");
  for (const std::string& p : paths)
    std::printf(" %s", p.c_str());
  std::printf("\n");
}

TEST(SimdPaths, DenseKernelsAgreeWithGenericOnRandomAndAwkwardShapes)
{
  const PathGuard guard;
  Rng shape_rng(11);
  const std::vector<Shape> shapes = kernelShapes(shape_rng);
  const std::vector<std::string> paths = simdPaths();
  if (paths.empty())
    GTEST_SKIP() << "this CPU has no SIMD path besides generic";
  int compared = 0;
  for (size_t i = 0; i < shapes.size(); ++i)
  {
    const Shape& s = shapes[i];
    for (const Activation act : kActivations)
    {
      const uint64_t seed = 100 + 3 * i + static_cast<uint64_t>(act);
      force("generic");
      const KernelRun ref = runKernels(s, act, seed);
      for (const std::string& path : paths)
      {
        SCOPED_TRACE(path + ": out " + std::to_string(s.out) + ", in " + std::to_string(s.in) + ", batch " +
                     std::to_string(s.batch) + ", " + activationName(act));
        force(path);
        const KernelRun got = runKernels(s, act, seed);
        EXPECT_EQ(std::string(simdPath()), path);
        EXPECT_TRUE(agree(got.y, ref.y, "forward"));
        EXPECT_TRUE(agree(got.dw, ref.dw, "weight gradient"));
        EXPECT_TRUE(agree(got.db, ref.db, "bias gradient"));
        EXPECT_TRUE(agree(got.dx, ref.dx, "input gradient"));
        EXPECT_TRUE(agree(got.dx_pad, ref.dx_pad, "input gradient with derivative"));
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, static_cast<int>(shapes.size() * kActivations.size() * paths.size()));
}

TEST(SimdPaths, NetworksAgreeWithGenericForwardAndEveryGradient)
{
  const PathGuard guard;
  const std::vector<std::string> paths = simdPaths();
  if (paths.empty())
    GTEST_SKIP() << "this CPU has no SIMD path besides generic";
  std::vector<std::pair<MlpConfig, Index>> cases;
  MlpConfig critic{{8, 200, 200, 1}, Activation::Relu};
  critic.side_input_dim = 2;  // the action joins layer 1: that layer's output sits above it in the same buffer
  for (const Index batch : {1, 32, 33})
    cases.emplace_back(critic, batch);
  cases.emplace_back(MlpConfig{{8, 200, 200, 2}, Activation::Relu, Activation::Tanh}, 32);
  cases.emplace_back(MlpConfig{{8, 100, 100, 2}, Activation::Tanh, Activation::Identity, Head::Gaussian}, 64);
  cases.emplace_back(MlpConfig{{4, 20, 20, 2}, Activation::Relu, Activation::Identity, Head::Dueling}, 20);
  MlpConfig odd{{17, 33, 65, 129, 3}, Activation::Tanh, Activation::Tanh};
  odd.side_input_dim = 3;
  odd.side_input_layer = 2;
  cases.emplace_back(odd, 7);
  cases.emplace_back(MlpConfig{{5, 47, 17, 48}, Activation::Relu}, 3);

  for (const auto& c : cases)
  {
    // Named copies, not a structured binding: C++17 lambdas cannot capture bindings (clang refuses).
    const MlpConfig& config = c.first;
    const Index batch = c.second;
    Rng rng(21);
    Mlp<float> net(config, InitConfig(), rng);
    net.params() += 0.05f * test::randomMatrix<float>(net.numParams(), 1, rng);  // nonzero biases
    const Eigen::MatrixXf x = test::randomMatrix<float>(net.inputDim(), batch, rng);
    const Eigen::MatrixXf side = test::randomMatrix<float>(config.side_input_dim, batch, rng);
    const Eigen::MatrixXf r = test::randomMatrix<float>(net.outputDim(), batch, rng);
    struct Result
    {
      Eigen::MatrixXf y, dx, dside;
      Eigen::VectorXf grads;
    };
    auto run = [&](Mlp<float> copy)
    {
      Result res;
      copy.zeroGrad();
      res.y = config.side_input_dim ? copy.forward(x, side) : copy.forward(x);
      copy.backward(r, Grads::Params);  // accumulates twice: Params, then All
      res.dx = copy.backward(r, Grads::All);
      if (config.side_input_dim)
        res.dside = copy.sideInputGrad();
      res.grads = copy.grads();
      return res;
    };
    force("generic");
    const Result ref = run(net);
    for (const std::string& path : paths)
    {
      SCOPED_TRACE(path + ": " + config.describe() + " batch " + std::to_string(batch));
      force(path);
      const Result got = run(net);
      EXPECT_EQ(std::string(simdPath()), path);
      auto check = [](const Eigen::MatrixXf& a, const Eigen::MatrixXf& b, const char* what)
      {
        ASSERT_EQ(a.rows(), b.rows()) << what;
        ASSERT_EQ(a.cols(), b.cols()) << what;
        const double scale = std::max(1.0f, b.size() ? b.cwiseAbs().maxCoeff() : 0.0f);
        const double diff = a.size() ? (a - b).cwiseAbs().maxCoeff() : 0.0;
        EXPECT_LE(diff, kTolerance * scale) << what << " (scale " << scale << ")";
      };
      check(got.y, ref.y, "output");
      check(got.dx, ref.dx, "input gradient");
      check(got.dside, ref.dside, "side input gradient");
      check(got.grads, ref.grads, "parameter gradients");
    }
  }
}

TEST(SimdPaths, AdamStepsAgreeWithGeneric)
{
  const PathGuard guard;
  const std::vector<std::string> paths = simdPaths();
  if (paths.empty())
    GTEST_SKIP() << "this CPU has no SIMD path besides generic";
  // Sizes around the 8- and 16-lane vectors, and the DDPG critic's 42,601 parameters.
  for (const Index n : {1, 2, 7, 8, 9, 15, 16, 17, 31, 33, 1000, 1025, 42601})
  {
    Rng rng(31);
    const Eigen::VectorXf p0 = test::randomMatrix<float>(n, 1, rng);
    std::vector<Eigen::VectorXf> g;
    g.reserve(3);
    for (int t = 0; t < 3; ++t)
      g.emplace_back(test::randomMatrix<float>(n, 1, rng, t == 2 ? 1e-3 : 1.0));
    g[1](0) = 0.0f;  // a zero gradient (a dead unit) somewhere
    AdamConfig config;
    config.learning_rate = 1e-2;
    auto run = [&](Eigen::VectorXf* p, Adam<float>* adam)
    {
      *p = p0;
      for (const Eigen::VectorXf& gt : g)
        adam->step(*p, gt);
    };
    force("generic");
    Eigen::VectorXf p_ref;
    Adam<float> adam_ref(n, config);
    run(&p_ref, &adam_ref);
    for (const std::string& path : paths)
    {
      SCOPED_TRACE(path + ": " + std::to_string(n) + " parameters");
      force(path);
      Eigen::VectorXf p;
      Adam<float> adam(n, config);
      run(&p, &adam);
      EXPECT_EQ(std::string(simdPath()), path);
      EXPECT_TRUE(agree(p.data(), p_ref.data(), n, "parameters"));
      EXPECT_TRUE(agree(adam.firstMoment().data(), adam_ref.firstMoment().data(), n, "first moment"));
      EXPECT_TRUE(agree(adam.secondMoment().data(), adam_ref.secondMoment().data(), n, "second moment"));
      EXPECT_EQ(adam.stepCount(), 3);
    }
  }
}
