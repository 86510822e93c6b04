// Elementwise activations. An enum, not a virtual call: each layer switches once per batch, and the loops
// inside stay vectorized. Derivatives are taken from the activation's output y (relu: y > 0, tanh: 1 - y^2),
// so a layer keeps only its output for the backward pass.
#pragma once

#include <string>

#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
enum class Activation
{
  Identity,
  Relu,
  Tanh,
};

/// "identity", "relu", "tanh".
std::string activationName(Activation activation);
/// The inverse of activationName; throws InvalidArgument naming the unknown string.
Activation parseActivation(const std::string& name);

/// y = act(x), elementwise; `y` may alias `x`. Throws ShapeError unless the shapes agree.
template <typename Scalar>
void activate(Activation activation, const MatrixCRef<Scalar>& x, Eigen::Ref<Matrix<Scalar>> y);

/// grad_in = grad_out * act'(x), with act' computed from the output y = act(x); `grad_in` may alias
/// `grad_out`. Throws ShapeError unless the three shapes agree.
template <typename Scalar>
void activationBackward(Activation activation, const MatrixCRef<Scalar>& y, const MatrixCRef<Scalar>& grad_out,
                        Eigen::Ref<Matrix<Scalar>> grad_in);

}  // namespace nn
}  // namespace snake_rl
