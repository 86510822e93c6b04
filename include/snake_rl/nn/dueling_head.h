// Dueling Q head (Wang et al. 2016): from a feature batch, a value stream V (1) and an advantage stream
// A (n actions), Q = V + A - mean(A). Both streams are linear and share one Dense layer of 1 + n outputs
// (row 0 is V, rows 1..n are A), so the head costs a single GEMM. Mlp builds it in when MlpConfig::head is
// Head::Dueling; this class is the same head for owners that compose networks themselves.
#pragma once

#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
template <typename Scalar>
class DuelingHead
{
public:
  /// Throws ShapeError for a non-positive dimension.
  DuelingHead(Index feature_dim, Index num_actions);

  static Index numParams(Index feature_dim, Index num_actions)
  {
    return Dense<Scalar>::numParams(feature_dim, 1 + num_actions);
  }
  Index numParams() const { return layer_.numParams(); }
  /// Binds the streams' layer: W ((1 + n) x feature_dim) column-major, then b (1 + n).
  void bind(Scalar* params, Scalar* grads) { layer_.bind(params, grads); }

  Index featureDim() const { return layer_.inDim(); }
  Index numActions() const { return layer_.outDim() - 1; }
  Dense<Scalar>& layer() { return layer_; }
  const Dense<Scalar>& layer() const { return layer_; }

  /// Q (n x batch) from features (feature_dim x batch). Throws ShapeError for wrong rows.
  ConstMatrixMap<Scalar> forward(const MatrixCRef<Scalar>& features);
  /// dL/dQ (n x batch) of the last forward -> dL/dfeatures (feature_dim x batch; empty with Grads::Params);
  /// accumulates the streams' parameter gradients unless `what` is Grads::Input.
  ConstMatrixMap<Scalar> backward(const MatrixCRef<Scalar>& grad_q, Grads what = Grads::All);

  /// q = v + a - mean(a) per column, from the stacked streams va ((1 + n) x batch).
  static void combine(const MatrixCRef<Scalar>& va, Eigen::Ref<Matrix<Scalar>> q);
  /// The adjoint of combine: dV = sum_i dQ_i, dA_i = dQ_i - mean(dQ), per column.
  static void combineBackward(const MatrixCRef<Scalar>& grad_q, Eigen::Ref<Matrix<Scalar>> grad_va);

private:
  Dense<Scalar> layer_;
  Matrix<Scalar> q_;        // (n x capacity)
  Matrix<Scalar> grad_va_;  // ((1 + n) x capacity)
  Index batch_ = -1;
};

}  // namespace nn
}  // namespace snake_rl
