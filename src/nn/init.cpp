// Orthogonal and fan-in uniform initialization.
#include "snake_rl/nn/init.h"

#include <Eigen/QR>

#include <cmath>

#include "snake_rl/common/error.h"

namespace snake_rl
{
namespace nn
{
template <typename Scalar>
void orthogonalInit(Eigen::Ref<Matrix<Scalar>> w, double gain, Rng& rng)
{
  const Index rows = w.rows();
  const Index cols = w.cols();
  if (rows == 0 || cols == 0)
    return;
  // QR of a tall (big x small) Gaussian matrix gives `small` orthonormal columns of length `big`.
  const Index big = std::max(rows, cols);
  const Index small = std::min(rows, cols);
  Eigen::MatrixXd a(big, small);
  for (Index c = 0; c < small; ++c)
    for (Index r = 0; r < big; ++r)
      a(r, c) = normal(rng);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
  // Householder QR leaves the signs of R's diagonal arbitrary; flipping Q's columns to make them positive
  // makes Q Haar-distributed rather than biased toward the reflections' orientation.
  for (Index c = 0; c < small; ++c)
    if (qr.matrixQR()(c, c) < 0.0)
      q.col(c) = -q.col(c);
  if (rows >= cols)
    w = (gain * q).template cast<Scalar>();
  else
    w = (gain * q.transpose()).template cast<Scalar>();
}

template <typename Scalar>
void fanInUniformInit(Eigen::Ref<Matrix<Scalar>> w, double gain, Rng& rng)
{
  if (w.cols() == 0)
    return;
  const double bound = gain / std::sqrt(static_cast<double>(w.cols()));
  for (Index c = 0; c < w.cols(); ++c)
    for (Index r = 0; r < w.rows(); ++r)
      w(r, c) = static_cast<Scalar>(uniform(rng, -bound, bound));
}

template <typename Scalar>
void initDense(Dense<Scalar>& layer, WeightInit weights, BiasInit bias, double gain, Rng& rng)
{
  if (!layer.isBound())
    throw InvalidArgument("initDense: layer is not bound to parameter storage");
  switch (weights)
  {
    case WeightInit::Orthogonal:
      orthogonalInit<Scalar>(layer.weight(), gain, rng);
      break;
    case WeightInit::FanInUniform:
      fanInUniformInit<Scalar>(layer.weight(), gain, rng);
      break;
  }
  auto b = layer.bias();
  switch (bias)
  {
    case BiasInit::Zero:
      b.setZero();
      break;
    case BiasInit::FanInUniform:
    {
      const double bound = 1.0 / std::sqrt(static_cast<double>(layer.inDim()));
      for (Index i = 0; i < b.size(); ++i)
        b(i) = static_cast<Scalar>(uniform(rng, -bound, bound));
      break;
    }
  }
}

template void orthogonalInit<float>(Eigen::Ref<Matrix<float>>, double, Rng&);
template void orthogonalInit<double>(Eigen::Ref<Matrix<double>>, double, Rng&);
template void fanInUniformInit<float>(Eigen::Ref<Matrix<float>>, double, Rng&);
template void fanInUniformInit<double>(Eigen::Ref<Matrix<double>>, double, Rng&);
template void initDense<float>(Dense<float>&, WeightInit, BiasInit, double, Rng&);
template void initDense<double>(Dense<double>&, WeightInit, BiasInit, double, Rng&);

}  // namespace nn
}  // namespace snake_rl
