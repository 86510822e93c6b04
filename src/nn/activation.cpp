// Activation names and the stand-alone elementwise functions (the layers call the kernels directly).
#include "snake_rl/nn/activation.h"

#include "kernels.h"
#include "snake_rl/common/error.h"
#include "workspace.h"

namespace snake_rl
{
namespace nn
{
std::string activationName(Activation activation)
{
  switch (activation)
  {
    case Activation::Identity:
      return "identity";
    case Activation::Relu:
      return "relu";
    case Activation::Tanh:
      return "tanh";
  }
  return "unknown";
}

Activation parseActivation(const std::string& name)
{
  for (const Activation a : {Activation::Identity, Activation::Relu, Activation::Tanh})
    if (activationName(a) == name)
      return a;
  throw InvalidArgument("unknown activation '" + name + "' (expected identity, relu or tanh)");
}

template <typename Scalar>
void activate(Activation activation, const MatrixCRef<Scalar>& x, Eigen::Ref<Matrix<Scalar>> y)
{
  if (x.rows() != y.rows() || x.cols() != y.cols())
    throw ShapeError("activate: input is " + detail::shapeText(x.rows(), x.cols()) + ", output is " +
                     detail::shapeText(y.rows(), y.cols()));
  switch (activation)
  {
    case Activation::Identity:
      y = x;
      break;
    case Activation::Relu:
      y = x.cwiseMax(Scalar(0));
      break;
    case Activation::Tanh:
      y = x.array().tanh().matrix();
      break;
  }
}

template <typename Scalar>
void activationBackward(Activation activation, const MatrixCRef<Scalar>& y, const MatrixCRef<Scalar>& grad_out,
                        Eigen::Ref<Matrix<Scalar>> grad_in)
{
  if (y.rows() != grad_out.rows() || y.cols() != grad_out.cols() || y.rows() != grad_in.rows() ||
      y.cols() != grad_in.cols())
    throw ShapeError("activationBackward: output is " + detail::shapeText(y.rows(), y.cols()) + ", gradients are " +
                     detail::shapeText(grad_out.rows(), grad_out.cols()) + " and " +
                     detail::shapeText(grad_in.rows(), grad_in.cols()));
  detail::outputDelta<Scalar>(activation, detail::viewOf<Scalar>(y), detail::viewOf<Scalar>(grad_out),
                              {grad_in.data(), grad_in.rows(), grad_in.cols(), grad_in.outerStride()});
}

template void activate<float>(Activation, const MatrixCRef<float>&, Eigen::Ref<Matrix<float>>);
template void activate<double>(Activation, const MatrixCRef<double>&, Eigen::Ref<Matrix<double>>);
template void activationBackward<float>(Activation, const MatrixCRef<float>&, const MatrixCRef<float>&,
                                        Eigen::Ref<Matrix<float>>);
template void activationBackward<double>(Activation, const MatrixCRef<double>&, const MatrixCRef<double>&,
                                         Eigen::Ref<Matrix<double>>);

}  // namespace nn
}  // namespace snake_rl
