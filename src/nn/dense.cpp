// Dense layer: the stand-alone forward/backward over the shared kernels.
#include "snake_rl/nn/dense.h"

#include <string>

#include "kernels.h"
#include "snake_rl/common/error.h"
#include "workspace.h"

namespace snake_rl
{
namespace nn
{
template <typename Scalar>
Dense<Scalar>::Dense(Index in_dim, Index out_dim, Activation activation)
  : in_dim_(in_dim), out_dim_(out_dim), activation_(activation)
{
  if (in_dim <= 0 || out_dim <= 0)
    throw ShapeError("Dense: dimensions must be positive, got in " + std::to_string(in_dim) + ", out " +
                     std::to_string(out_dim));
}

template <typename Scalar>
void Dense<Scalar>::bind(Scalar* params, Scalar* grads)
{
  if (params == nullptr || grads == nullptr)
    throw InvalidArgument("Dense::bind: null parameter or gradient storage");
  params_ = params;
  grads_ = grads;
}

template <typename Scalar>
void Dense<Scalar>::requireBound(const char* who) const
{
  if (!isBound())
    throw InvalidArgument(std::string("Dense::") + who + ": layer is not bound to parameter storage");
}

template <typename Scalar>
ConstMatrixMap<Scalar> Dense<Scalar>::forward(const MatrixCRef<Scalar>& in)
{
  requireBound("forward");
  if (in.rows() != in_dim_)
    throw ShapeError("Dense::forward: input is " + detail::shapeText(in.rows(), in.cols()) + ", expected " +
                     std::to_string(in_dim_) + " rows (layer " + std::to_string(in_dim_) + " -> " +
                     std::to_string(out_dim_) + ")");
  const Index batch = in.cols();
  detail::reserveColumns(input_, in_dim_, batch);
  detail::reserveColumns(output_, out_dim_, batch);
  MatrixMap<Scalar>(input_.data(), in_dim_, batch) = in;
  detail::denseForward<Scalar>({params_, out_dim_, in_dim_, out_dim_}, params_ + out_dim_ * in_dim_,
                               detail::live(input_, batch), detail::live(output_, batch), activation_);
  batch_ = batch;
  return detail::liveMap(output_, batch);
}

template <typename Scalar>
ConstMatrixMap<Scalar> Dense<Scalar>::backward(const MatrixCRef<Scalar>& grad_out, Grads what)
{
  requireBound("backward");
  if (output_.size() == 0 || grad_out.rows() != out_dim_ || grad_out.cols() != batch_)
    throw ShapeError("Dense::backward: gradient is " + detail::shapeText(grad_out.rows(), grad_out.cols()) +
                     ", the last output was " + detail::shapeText(out_dim_, output_.size() ? batch_ : 0));
  detail::reserveColumns(delta_, out_dim_, batch_);
  const detail::View<Scalar> delta = detail::live(delta_, batch_);
  detail::outputDelta<Scalar>(activation_, detail::live(output_, batch_), detail::viewOf<Scalar>(grad_out), delta);
  if (what != Grads::Input)
    detail::denseParamGrads<Scalar>(delta, detail::live(input_, batch_), {grads_, out_dim_, in_dim_, out_dim_},
                                    grads_ + out_dim_ * in_dim_);
  if (what == Grads::Params)
    return ConstMatrixMap<Scalar>(input_grad_.data(), in_dim_, 0);
  detail::reserveColumns(input_grad_, in_dim_, batch_);
  detail::denseInputGrad<Scalar>({params_, out_dim_, in_dim_, out_dim_}, delta, detail::live(input_grad_, batch_));
  return detail::liveMap(input_grad_, batch_);
}

template class Dense<float>;
template class Dense<double>;

}  // namespace nn
}  // namespace snake_rl
