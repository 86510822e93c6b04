// Dense-layer kernels. float runs on the SIMD path chosen at run time (simd.h: the AVX-512 or AVX2 kernels
// when the CPU has them); double (gradient checks) and the generic path run on Eigen's GEMM, compiled with the
// build's baseline flags, with the products written so Eigen's blocked kernels see them directly (no
// transposed copies, no temporaries): y += w x, dw += delta x^T, dx = w^T delta.
#include "kernels.h"

#include <algorithm>
#include <cstddef>
#include <type_traits>

#include "simd.h"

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

static_assert(std::is_same<Eigen::Index, std::ptrdiff_t>::value, "views.h assumes Eigen::Index is std::ptrdiff_t");
static_assert(static_cast<int>(simd::Act::Identity) == static_cast<int>(Activation::Identity) &&
                  static_cast<int>(simd::Act::Relu) == static_cast<int>(Activation::Relu) &&
                  static_cast<int>(simd::Act::Tanh) == static_cast<int>(Activation::Tanh),
              "simd::Act mirrors Activation");

simd::Act simdAct(Activation a)
{
  return static_cast<simd::Act>(static_cast<int>(a));
}

// The SIMD kernels for Scalar (float only), nullptr for the generic path.
template <typename Scalar>
const simd::Kernels* simdKernels()
{
  if constexpr (std::is_same<Scalar, float>::value)
    return simd::active();
  else
    return nullptr;
}

// Eigen packs the blocks of a product (mc x kc of the left factor, kc x nc of the right) on the stack only up to
// EIGEN_STACK_ALLOCATION_LIMIT (128 KB) and on the heap beyond; at these sizes mc and nc are the whole row and
// column counts and kc the whole depth up to several hundred. So every product here runs in pieces: at most
// kChunk batch columns (a PPO rollout's batch is large), and a depth short enough that each packed block stays
// under half the limit whatever kc Eigen picks. One piece for small layers; a 200 x 200 layer's forward in
// float takes three.
constexpr Index kChunk = 64;

template <typename Scalar>
Index depthStep(Index depth, Index rows, Index cols)
{
  constexpr Index kBudget = Index(64 * 1024 / sizeof(Scalar));  // elements per packed block
  const Index max_step = std::max<Index>(8, kBudget / std::max<Index>(1, std::max(rows, cols)));
  const Index pieces = (depth + max_step - 1) / max_step;
  return pieces <= 1 ? std::max<Index>(depth, 1) : (depth + pieces - 1) / pieces;  // balanced pieces
}
}  // namespace

template <typename Scalar>
void denseForward(ConstView<Scalar> w, const Scalar* b, ConstView<Scalar> x, View<Scalar> y, Activation act)
{
  if constexpr (std::is_same<Scalar, float>::value)
    if (const simd::Kernels* k = simdKernels<Scalar>(); k != nullptr && w.rows >= k->min_forward_rows)
    {
      k->dense_forward(w, b, x, y, simdAct(act));
      return;
    }
  MMap<Scalar> out = eig(y);
  out.colwise() = Eigen::Map<const Vector<Scalar>>(b, w.rows);
  const CMap<Scalar> weights = eig(w);
  const CMap<Scalar> input = eig(x);
  const Index step = depthStep<Scalar>(w.cols, w.rows, std::min(kChunk, x.cols));
  for (Index j = 0; j < x.cols; j += kChunk)
  {
    const Index n = std::min(kChunk, x.cols - j);
    for (Index k = 0; k < w.cols; k += step)
    {
      const Index kn = std::min(step, w.cols - k);
      out.middleCols(j, n).noalias() += weights.middleCols(k, kn) * input.block(k, j, kn, n);
    }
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
  if (const simd::Kernels* k = simdKernels<Scalar>(); k != nullptr)
  {
    if constexpr (std::is_same<Scalar, float>::value)
      k->weight_grad(delta, x, dw);
  }
  else
  {
    // The depth here is the batch: pieces of at most kChunk samples, fewer for wide layers.
    const Index step = std::min(kChunk, depthStep<Scalar>(d.cols(), dw.rows, dw.cols));
    for (Index j = 0; j < d.cols(); j += step)
    {
      const Index n = std::min(step, d.cols() - j);
      eig(dw).noalias() += d.middleCols(j, n) * eig(x).middleCols(j, n).transpose();
    }
  }
  Eigen::Map<Vector<Scalar>>(db, delta.rows) += d.rowwise().sum();
}

template <typename Scalar>
void denseInputGrad(ConstView<Scalar> w, ConstView<Scalar> delta, View<Scalar> dx, Activation act, ConstView<Scalar> y)
{
  if constexpr (std::is_same<Scalar, float>::value)
    if (const simd::Kernels* k = simdKernels<Scalar>(); k != nullptr)
    {
      k->input_grad(w, delta, dx, simdAct(act), y);
      return;
    }
  const CMap<Scalar> weights = eig(w);
  const CMap<Scalar> d = eig(delta);
  const Index step = depthStep<Scalar>(w.rows, w.cols, std::min(kChunk, delta.cols));
  for (Index j = 0; j < delta.cols; j += kChunk)
  {
    const Index n = std::min(kChunk, delta.cols - j);
    for (Index k = 0; k < w.rows; k += step)
    {
      const Index kn = std::min(step, w.rows - k);
      if (k == 0)
        eig(dx).middleCols(j, n).noalias() = weights.middleRows(k, kn).transpose() * d.block(k, j, kn, n);
      else
        eig(dx).middleCols(j, n).noalias() += weights.middleRows(k, kn).transpose() * d.block(k, j, kn, n);
    }
  }
  if (act != Activation::Identity)
  {
    const View<Scalar> top{dx.data, y.rows, dx.cols, dx.ld};
    outputDelta<Scalar>(act, y, top, top);
  }
}

// NOLINTBEGIN(bugprone-macro-parentheses): Scalar is a type, `Scalar*` must stay as it is
#define SNAKE_RL_NN_KERNELS(Scalar)                                                                                  \
  template void denseForward<Scalar>(ConstView<Scalar>, const Scalar*, ConstView<Scalar>, View<Scalar>, Activation); \
  template void outputDelta<Scalar>(Activation, ConstView<Scalar>, ConstView<Scalar>, View<Scalar>);                 \
  template void denseParamGrads<Scalar>(ConstView<Scalar>, ConstView<Scalar>, View<Scalar>, Scalar*);                \
  template void denseInputGrad<Scalar>(ConstView<Scalar>, ConstView<Scalar>, View<Scalar>, Activation,               \
                                       ConstView<Scalar>);
// NOLINTEND(bugprone-macro-parentheses)
SNAKE_RL_NN_KERNELS(float)
SNAKE_RL_NN_KERNELS(double)
#undef SNAKE_RL_NN_KERNELS

}  // namespace detail
}  // namespace nn
}  // namespace snake_rl
