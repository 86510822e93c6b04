// Declarations of the AVX-512 float kernels (kernels_avx512.cpp); present only when the compiler targets
// AVX-512. Private to the nn layer.
#pragma once

#include "kernels.h"

#if defined(__AVX512F__)
#define SNAKE_RL_NN_HAVE_AVX512 1
#else
#define SNAKE_RL_NN_HAVE_AVX512 0
#endif

#if SNAKE_RL_NN_HAVE_AVX512
namespace snake_rl
{
namespace nn
{
namespace detail
{
namespace avx512
{
void denseForward(ConstView<float> w, const float* b, ConstView<float> x, View<float> y, Activation act);
/// dw += delta x^T (the bias gradient is left to the caller).
void weightGrad(ConstView<float> delta, ConstView<float> x, View<float> dw);
/// dx = w^T delta, then the first y.rows rows of dx times act'(y).
void denseInputGrad(ConstView<float> w, ConstView<float> delta, View<float> dx, Activation act, ConstView<float> y);
}  // namespace avx512
}  // namespace detail
}  // namespace nn
}  // namespace snake_rl
#endif
