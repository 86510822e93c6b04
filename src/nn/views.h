// Raw column-major views with a leading dimension, the currency of the dense-layer kernels. Deliberately free
// of Eigen and of any inline function: the SIMD kernel files (kernels_avx2.cpp, kernels_avx512.cpp) are
// compiled with their own -m flags and include this header, and an inline function they instantiated could
// be the copy the linker keeps for baseline code too (see simd.h). Private to the nn layer.
#pragma once

#include <cstddef>

namespace snake_rl
{
namespace nn
{
using Index = std::ptrdiff_t;  // = Eigen::Index (types.h; kernels.cpp checks that they agree)

namespace detail
{
/// A column-major (rows x cols) matrix at `data` whose columns start `ld` elements apart (ld >= rows).
template <typename Scalar>
struct ConstView
{
  const Scalar* data;
  Index rows;
  Index cols;
  Index ld;
};

template <typename Scalar>
struct View
{
  Scalar* data;
  Index rows;
  Index cols;
  Index ld;

  // Not to be used in the SIMD kernel files (an inline member instantiated there); they build ConstViews
  // explicitly.
  operator ConstView<Scalar>() const { return {data, rows, cols, ld}; }  // NOLINT(google-explicit-constructor)
};

}  // namespace detail
}  // namespace nn
}  // namespace snake_rl
