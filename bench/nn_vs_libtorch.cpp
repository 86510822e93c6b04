// nn_vs_libtorch: one training update (forward, MSE loss against a fixed target, backward, Adam step) of our
// nn::Mlp<float> against the same network in libtorch (torch::nn::Linear layers, the same activations,
// torch::optim::Adam, one intra-op and one inter-op thread), at the thesis's network shapes, in the same run.
// Both networks start from the same weights (ours copied into torch) and the program checks that the first
// forward outputs and gradients agree before it times anything. Repetitions alternate the two sides and
// also time a block of the core's float FMA peak (independent FMA chains in the instruction set of the SIMD
// path our kernels run on: fma_peak.h), so the percentage of peak compares numbers measured under the same
// load. SNAKE_RL_SIMD=generic|avx2|avx512 forces a path (include/snake_rl/nn/simd.h), its peak with it.
// Every block is timed on the wall clock and on the process's CPU clock (all threads, so helper threads
// of libtorch or OpenBLAS would count too). The CPU-time figures are the headline ones: on the shared
// machine a 10 ms block often loses its core to another process for part of the time, which the wall
// clock charges to whichever side was running; the wall-clock medians are printed next to them.
// Debian's libtorch does its GEMMs through whatever libblas.so.3 alternative is active: the comparison only
// means something with OpenBLAS (the reference BLAS is plain unblocked loops), so the program says which one
// is loaded and which of its kernel sets it chose (OPENBLAS_CORETYPE, if set, overrides its CPU detection:
// Haswell's AVX2 kernels on an AVX-512 core would handicap libtorch, so the program warns).
//
// usage: nn_vs_libtorch [--reps R] [--block-ms MS] [--seed S]
//   R repetitions per shape (default 11), each timing a block of about MS ms of our updates (default 10) and
//   the same number of libtorch updates. Exit status 1 if the two implementations disagree.
#include <dlfcn.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "fma_peak.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/nn/simd.h"

namespace nn = snake_rl::nn;

