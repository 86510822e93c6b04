// MSE and Huber losses with their gradients, optionally importance-weighted per sample.
#include "snake_rl/nn/loss.h"

#include <cmath>
#include <string>

#include "snake_rl/common/error.h"
#include "workspace.h"

namespace snake_rl
{
namespace nn
{
namespace
{
template <typename Scalar>
void checkShapes(const char* who, const MatrixCRef<Scalar>& prediction, const MatrixCRef<Scalar>& target,
                 const VectorCRef<Scalar>* weights)
{
  if (prediction.rows() != target.rows() || prediction.cols() != target.cols())
    throw ShapeError(std::string(who) + ": prediction is " + detail::shapeText(prediction.rows(), prediction.cols()) +
                     ", target is " + detail::shapeText(target.rows(), target.cols()));
  if (prediction.size() == 0)
    throw ShapeError(std::string(who) + ": empty prediction");
  if (weights != nullptr && weights->size() != prediction.cols())
    throw ShapeError(std::string(who) + ": " + std::to_string(weights->size()) + " weights for a batch of " +
                     std::to_string(prediction.cols()));
}

// Accumulates in double: the loss is reported and compared across runs, and a float sum over a large batch
// would lose digits.
template <typename Scalar>
Scalar mse(const MatrixCRef<Scalar>& prediction, const MatrixCRef<Scalar>& target, const VectorCRef<Scalar>* weights,
           Matrix<Scalar>& grad)
{
  checkShapes<Scalar>("mseLoss", prediction, target, weights);
  grad.resize(prediction.rows(), prediction.cols());
  const Scalar scale = Scalar(2) / static_cast<Scalar>(prediction.size());
  double loss = 0.0;
  for (Index j = 0; j < prediction.cols(); ++j)
  {
    const Scalar w = weights != nullptr ? (*weights)(j) : Scalar(1);
    double column = 0.0;
    for (Index i = 0; i < prediction.rows(); ++i)
    {
      const Scalar d = prediction(i, j) - target(i, j);
      column += static_cast<double>(d) * static_cast<double>(d);
      grad(i, j) = scale * w * d;
    }
    loss += static_cast<double>(w) * column;
  }
  return static_cast<Scalar>(loss / static_cast<double>(prediction.size()));
}

template <typename Scalar>
Scalar huber(const MatrixCRef<Scalar>& prediction, const MatrixCRef<Scalar>& target, Scalar delta,
             const VectorCRef<Scalar>* weights, Matrix<Scalar>& grad)
{
  checkShapes<Scalar>("huberLoss", prediction, target, weights);
  if (!(delta > Scalar(0)))
    throw InvalidArgument("huberLoss: delta must be positive, got " + std::to_string(delta));
  grad.resize(prediction.rows(), prediction.cols());
  const Scalar scale = Scalar(1) / static_cast<Scalar>(prediction.size());
  double loss = 0.0;
  for (Index j = 0; j < prediction.cols(); ++j)
  {
    const Scalar w = weights != nullptr ? (*weights)(j) : Scalar(1);
    double column = 0.0;
    for (Index i = 0; i < prediction.rows(); ++i)
    {
      const Scalar d = prediction(i, j) - target(i, j);
      const Scalar a = std::abs(d);
      if (a <= delta)
      {
        column += 0.5 * static_cast<double>(d) * static_cast<double>(d);
        grad(i, j) = scale * w * d;
      }
      else
      {
        column += static_cast<double>(delta) * (static_cast<double>(a) - 0.5 * static_cast<double>(delta));
        grad(i, j) = scale * w * (d > 0 ? delta : -delta);
      }
    }
    loss += static_cast<double>(w) * column;
  }
  return static_cast<Scalar>(loss / static_cast<double>(prediction.size()));
}
}  // namespace

template <typename Scalar>
Scalar mseLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
               const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target, Matrix<Scalar>& grad)
{
  return mse<Scalar>(prediction, target, nullptr, grad);
}

template <typename Scalar>
Scalar mseLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
               const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target,
               const typename detail::NonDeduced<VectorCRef<Scalar>>::type& weights, Matrix<Scalar>& grad)
{
  return mse<Scalar>(prediction, target, &weights, grad);
}

template <typename Scalar>
Scalar huberLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
                 const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target,
                 typename detail::NonDeduced<Scalar>::type delta, Matrix<Scalar>& grad)
{
  return huber<Scalar>(prediction, target, delta, nullptr, grad);
}

template <typename Scalar>
Scalar huberLoss(const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& prediction,
                 const typename detail::NonDeduced<MatrixCRef<Scalar>>::type& target,
                 typename detail::NonDeduced<Scalar>::type delta,
                 const typename detail::NonDeduced<VectorCRef<Scalar>>::type& weights, Matrix<Scalar>& grad)
{
  return huber<Scalar>(prediction, target, delta, &weights, grad);
}

#define SNAKE_RL_NN_LOSSES(Scalar)                                                                                  \
  template Scalar mseLoss<Scalar>(const MatrixCRef<Scalar>&, const MatrixCRef<Scalar>&, Matrix<Scalar>&);           \
  template Scalar mseLoss<Scalar>(const MatrixCRef<Scalar>&, const MatrixCRef<Scalar>&, const VectorCRef<Scalar>&,  \
                                  Matrix<Scalar>&);                                                                 \
  template Scalar huberLoss<Scalar>(const MatrixCRef<Scalar>&, const MatrixCRef<Scalar>&, Scalar, Matrix<Scalar>&); \
  template Scalar huberLoss<Scalar>(const MatrixCRef<Scalar>&, const MatrixCRef<Scalar>&, Scalar,                   \
                                    const VectorCRef<Scalar>&, Matrix<Scalar>&);
SNAKE_RL_NN_LOSSES(float)
SNAKE_RL_NN_LOSSES(double)
#undef SNAKE_RL_NN_LOSSES

}  // namespace nn
}  // namespace snake_rl
