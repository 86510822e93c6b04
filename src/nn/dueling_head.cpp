// Dueling Q head: one Dense layer for both streams plus the mean-subtracting combination.
#include "snake_rl/nn/dueling_head.h"

#include <string>

#include "snake_rl/common/error.h"
#include "workspace.h"

namespace snake_rl
{
namespace nn
{
namespace
{
Index streamRows(Index num_actions)
{
  if (num_actions <= 0)
    throw ShapeError("DuelingHead: number of actions must be positive, got " + std::to_string(num_actions));
  return 1 + num_actions;
}
}  // namespace

template <typename Scalar>
DuelingHead<Scalar>::DuelingHead(Index feature_dim, Index num_actions)
  : layer_(feature_dim, streamRows(num_actions), Activation::Identity)
{
}

template <typename Scalar>
ConstMatrixMap<Scalar> DuelingHead<Scalar>::forward(const MatrixCRef<Scalar>& features)
{
  if (features.rows() != featureDim())
    throw ShapeError("DuelingHead::forward: features are " + detail::shapeText(features.rows(), features.cols()) +
                     ", expected " + std::to_string(featureDim()) + " rows");
  const ConstMatrixMap<Scalar> va = layer_.forward(features);
  const Index batch = features.cols();
  detail::reserveColumns(q_, numActions(), batch);
  combine(va, MatrixMap<Scalar>(q_.data(), numActions(), batch));
  batch_ = batch;
  return detail::liveMap(q_, batch);
}

template <typename Scalar>
ConstMatrixMap<Scalar> DuelingHead<Scalar>::backward(const MatrixCRef<Scalar>& grad_q, Grads what)
{
  if (batch_ < 0 || grad_q.rows() != numActions() || grad_q.cols() != batch_)
    throw ShapeError("DuelingHead::backward: gradient is " + detail::shapeText(grad_q.rows(), grad_q.cols()) +
                     ", the last output was " + detail::shapeText(numActions(), batch_ < 0 ? 0 : batch_));
  detail::reserveColumns(grad_va_, numActions() + 1, batch_);
  MatrixMap<Scalar> grad_va(grad_va_.data(), numActions() + 1, batch_);
  combineBackward(grad_q, grad_va);
  return layer_.backward(grad_va, what);
}

template <typename Scalar>
void DuelingHead<Scalar>::combine(const MatrixCRef<Scalar>& va, Eigen::Ref<Matrix<Scalar>> q)
{
  const Index n = va.rows() - 1;
  if (n < 1 || q.rows() != n || q.cols() != va.cols())
    throw ShapeError("DuelingHead::combine: streams are " + detail::shapeText(va.rows(), va.cols()) + ", Q is " +
                     detail::shapeText(q.rows(), q.cols()));
  for (Index j = 0; j < va.cols(); ++j)
  {
    const auto a = va.col(j).tail(n);
    const Scalar shift = va(0, j) - a.mean();
    q.col(j) = a.array() + shift;
  }
}

template <typename Scalar>
void DuelingHead<Scalar>::combineBackward(const MatrixCRef<Scalar>& grad_q, Eigen::Ref<Matrix<Scalar>> grad_va)
{
  const Index n = grad_q.rows();
  if (n < 1 || grad_va.rows() != n + 1 || grad_va.cols() != grad_q.cols())
    throw ShapeError("DuelingHead::combineBackward: dQ is " + detail::shapeText(grad_q.rows(), grad_q.cols()) +
                     ", d(streams) is " + detail::shapeText(grad_va.rows(), grad_va.cols()));
  for (Index j = 0; j < grad_q.cols(); ++j)
  {
    const Scalar sum = grad_q.col(j).sum();
    grad_va(0, j) = sum;
    grad_va.col(j).tail(n) = grad_q.col(j).array() - sum / static_cast<Scalar>(n);
  }
}

template class DuelingHead<float>;
template class DuelingHead<double>;

}  // namespace nn
}  // namespace snake_rl
