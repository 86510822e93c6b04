// Workspace buffers that grow but never shrink, and views of them. A buffer holds (rows x capacity); the
// leading `batch` columns are live and contiguous. Alternating batch sizes (1 for acting, 32 for learning)
// therefore stop allocating once each has been seen. Private to the nn layer.
#pragma once

#include <algorithm>
#include <string>

#include "kernels.h"
#include "snake_rl/common/error.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
namespace detail
{
template <typename Scalar>
void reserveColumns(Matrix<Scalar>& m, Index rows, Index batch)
{
  if (m.rows() != rows || m.cols() < batch)
    m.resize(rows, std::max(batch, m.rows() == rows ? m.cols() : Index(0)));
}

template <typename Scalar>
View<Scalar> live(Matrix<Scalar>& m, Index batch)
{
  return {m.data(), m.rows(), batch, m.rows()};
}

template <typename Scalar>
ConstView<Scalar> live(const Matrix<Scalar>& m, Index batch)
{
  return {m.data(), m.rows(), batch, m.rows()};
}

template <typename Scalar>
ConstView<Scalar> viewOf(const MatrixCRef<Scalar>& m)
{
  return {m.data(), m.rows(), m.cols(), m.outerStride()};
}

template <typename Scalar>
ConstMatrixMap<Scalar> liveMap(const Matrix<Scalar>& m, Index batch)
{
  return ConstMatrixMap<Scalar>(m.data(), m.rows(), batch);
}

/// 0.5 log(2 pi), the normal log-density's constant.
template <typename Scalar>
constexpr Scalar kHalfLog2Pi = Scalar(0.91893853320467274178032973640562);

inline std::string shapeText(Index rows, Index cols)
{
  return std::to_string(rows) + "x" + std::to_string(cols);
}

}  // namespace detail
}  // namespace nn
}  // namespace snake_rl