namespace
{
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v)
{
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double cpuSeconds()
{
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Seconds elapsed since construction on the wall clock and on the process's CPU clock.
struct Elapsed
{
  double wall = 0.0;
  double cpu = 0.0;
};

class Stopwatch
{
public:
  Stopwatch() : wall0_(Clock::now()), cpu0_(cpuSeconds()) {}
  Elapsed elapsed() const
  {
    const double cpu = cpuSeconds() - cpu0_;
    return {std::chrono::duration<double>(Clock::now() - wall0_).count(), cpu};
  }

private:
  Clock::time_point wall0_;
  double cpu0_;
};

// ---- the FMA peak ----

// The generic path's peak: Eigen compiled for the baseline (SSE2 on x86-64) has no FMA, so independent
// 4-lane multiply-then-add chains (GCC vector extensions: SSE on x86-64, NEON elsewhere; ISO C++ mode does not
// contract them into FMAs). 12 chains cover the 6-cycle mul+add latency on two pipes of each.
using V4 = float __attribute__((vector_size(16)));

float sum4(V4 a)
{
  return a[0] + a[1] + a[2] + a[3];
}

template <typename... V>
float mulAddChains(long iterations, V4 a, V4 b, V... acc)
{
  for (long i = 0; i < iterations; ++i)
    ((acc = acc * a + b), ...);
  return (sum4(acc) + ...);
}

template <size_t... I>
float mulAddChains(long iterations, V4 a, V4 b, std::index_sequence<I...> /*chains*/)
{
  return mulAddChains(iterations, a, b, V4{0.001f * I, 0.001f * I, 0.001f * I, 0.001f * I}...);
}

float genericPeakRun(long iterations)
{
  return mulAddChains(iterations, V4{0.999f, 0.999f, 0.999f, 0.999f}, V4{0.001f, 0.001f, 0.001f, 0.001f},
                      std::make_index_sequence<12>());
}

const fma_peak::Kernel kGenericPeak{"4-lane float mul+add (no FMA)", 4, 12, genericPeakRun};

// The peak block of the path our kernels run on.
const fma_peak::Kernel& peakKernel()
{
  const std::string path = nn::simdPath();
  const fma_peak::Kernel* k = nullptr;
  if (path == "avx512")
    k = fma_peak::avx512();
  else if (path == "avx2")
    k = fma_peak::avx2();
  return k != nullptr ? *k : kGenericPeak;
}

constexpr long kFmaIterations = 200000;  // 24 x 16 x 2 x 200k = 154 MFLOP per AVX-512 block, under 1 ms at peak

float g_sink = 0.0f;  // keeps every loop's result observable

// GFLOP/s (wall, cpu) of one block of kFmaIterations iterations of the path's independent multiply-adds.
Elapsed fmaBlockGflops()
{
  const fma_peak::Kernel& k = peakKernel();
  const Stopwatch watch;
  g_sink += k.run(kFmaIterations);
  const Elapsed t = watch.elapsed();
  const double gflop = 2.0 * k.lanes * k.chains * static_cast<double>(kFmaIterations) * 1e-9;
  return {gflop / t.wall, gflop / t.cpu};
}

// The best of a few blocks (on each clock): the peak is what the core can do, so anything that slowed a
// block down (another process, a frequency step) is not part of it. Taking the best makes our percentage
// of it the conservative one.
Elapsed fmaPeakGflops(int blocks = 3)
{
  Elapsed best;
  for (int i = 0; i < blocks; ++i)
  {
    const Elapsed g = fmaBlockGflops();
    best.wall = std::max(best.wall, g.wall);
    best.cpu = std::max(best.cpu, g.cpu);
  }
  return best;
}

// ---- BLAS ----

std::string activeBlas()
{
  for (const char* link : {"/etc/alternatives/libblas.so.3-x86_64-linux-gnu", "/etc/alternatives/libblas.so.3"})
  {
    char buf[4096];
    if (realpath(link, buf) != nullptr)
      return buf;
  }
  return "(no libblas.so.3 alternative found)";
}

// The loaded libblas.so.3 exports openblas_* only when it is OpenBLAS; then its threads are pinned to one so
// libtorch's GEMMs run on one core like ours.
std::string configureOpenBlas()
{
  using GetConfig = char* (*)();
  using SetThreads = void (*)(int);
  using GetThreads = int (*)();
  auto get_config = reinterpret_cast<GetConfig>(dlsym(RTLD_DEFAULT, "openblas_get_config"));
  auto set_threads = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  auto get_threads = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  if (get_config == nullptr)
    return "";
  if (set_threads != nullptr)
    set_threads(1);
  std::string s = get_config();
  if (get_threads != nullptr)
    s += ", " + std::to_string(get_threads()) + " thread(s)";
  return s;
}

// ---- the shapes ----

struct Shape
{
  std::string name;
  std::string what;  // which network of which agent, and what differs from the agent's update
  nn::MlpConfig config;
  nn::Index batch;
};

std::vector<Shape> thesisShapes()
{
  std::vector<Shape> shapes;
  {
    Shape s{"ddpg_critic", "DDPG critic Q(s, a), swimmer obs 8, act 2 entering at layer 1 (DdpgAgent)", {}, 32};
    s.config.sizes = {8, 200, 200, 1};
    s.config.hidden = nn::Activation::Relu;
    s.config.output = nn::Activation::Identity;
    s.config.side_input_dim = 2;
    s.config.side_input_layer = 1;
    shapes.push_back(s);
  }
  {
    Shape s{"ddpg_actor", "DDPG actor mu(s), swimmer obs 8 -> act 2, tanh output; MSE to a fixed action", {}, 32};
    s.config.sizes = {8, 200, 200, 2};
    s.config.hidden = nn::Activation::Relu;
    s.config.output = nn::Activation::Tanh;
    shapes.push_back(s);
  }
  {
    Shape s{"ppo_actor", "PPO policy mean, swimmer obs 8 -> act 2, tanh trunk; MSE instead of the surrogate", {}, 64};
    s.config.sizes = {8, 100, 100, 2};
    s.config.hidden = nn::Activation::Tanh;
    s.config.output = nn::Activation::Identity;
    shapes.push_back(s);
  }
  {
    Shape s{"dqn", "DQN Q-network, CartPole obs 4 -> 2 actions, plain head; MSE on both Q values", {}, 20};
    s.config.sizes = {4, 20, 20, 2};
    s.config.hidden = nn::Activation::Relu;
    s.config.output = nn::Activation::Identity;
    shapes.push_back(s);
  }
  return shapes;
}

// Layer k's input width (the side input's rows join layer side_input_layer).
nn::Index layerIn(const nn::MlpConfig& c, nn::Index k)
{
  return c.sizes[k] + (c.side_input_dim > 0 && k == c.side_input_layer ? c.side_input_dim : 0);
}

// GEMM FLOPs of one update: forward 2 in out B per layer; backward 2 in out B for dW of every layer plus
// 2 in out B for dX of every layer but the first (Grads::Params skips it, and libtorch skips it for an input
// that does not require grad). Bias, activation, loss and Adam are not counted.
double updateFlops(const nn::MlpConfig& c, nn::Index batch)
{
  double flops = 0.0;
  for (nn::Index k = 0; k < c.numLayers(); ++k)
  {
    const double layer = 2.0 * static_cast<double>(layerIn(c, k) * c.sizes[k + 1] * batch);
    flops += layer * (k == 0 ? 2.0 : 3.0);
  }
  return flops;
}

// ---- the libtorch network ----

struct TorchMlp : torch::nn::Module
{
  explicit TorchMlp(const nn::Mlp<float>& ours) : config(ours.config())
  {
    torch::NoGradGuard no_grad;
    for (nn::Index k = 0; k < config.numLayers(); ++k)
    {
      const nn::Dense<float>& d = ours.layer(k);
      auto linear = register_module("linear" + std::to_string(k), torch::nn::Linear(d.inDim(), d.outDim()));
      // Our W (out x in) is column-major, i.e. a row-major (in x out) array: its transpose is torch's weight.
      linear->weight.copy_(
          torch::from_blob(const_cast<float*>(d.weight().data()), {d.inDim(), d.outDim()}, torch::kFloat32).t());
      linear->bias.copy_(torch::from_blob(const_cast<float*>(d.bias().data()), {d.outDim()}, torch::kFloat32));
      layers.emplace_back(linear);
    }
  }

  static torch::Tensor activate(nn::Activation a, const torch::Tensor& x)
  {
    switch (a)
    {
      case nn::Activation::Relu:
        return torch::relu(x);
      case nn::Activation::Tanh:
        return torch::tanh(x);
      case nn::Activation::Identity:
        break;
    }
    return x;
  }

  // x (batch x in), side (batch x side_dim) or undefined: one sample per row, torch's layout.
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& side)
  {
    const auto n = static_cast<nn::Index>(layers.size());
    for (nn::Index k = 0; k < n; ++k)
    {
      if (config.side_input_dim > 0 && k == config.side_input_layer)
        x = torch::cat({x, side}, 1);  // the side rows sit below the hidden ones in ours too
      x = activate(k + 1 == n ? config.output : config.hidden, layers[k]->forward(x));
    }
    return x;
  }

  // The gradients in our flat layout (per layer W column-major, then b).
  std::vector<float> flatGrads() const
  {
    std::vector<float> g;
    for (const auto& l : layers)
    {
      const torch::Tensor w = l->weight.grad().t().contiguous();  // (in x out) row-major = ours (out x in)
      g.insert(g.end(), w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
      const torch::Tensor b = l->bias.grad().contiguous();
      g.insert(g.end(), b.data_ptr<float>(), b.data_ptr<float>() + b.numel());
    }
    return g;
  }

  nn::MlpConfig config;
  std::vector<torch::nn::Linear> layers;
};

// Ours (rows x cols, column-major) as torch's (cols x rows) row-major tensor, copied.
torch::Tensor toTorch(const Eigen::MatrixXf& m)
{
  return torch::from_blob(const_cast<float*>(m.data()), {m.cols(), m.rows()}, torch::kFloat32).clone();
}

double maxAbsDiff(const float* a, const float* b, size_t n, double* max_abs_a)
{
  double d = 0.0;
  double m = 0.0;
  for (size_t i = 0; i < n; ++i)
  {
    d = std::max(d, std::abs(static_cast<double>(a[i]) - b[i]));
    m = std::max(m, std::abs(static_cast<double>(a[i])));
  }
  *max_abs_a = m;
  return d;
}

struct ShapeResult
{
  Shape shape;
  double flops = 0.0;
  double ours_us = 0.0;  // medians, CPU time
  double torch_us = 0.0;
  double peak_gflops = 0.0;   // median of the peaks measured between this shape's repetitions, CPU time
  double ours_wall_us = 0.0;  // the same on the wall clock
  double torch_wall_us = 0.0;
  double peak_wall_gflops = 0.0;

  double oursGflops() const { return flops / ours_us * 1e-3; }
  double percentOfPeak() const { return 100.0 * oursGflops() / peak_gflops; }
};

std::string range(const std::vector<double>& v, const char* format)
{
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, *std::min_element(v.begin(), v.end()));
  std::string s = buf;
  std::snprintf(buf, sizeof(buf), format, *std::max_element(v.begin(), v.end()));
  return s + "-" + buf;
}

int usage(const char* why)
{
  std::fprintf(stderr, "nn_vs_libtorch: %s\nusage: nn_vs_libtorch [--reps R] [--block-ms MS] [--seed S]\n", why);
  return 2;
}
}  // namespace

