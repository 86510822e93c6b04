// Diagonal Gaussian policy head for PPO: the network's output is the mean, the log standard deviation is a
// state-independent parameter vector (one per action dimension). The head owns no storage: it is bound to
// `action_dim` parameters and gradients of its owner's flat vectors. Mlp with MlpConfig::head =
// Head::Gaussian appends them after its last layer (Mlp::gaussianHead()), so Adam, clipping, target
// updates and serialization treat them like any weight.
#pragma once

#include "snake_rl/common/random.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
template <typename Scalar>
class GaussianHead
{
public:
  /// Throws ShapeError for a non-positive dimension.
  explicit GaussianHead(Index action_dim);

  static Index numParams(Index action_dim) { return action_dim; }
  Index numParams() const { return action_dim_; }
  void bind(Scalar* params, Scalar* grads);
  bool isBound() const { return params_ != nullptr; }
  Index actionDim() const { return action_dim_; }

  VectorMap<Scalar> logStd() { return VectorMap<Scalar>(params_, action_dim_); }  // (action_dim)
  ConstVectorMap<Scalar> logStd() const { return ConstVectorMap<Scalar>(params_, action_dim_); }
  VectorMap<Scalar> logStdGrad() { return VectorMap<Scalar>(grads_, action_dim_); }
  ConstVectorMap<Scalar> logStdGrad() const { return ConstVectorMap<Scalar>(grads_, action_dim_); }

  /// log N(actions; mean, diag(exp(2 log_std))) per column: log_prob (1 x batch) from mean and actions
  /// (action_dim x batch each). Throws ShapeError on mismatched shapes.
  void logProb(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& actions, RowVector<Scalar>& log_prob) const;

  /// Entropy of one sample's distribution (the same for every state): sum(log_std) + d/2 (1 + log 2 pi).
  Scalar entropy() const;

  /// actions = mean + exp(log_std) * eps, eps ~ N(0, 1) from `rng` (snake_rl::normal), column by column.
  void sample(const MatrixCRef<Scalar>& mean, Rng& rng, Matrix<Scalar>& actions) const;

  /// Backpropagates dL/dlog_prob (1 x batch): writes dL/dmean (action_dim x batch) and accumulates
  /// dL/dlog_std (summed over the batch) into the bound gradients.
  ///   d log_prob / d mean_i = (a_i - mean_i) / std_i^2,  d log_prob / d log_std_i = ((a_i - mean_i) / std_i)^2 - 1
  void logProbBackward(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& actions,
                       const Eigen::Ref<const RowVector<Scalar>>& grad_log_prob, Matrix<Scalar>& grad_mean);

  /// Accumulates dL/dlog_std += grad_entropy (d entropy / d log_std_i = 1; the mean does not enter).
  void entropyBackward(Scalar grad_entropy);

  /// The same log-probability with a per-sample log-std (action_dim x batch) instead of the parameters, for
  /// PPO's per-trajectory sampled std modes. grad_mean as in logProbBackward; nothing is accumulated.
  static void logProb(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                      const MatrixCRef<Scalar>& actions, RowVector<Scalar>& log_prob);
  static void logProbGradMean(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                              const MatrixCRef<Scalar>& actions,
                              const Eigen::Ref<const RowVector<Scalar>>& grad_log_prob, Matrix<Scalar>& grad_mean);

private:
  void requireBound(const char* who) const;

  Index action_dim_;
  Scalar* params_ = nullptr;
  Scalar* grads_ = nullptr;
};

}  // namespace nn
}  // namespace snake_rl
