// Dense-layer kernels. float runs on the AVX-512 kernels when the build targets AVX-512; double (gradient
// checks) and non-AVX-512 builds run on Eigen's GEMM, with the products written so Eigen's blocked kernels
// see them directly (no transposed copies, no temporaries): y += w x, dw += delta x^T, dx = w^T delta.
#include "kernels.h"

#include <algorithm>
#include <type_traits>

#include "kernels_avx512.h"

namespace snake_rl
{
namespace nn
{
namespace detail
{
namespace
{
template <typename Scalar>
using CMap = Eigen::Map<const Matrix<Scalar>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename Scalar>
using MMap = Eigen::Map<Matrix<Scalar>, Eigen::Unaligned, Eigen::OuterStride<>>;

template <typename Scalar>
CMap<Scalar> eig(ConstView<Scalar> v)
{
  return CMap<Scalar>(v.data, v.rows, v.cols, Eigen::OuterStride<>(v.ld));
}

template <typename Scalar>
MMap<Scalar> eig(View<Scalar> v)
{
  return MMap<Scalar>(v.data, v.rows, v.cols, Eigen::OuterStride<>(v.ld));
}

template <typename Scalar>
constexpr bool kUseAvx512 = (SNAKE_RL_NN_HAVE_AVX512 != 0) && std::is_same<Scalar, float>::value;

// Eigen packs the blocks of a product on the stack only up to 128 KB and allocates beyond. Splitting the batch
// into chunks of kChunk samples keeps a large batch (a PPO rollout) allocation-free for layers of up to 512
// units; a batch of 32 or 64 is a single chunk.
constexpr Index kChunk = 64;
}  // namespace

template <typename Scalar>
void denseForward(ConstView<Scalar> w, const Scalar* b, ConstView<Scalar> x, View<Scalar> y, Activation act)
{
#if SNAKE_RL_NN_HAVE_AVX512
  // A layer of fewer than 16 outputs would fill a fraction of each vector: Eigen's GEMV is faster there.
  if constexpr (kUseAvx512<Scalar>)
    if (w.rows >= 16)
    {
      avx512::denseForward(w, b, x, y, act);
      return;
    }
#endif
  MMap<Scalar> out = eig(y);
  out.colwise() = Eigen::Map<const Vector<Scalar>>(b, w.rows);
  const CMap<Scalar> weights = eig(w);
  for (Index j = 0; j < x.cols; j += kChunk)
  {
    const Index n = std::min(kChunk, x.cols - j);
    out.middleCols(j, n).noalias() += weights * eig(x).middleCols(j, n);
  }
  switch (act)
  {
    case Activation::Identity:
      break;
    case Activation::Relu:
      out = out.cwiseMax(Scalar(0));
      break;
    case Activation::Tanh:
      out = out.array().tanh().matrix();
      break;
  }
}

template <typename Scalar>
void outputDelta(Activation act, ConstView<Scalar> y, ConstView<Scalar> grad_out, View<Scalar> delta)
{
  MMap<Scalar> d = eig(delta);
  const CMap<Scalar> g = eig(grad_out);
  switch (act)
  {
    case Activation::Identity:
      if (delta.data != grad_out.data)
        d = g;
      break;
    case Activation::Relu:
      d = (eig(y).array() > Scalar(0)).select(g, Scalar(0));
      break;
    case Activation::Tanh:
      d = (g.array() * (Scalar(1) - eig(y).array().square())).matrix();
      break;
  }
}

template <typename Scalar>
void denseParamGrads(ConstView<Scalar> delta, ConstView<Scalar> x, View<Scalar> dw, Scalar* db)
{
  const CMap<Scalar> d = eig(delta);
#if SNAKE_RL_NN_HAVE_AVX512
  if constexpr (kUseAvx512<Scalar>)
    avx512::weightGrad(delta, x, dw);
  else
#endif
    for (Index j = 0; j < d.cols(); j += kChunk)
    {
      const Index n = std::min(kChunk, d.cols() - j);
      eig(dw).noalias() += d.middleCols(j, n) * eig(x).middleCols(j, n).transpose();
    }
  Eigen::Map<Vector<Scalar>>(db, delta.rows) += d.rowwise().sum();
}

template <typename Scalar>
void denseInputGrad(ConstView<Scalar> w, ConstView<Scalar> delta, View<Scalar> dx, Activation act, ConstView<Scalar> y)
{
#if SNAKE_RL_NN_HAVE_AVX512
  if constexpr (kUseAvx512<Scalar>)
  {
    avx512::denseInputGrad(w, delta, dx, act, y);
    return;
  }
#endif
  for (Index j = 0; j < delta.cols; j += kChunk)
  {
    const Index n = std::min(kChunk, delta.cols - j);
    eig(dx).middleCols(j, n).noalias() = eig(w).transpose() * eig(delta).middleCols(j, n);
  }
  if (act != Activation::Identity)
  {
    const View<Scalar> top{dx.data, y.rows, dx.cols, dx.ld};
    outputDelta<Scalar>(act, y, top, top);
  }
}

#define SNAKE_RL_NN_KERNELS(Scalar)                                                                                  \
  template void denseForward<Scalar>(ConstView<Scalar>, const Scalar*, ConstView<Scalar>, View<Scalar>, Activation); \
  template void outputDelta<Scalar>(Activation, ConstView<Scalar>, ConstView<Scalar>, View<Scalar>);                 \
  template void denseParamGrads<Scalar>(ConstView<Scalar>, ConstView<Scalar>, View<Scalar>, Scalar*);                \
  template void denseInputGrad<Scalar>(ConstView<Scalar>, ConstView<Scalar>, View<Scalar>, Activation,               \
                                       ConstView<Scalar>);
SNAKE_RL_NN_KERNELS(float)
SNAKE_RL_NN_KERNELS(double)
#undef SNAKE_RL_NN_KERNELS

}  // namespace detail

const char* kernelBackend()
{
  return SNAKE_RL_NN_HAVE_AVX512 ? "avx512" : "eigen";
}

}  // namespace nn
}  // namespace snake_rl