int main(int argc, char** argv)
{
  int reps = 11;
  double block_ms = 10.0;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i)
  {
    const std::string flag = argv[i];
    if (i + 1 >= argc)
      return usage(("missing value after " + flag).c_str());
    const std::string value = argv[++i];
    if (flag == "--reps")
      reps = std::atoi(value.c_str());
    else if (flag == "--block-ms")
      block_ms = std::atof(value.c_str());
    else if (flag == "--seed")
      seed = std::strtoull(value.c_str(), nullptr, 10);
    else
      return usage(("unknown option " + flag).c_str());
  }
  if (reps <= 0 || !(block_ms > 0.0))
    return usage("--reps and --block-ms must be positive");

  // Before any parallel work: set_num_interop_threads throws once the pool exists.
  std::string interop = "1";
  try
  {
    at::set_num_interop_threads(1);
  }
  catch (const std::exception& e)
  {
    interop = std::string("not set (") + e.what() + ")";
  }
  torch::set_num_threads(1);
  const std::string openblas = configureOpenBlas();
  const std::string blas = activeBlas();

  std::printf("libtorch %s: intra-op threads %d, inter-op threads %s\n", TORCH_VERSION, at::get_num_threads(),
              interop.c_str());
  std::printf("libblas.so.3 alternative: %s\n", blas.c_str());
  if (openblas.empty())
    std::printf("loaded BLAS: NOT OpenBLAS -- libtorch's figures below do not count (install libopenblas0-pthread)\n");
  else
    std::printf("loaded BLAS: OpenBLAS (%s)\n", openblas.c_str());
  // OpenBLAS chose its kernels when it was loaded, before main: from OPENBLAS_CORETYPE if set, else the CPU id.
  if (const char* core = std::getenv("OPENBLAS_CORETYPE"))
    std::printf(
        "note: OPENBLAS_CORETYPE=%s overrides OpenBLAS's CPU detection (unset it to give libtorch the "
        "kernels OpenBLAS picks for this CPU)\n",
        core);
  const char* forced = std::getenv("SNAKE_RL_SIMD");
  std::printf(
      "ours: nn::Mlp<float> on the %s SIMD path (%s; this CPU has:", nn::simdPath(),
      forced != nullptr && *forced != '\0' ? (std::string("SNAKE_RL_SIMD=") + forced).c_str() : "chosen at run time");
  for (const std::string& p : nn::supportedSimdPaths())
    std::printf(" %s", p.c_str());
  std::printf("); Adam<float> and mseLoss<float> as the agents call them\n");
  std::printf("update: zero grads, forward, MSE to a fixed target, backward (parameter gradients only), Adam\n");
  std::printf(
      "FLOPs counted: GEMMs only; forward 2*in*out*B per layer, backward 2*in*out*B for dW of every\n"
      "  layer + 2*in*out*B for dX of every layer but the first (no input gradient)\n");
  std::printf("FMA peak of that path: %s, %d independent chains of %d lanes, %ld iterations per block\n\n",
              peakKernel().isa, peakKernel().chains, peakKernel().lanes, kFmaIterations);

  std::vector<ShapeResult> results;
  bool agree = true;
  try
  {
    for (const Shape& shape : thesisShapes())
    {
      snake_rl::Rng rng(seed);
      nn::Mlp<float> ours(shape.config, nn::InitConfig(), rng);  // PyTorch Linear's fan-in uniform init
      TorchMlp theirs(ours);
      nn::Adam<float> adam(ours.numParams());  // lr 1e-3, betas 0.9 / 0.999, eps 1e-8: torch's defaults
      torch::optim::Adam torch_adam(theirs.parameters(), torch::optim::AdamOptions(1e-3));

      const nn::Index b = shape.batch;
      const nn::Index side_dim = shape.config.side_input_dim;
      auto draw = [&](nn::Index rows, double scale)
      {
        Eigen::MatrixXf m(rows, b);
        for (nn::Index j = 0; j < m.size(); ++j)
          m.data()[j] = static_cast<float>(snake_rl::normal(rng, 0.0, scale));
        return m;
      };
      const Eigen::MatrixXf x = draw(ours.inputDim(), 1.0);
      const Eigen::MatrixXf side = side_dim > 0 ? draw(side_dim, 0.5) : Eigen::MatrixXf();
      const Eigen::MatrixXf target = draw(ours.outputDim(), 0.5);
      const torch::Tensor x_t = toTorch(x);
      const torch::Tensor side_t = side_dim > 0 ? toTorch(side) : torch::Tensor();
      const torch::Tensor target_t = toTorch(target);
      Eigen::MatrixXf loss_grad;
      float ours_loss = 0.0f;
      torch::Tensor torch_loss;

      auto oursForward = [&]() { return side_dim > 0 ? ours.forward(x, side) : ours.forward(x); };
      auto oursUpdate = [&]()
      {
        ours.zeroGrad();
        const auto out = oursForward();
        ours_loss = nn::mseLoss<float>(out, target, loss_grad);
        ours.backward(loss_grad, nn::Grads::Params);
        adam.step(ours);
      };
      auto torchUpdate = [&]()
      {
        torch_adam.zero_grad();
        torch_loss = torch::mse_loss(theirs.forward(x_t, side_t), target_t);
        torch_loss.backward();
        torch_adam.step();
      };

      // Same function: the first forward outputs and the first gradients agree.
      {
        const Eigen::MatrixXf out = oursForward();  // (out x B) column-major = torch's (B x out)
        const torch::Tensor out_t = theirs.forward(x_t, side_t).contiguous();
        double max_out = 0.0;
        const double out_diff = maxAbsDiff(out.data(), out_t.data_ptr<float>(), out.size(), &max_out);
        const double out_tol = 1e-4 * std::max(1.0, max_out);
        ours.zeroGrad();
        const float loss0 = nn::mseLoss<float>(out, target, loss_grad);
        ours.backward(loss_grad, nn::Grads::Params);
        theirs.zero_grad();
        const torch::Tensor l = torch::mse_loss(out_t, target_t);
        l.backward();
        const std::vector<float> g_t = theirs.flatGrads();
        double max_g = 0.0;
        const double g_diff = g_t.size() == static_cast<size_t>(ours.numParams())
                                  ? maxAbsDiff(ours.grads().data(), g_t.data(), g_t.size(), &max_g)
                                  : std::numeric_limits<double>::infinity();
        const double g_tol = 1e-4 * max_g + 1e-8;
        const bool ok = out_diff <= out_tol && g_diff <= g_tol;
        agree = agree && ok;
        std::printf("%s: %s\n  %s, batch %ld, %ld parameters, %.3f MFLOP per update\n", shape.name.c_str(),
                    shape.what.c_str(), shape.config.describe().c_str(), static_cast<long>(b),
                    static_cast<long>(ours.numParams()), updateFlops(shape.config, b) * 1e-6);
        std::printf(
            "  same init: max |out diff| %.2e (tol %.1e), loss %.6g vs %.6g, max |grad diff| %.2e of max "
            "|grad| %.3g (tol %.1e): %s\n",
            out_diff, out_tol, loss0, l.item<float>(), g_diff, max_g, g_tol, ok ? "agree" : "DISAGREE");
        if (!ok)
          continue;
      }

      // Block size: about block_ms of our updates, the same count for libtorch. Per update, in us.
      auto timeBlock = [](const std::function<void()>& update, long n)
      {
        const Stopwatch watch;
        for (long i = 0; i < n; ++i)
          update();
        const Elapsed t = watch.elapsed();
        return Elapsed{t.wall / static_cast<double>(n) * 1e6, t.cpu / static_cast<double>(n) * 1e6};
      };
      constexpr long kProbe = 20;
      const double probe_us = std::max(0.05, timeBlock(oursUpdate, kProbe).cpu);
      timeBlock(torchUpdate, kProbe);  // both sides do the same updates, so their last losses compare
      const long n = std::max(20L, static_cast<long>(block_ms * 1e3 / probe_us));
      timeBlock(oursUpdate, n);  // warm-up: caches, workspaces, torch's allocator
      timeBlock(torchUpdate, n);

      std::vector<double> ours_us, torch_us, peak, ours_wall, torch_wall, peak_wall;
      auto record = [](const Elapsed& e, std::vector<double>& cpu, std::vector<double>& wall)
      {
        cpu.push_back(e.cpu);
        wall.push_back(e.wall);
      };
      for (int r = 0; r < reps; ++r)
      {
        // Alternate the order so a slow phase of the machine does not fall on one side only.
        if (r % 2 == 0)
        {
          record(timeBlock(oursUpdate, n), ours_us, ours_wall);
          record(timeBlock(torchUpdate, n), torch_us, torch_wall);
        }
        else
        {
          record(timeBlock(torchUpdate, n), torch_us, torch_wall);
          record(timeBlock(oursUpdate, n), ours_us, ours_wall);
        }
        record(fmaPeakGflops(), peak, peak_wall);
      }
      ShapeResult res;
      res.shape = shape;
      res.flops = updateFlops(shape.config, b);
      res.ours_us = median(ours_us);
      res.torch_us = median(torch_us);
      res.peak_gflops = median(peak);
      res.ours_wall_us = median(ours_wall);
      res.torch_wall_us = median(torch_wall);
      res.peak_wall_gflops = median(peak_wall);
      std::printf("  %d reps of %ld updates, cpu time: ours %s us, torch %s us, peak %s GFLOP/s\n", reps, n,
                  range(ours_us, "%.1f").c_str(), range(torch_us, "%.1f").c_str(), range(peak, "%.0f").c_str());
      std::printf(
          "  medians, cpu time: ours %.2f us/update (%.1f GFLOP/s, %.0f%% of peak %.0f), torch %.2f "
          "us/update, torch/ours %.2f\n",
          res.ours_us, res.oursGflops(), res.percentOfPeak(), res.peak_gflops, res.torch_us,
          res.torch_us / res.ours_us);
      std::printf(
          "  medians, wall:     ours %.2f us/update (%.0f%% of peak %.0f), torch %.2f us/update, "
          "torch/ours %.2f\n",
          res.ours_wall_us, 100.0 * res.flops / res.ours_wall_us * 1e-3 / res.peak_wall_gflops, res.peak_wall_gflops,
          res.torch_wall_us, res.torch_wall_us / res.ours_wall_us);
      std::printf("  last loss after %ld updates: ours %.6g, torch %.6g\n\n", (1L + reps) * n + kProbe, ours_loss,
                  torch_loss.item<float>());
      results.push_back(res);
    }
  }
  catch (const snake_rl::Error& e)
  {
    std::fprintf(stderr, "nn_vs_libtorch: %s\n", e.what());
    return 1;
  }
  catch (const c10::Error& e)
  {
    std::fprintf(stderr, "nn_vs_libtorch: libtorch: %s\n", e.what_without_backtrace());
    return 1;
  }

  std::printf("medians per update, process CPU time (wall clock in brackets):\n");
  std::printf("%-12s %-36s %5s %20s %20s %11s %6s\n", "shape", "network", "batch", "ours_us", "torch_us", "torch/ours",
              "%peak");
  for (const ShapeResult& r : results)
  {
    char ours[32];
    char theirs[32];
    std::snprintf(ours, sizeof(ours), "%.2f [%.2f]", r.ours_us, r.ours_wall_us);
    std::snprintf(theirs, sizeof(theirs), "%.1f [%.1f]", r.torch_us, r.torch_wall_us);
    std::printf("%-12s %-36s %5ld %20s %20s %11.2f %5.0f%%\n", r.shape.name.c_str(), r.shape.config.describe().c_str(),
                static_cast<long>(r.shape.batch), ours, theirs, r.torch_us / r.ours_us, r.percentOfPeak());
  }
  std::printf("(checksum %.6g)\n", static_cast<double>(g_sink));
  std::vector<double> peaks;
  peaks.reserve(results.size());
  for (const ShapeResult& r : results)
    peaks.push_back(r.peak_gflops);
  if (!peaks.empty())
    std::printf("fma_peak_gflops: %.1f (%s, cpu time, median over the shapes)\n", median(peaks), peakKernel().isa);
  std::printf("simd_path: %s\n", nn::simdPath());
  for (const ShapeResult& r : results)
    if (r.shape.name == "ddpg_critic")
      std::printf(
          "ddpg_critic_percent_of_peak: %.0f (target >= 70; %.1f GFLOP/s = %.3f MFLOP / %.2f us, peak "
          "%.1f)\n",
          r.percentOfPeak(), r.oursGflops(), r.flops * 1e-6, r.ours_us, r.peak_gflops);
  for (const ShapeResult& r : results)
    std::printf("ratio_%s: %.2f (libtorch / ours, cpu time, target >= 3)\n", r.shape.name.c_str(),
                r.torch_us / r.ours_us);
  if (openblas.empty())
    std::printf("WARNING: libtorch ran on %s, not OpenBLAS: the ratios above overstate our lead\n", blas.c_str());
  if (!agree)
  {
    std::fprintf(stderr, "nn_vs_libtorch: ours and libtorch disagree on the same weights (see above)\n");
    return 1;
  }
  return 0;
}
