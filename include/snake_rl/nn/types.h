// Matrix and vector aliases of the nn layer and the flag that says which gradients a backward pass computes.
// Everything is column-major with one sample per column: a batch of inputs is an (in_dim x batch) matrix.
#pragma once

#include <Eigen/Core>

namespace snake_rl
{
namespace nn
{
using Index = Eigen::Index;

template <typename Scalar>
using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;  // column-major
template <typename Scalar>
using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
template <typename Scalar>
using RowVector = Eigen::Matrix<Scalar, 1, Eigen::Dynamic>;

/// Read-only views of a network's internal buffers (outputs, input gradients). They stay valid until the
/// next forward/backward of the same object or a change of its batch capacity.
template <typename Scalar>
using ConstMatrixMap = Eigen::Map<const Matrix<Scalar>>;
/// Views of the flat parameter and gradient vectors: elements are writable, the size is fixed (layers
/// point into the storage, so it must never be resized).
template <typename Scalar>
using VectorMap = Eigen::Map<Vector<Scalar>>;
template <typename Scalar>
using ConstVectorMap = Eigen::Map<const Vector<Scalar>>;
template <typename Scalar>
using MatrixMap = Eigen::Map<Matrix<Scalar>>;

/// Arguments: anything with contiguous columns (Matrix, Map, leftCols/topRows blocks) binds without a copy.
template <typename Scalar>
using MatrixCRef = Eigen::Ref<const Matrix<Scalar>>;
template <typename Scalar>
using VectorCRef = Eigen::Ref<const Vector<Scalar>>;
template <typename Scalar>
using VectorRef = Eigen::Ref<Vector<Scalar>>;

/// Which gradients backward() computes. Parameter gradients are always accumulated (+=) into grads();
/// call zeroGrad() before a new minibatch.
enum class Grads
{
  All,     // parameter gradients and the gradient with respect to the input
  Params,  // parameter gradients only: skips the first layer's W^T * delta (DQN, PPO, DDPG critic)
  Input,   // input gradient only, parameter gradients untouched: dQ/da for the DDPG actor update
};

}  // namespace nn
}  // namespace snake_rl
