// A fully connected layer y = act(W x + b) on a batch (one sample per column). The layer does not own its
// parameters: it is bound to a slice of its network's flat parameter and gradient vectors (W column-major,
// then b), so optimizers, target updates, noise and serialization see one contiguous vector.
#pragma once

#include "snake_rl/nn/activation.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
template <typename Scalar>
class Dense
{
public:
  /// Throws ShapeError for a non-positive dimension.
  Dense(Index in_dim, Index out_dim, Activation activation = Activation::Identity);

  /// out * in weights + out biases.
  static Index numParams(Index in_dim, Index out_dim) { return out_dim * in_dim + out_dim; }
  Index numParams() const { return numParams(in_dim_, out_dim_); }

  /// Points the layer at numParams() parameters and as many gradients (W (out x in) column-major, then b).
  /// The owner rebinds after it copies or moves its storage.
  void bind(Scalar* params, Scalar* grads);
  bool isBound() const { return params_ != nullptr; }

  Index inDim() const { return in_dim_; }
  Index outDim() const { return out_dim_; }
  Activation activation() const { return activation_; }

  MatrixMap<Scalar> weight() { return MatrixMap<Scalar>(params_, out_dim_, in_dim_); }  // (out x in)
  ConstMatrixMap<Scalar> weight() const { return ConstMatrixMap<Scalar>(params_, out_dim_, in_dim_); }
  VectorMap<Scalar> bias() { return VectorMap<Scalar>(params_ + out_dim_ * in_dim_, out_dim_); }  // (out)
  ConstVectorMap<Scalar> bias() const { return ConstVectorMap<Scalar>(params_ + out_dim_ * in_dim_, out_dim_); }
  MatrixMap<Scalar> weightGrad() { return MatrixMap<Scalar>(grads_, out_dim_, in_dim_); }
  ConstMatrixMap<Scalar> weightGrad() const { return ConstMatrixMap<Scalar>(grads_, out_dim_, in_dim_); }
  VectorMap<Scalar> biasGrad() { return VectorMap<Scalar>(grads_ + out_dim_ * in_dim_, out_dim_); }
  ConstVectorMap<Scalar> biasGrad() const { return ConstVectorMap<Scalar>(grads_ + out_dim_ * in_dim_, out_dim_); }

  /// y = act(W in + b), (out x batch). Keeps a copy of `in` and y for backward(); no heap allocation once
  /// a batch this large has been seen. Throws ShapeError (naming the sizes) for a wrong number of rows.
  ConstMatrixMap<Scalar> forward(const MatrixCRef<Scalar>& in);

  /// Backpropagates dL/dy (out x batch) of the last forward(): accumulates dL/dW and dL/db into the bound
  /// gradients (unless `what` is Grads::Input) and returns dL/din (in x batch; empty with Grads::Params).
  /// Throws ShapeError unless grad_out matches the last output.
  ConstMatrixMap<Scalar> backward(const MatrixCRef<Scalar>& grad_out, Grads what = Grads::All);

private:
  void requireBound(const char* who) const;

  Index in_dim_;
  Index out_dim_;
  Activation activation_;
  Scalar* params_ = nullptr;
  Scalar* grads_ = nullptr;
  // Workspaces of the stand-alone forward/backward, (rows x capacity); the leading `batch_` columns are live.
  Matrix<Scalar> input_;
  Matrix<Scalar> output_;
  Matrix<Scalar> delta_;
  Matrix<Scalar> input_grad_;
  Index batch_ = 0;
};

}  // namespace nn
}  // namespace snake_rl
