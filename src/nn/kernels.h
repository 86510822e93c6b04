// The few dense-layer kernels everything in src/nn runs on, over raw column-major views with a leading
// dimension (views.h), so a layer can write straight into the top rows of the next layer's input buffer (the
// DDPG critic's side input sits in the rows below) and backward can work in place. float dispatches at run
// time to the SIMD path in use (simd.h); double runs on Eigen. Private to the nn layer.
#pragma once

#include "snake_rl/nn/activation.h"
#include "snake_rl/nn/types.h"
#include "views.h"

namespace snake_rl
{
namespace nn
{
namespace detail
{
/// y = act(w x + b).   w (out x in), b (out), x (in x batch), y (out x batch); y must not overlap x or w.
template <typename Scalar>
void denseForward(ConstView<Scalar> w, const Scalar* b, ConstView<Scalar> x, View<Scalar> y, Activation act);

/// delta = grad_out * act'(y).   All (out x batch); delta may alias grad_out.
template <typename Scalar>
void outputDelta(Activation act, ConstView<Scalar> y, ConstView<Scalar> grad_out, View<Scalar> delta);

/// dw += delta x^T, db += delta 1.   delta (out x batch), x (in x batch), dw (out x in), db (out).
template <typename Scalar>
void denseParamGrads(ConstView<Scalar> delta, ConstView<Scalar> x, View<Scalar> dw, Scalar* db);

/// dx = w^T delta, then dx(r, :) *= act'(y(r, :)) for the first y.rows rows: the previous layer's delta in one
/// pass (y is that layer's output; the rows below it, a side input's, keep the plain gradient). With
/// Activation::Identity, y is ignored.   w (out x in), delta (out x batch), dx (in x batch), y (<= in x batch);
/// dx must not overlap delta or w.
template <typename Scalar>
void denseInputGrad(ConstView<Scalar> w, ConstView<Scalar> delta, View<Scalar> dx,
                    Activation act = Activation::Identity, ConstView<Scalar> y = {nullptr, 0, 0, 0});

}  // namespace detail
}  // namespace nn
}  // namespace snake_rl
