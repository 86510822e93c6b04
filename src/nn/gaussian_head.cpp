// Diagonal Gaussian policy head: log-probabilities, entropy, sampling and their gradients.
#include "snake_rl/nn/gaussian_head.h"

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
// log_std is (d x 1), shared by all columns, or (d x batch); returns the column sample j uses.
template <typename Scalar>
Index stdColumn(const MatrixCRef<Scalar>& log_std, Index j)
{
  return log_std.cols() == 1 ? 0 : j;
}

template <typename Scalar>
void checkShapes(const char* who, const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                 const MatrixCRef<Scalar>& actions)
{
  if (actions.rows() != mean.rows() || actions.cols() != mean.cols() || log_std.rows() != mean.rows() ||
      (log_std.cols() != 1 && log_std.cols() != mean.cols()))
    throw ShapeError(std::string("GaussianHead::") + who + ": mean is " + detail::shapeText(mean.rows(), mean.cols()) +
                     ", actions " + detail::shapeText(actions.rows(), actions.cols()) + ", log-std " +
                     detail::shapeText(log_std.rows(), log_std.cols()) + " (expected equal shapes, log-std " +
                     std::to_string(mean.rows()) + "x1 or " + detail::shapeText(mean.rows(), mean.cols()) + ")");
}
}  // namespace

template <typename Scalar>
GaussianHead<Scalar>::GaussianHead(Index action_dim) : action_dim_(action_dim)
{
  if (action_dim <= 0)
    throw ShapeError("GaussianHead: action dimension must be positive, got " + std::to_string(action_dim));
}

template <typename Scalar>
void GaussianHead<Scalar>::bind(Scalar* params, Scalar* grads)
{
  if (params == nullptr || grads == nullptr)
    throw InvalidArgument("GaussianHead::bind: null parameter or gradient storage");
  params_ = params;
  grads_ = grads;
}

template <typename Scalar>
void GaussianHead<Scalar>::requireBound(const char* who) const
{
  if (!isBound())
    throw InvalidArgument(std::string("GaussianHead::") + who + ": head is not bound to parameter storage");
}

template <typename Scalar>
void GaussianHead<Scalar>::logProb(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                                   const MatrixCRef<Scalar>& actions, RowVector<Scalar>& log_prob)
{
  checkShapes<Scalar>("logProb", mean, log_std, actions);
  log_prob.resize(mean.cols());
  for (Index j = 0; j < mean.cols(); ++j)
  {
    const Index c = stdColumn<Scalar>(log_std, j);
    Scalar sum = 0;
    for (Index i = 0; i < mean.rows(); ++i)
    {
      const Scalar s = log_std(i, c);
      const Scalar z = (actions(i, j) - mean(i, j)) * std::exp(-s);
      sum += Scalar(-0.5) * z * z - s - detail::kHalfLog2Pi<Scalar>;
    }
    log_prob(j) = sum;
  }
}

template <typename Scalar>
void GaussianHead<Scalar>::logProbGradMean(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                                           const MatrixCRef<Scalar>& actions,
                                           const Eigen::Ref<const RowVector<Scalar>>& grad_log_prob,
                                           Matrix<Scalar>& grad_mean)
{
  checkShapes<Scalar>("logProbGradMean", mean, log_std, actions);
  if (grad_log_prob.size() != mean.cols())
    throw ShapeError("GaussianHead::logProbGradMean: dL/dlog_prob has " + std::to_string(grad_log_prob.size()) +
                     " entries, the batch has " + std::to_string(mean.cols()));
  grad_mean.resize(mean.rows(), mean.cols());
  for (Index j = 0; j < mean.cols(); ++j)
  {
    const Index c = stdColumn<Scalar>(log_std, j);
    for (Index i = 0; i < mean.rows(); ++i)
      grad_mean(i, j) = grad_log_prob(j) * (actions(i, j) - mean(i, j)) * std::exp(Scalar(-2) * log_std(i, c));
  }
}

template <typename Scalar>
void GaussianHead<Scalar>::logProb(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& actions,
                                   RowVector<Scalar>& log_prob) const
{
  requireBound("logProb");
  logProb(mean, ConstMatrixMap<Scalar>(params_, action_dim_, 1), actions, log_prob);
}

template <typename Scalar>
Scalar GaussianHead<Scalar>::entropy() const
{
  requireBound("entropy");
  return logStd().sum() + static_cast<Scalar>(action_dim_) * (Scalar(0.5) + detail::kHalfLog2Pi<Scalar>);
}

template <typename Scalar>
void GaussianHead<Scalar>::sample(const MatrixCRef<Scalar>& mean, Rng& rng, Matrix<Scalar>& actions) const
{
  requireBound("sample");
  if (mean.rows() != action_dim_)
    throw ShapeError("GaussianHead::sample: mean is " + detail::shapeText(mean.rows(), mean.cols()) + ", expected " +
                     std::to_string(action_dim_) + " rows");
  actions.resize(mean.rows(), mean.cols());
  for (Index j = 0; j < mean.cols(); ++j)
    for (Index i = 0; i < action_dim_; ++i)
      actions(i, j) = mean(i, j) + std::exp(params_[i]) * static_cast<Scalar>(normal(rng));
}

template <typename Scalar>
void GaussianHead<Scalar>::logProbBackward(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& actions,
                                           const Eigen::Ref<const RowVector<Scalar>>& grad_log_prob,
                                           Matrix<Scalar>& grad_mean)
{
  requireBound("logProbBackward");
  const ConstMatrixMap<Scalar> log_std(params_, action_dim_, 1);
  logProbGradMean(mean, log_std, actions, grad_log_prob, grad_mean);
  for (Index i = 0; i < action_dim_; ++i)
  {
    const Scalar inv_std = std::exp(-params_[i]);
    Scalar sum = 0;
    for (Index j = 0; j < mean.cols(); ++j)
    {
      const Scalar z = (actions(i, j) - mean(i, j)) * inv_std;
      sum += grad_log_prob(j) * (z * z - Scalar(1));
    }
    grads_[i] += sum;
  }
}

template <typename Scalar>
void GaussianHead<Scalar>::entropyBackward(Scalar grad_entropy)
{
  requireBound("entropyBackward");
  logStdGrad().array() += grad_entropy;
}

template class GaussianHead<float>;
template class GaussianHead<double>;

}  // namespace nn
}  // namespace snake_rl
