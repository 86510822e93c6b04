// Regression losses for value and Q targets. Each returns the loss and writes dL/dprediction; the weighted
// forms take one weight per sample (column), the importance weights of prioritized replay.
//   MSE:   L = 1/N sum_ij w_j (p_ij - t_ij)^2
//   Huber: L = 1/N sum_ij w_j h(p_ij - t_ij),  h(d) = d^2 / 2 for |d| <= delta, delta (|d| - delta / 2) beyond
// with N = rows * cols (the mean over all elements) and w_j = 1 unweighted.
#pragma once

#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
namespace detail
{
// Keeps the Eigen::Ref parameters out of template deduction: Scalar comes from `grad`, so callers pass
// matrices, maps or blocks without naming the scalar type.
template <typename T>
struct NonDeduced
{
  using type = T;
};
}  // namespace detail

/// Throws ShapeError unless prediction and target have the same shape.
template <typename Scalar>
Scalar mseLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
               const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target, Matrix<Scalar>& grad);

/// Throws ShapeError unless weights has one entry per column.
template <typename Scalar>
Scalar mseLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
               const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target,
               const typename detail::NonDeduced<VectorCRef<Scalar>>::type& weights, Matrix<Scalar>& grad);

/// Throws InvalidArgument for delta <= 0.
template <typename Scalar>
Scalar huberLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
                 const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target,
                 typename detail::NonDeduced<Scalar>::type delta, Matrix<Scalar>& grad);

template <typename Scalar>
Scalar huberLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
                 const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target,
                 typename detail::NonDeduced<Scalar>::type delta,
                 const typename detail::NonDeduced<VectorCRef<Scalar>>::type& weights, Matrix<Scalar>& grad);

}  // namespace nn
}  // namespace snake_rl
