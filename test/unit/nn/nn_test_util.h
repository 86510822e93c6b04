// Helpers of the nn unit tests: seeded random matrices and a central-difference gradient checker.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "snake_rl/common/random.h"

namespace snake_rl
{
namespace nn
{
namespace test
{
template <typename Scalar = double>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> randomMatrix(Eigen::Index rows, Eigen::Index cols, Rng& rng,
                                                                   double scale = 1.0)
{
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r)
      m(r, c) = static_cast<Scalar>(scale * normal(rng));
  return m;
}

/// |a - n| / max(|a|, |n|, floor): relative, except that gradients below `floor` are compared absolutely
/// (central differences have ~1e-10 absolute error, so a relative error of a 1e-9 gradient means nothing).
inline double relativeError(double analytic, double numeric, double floor = 1e-3)
{
  return std::abs(analytic - numeric) / std::max({std::abs(analytic), std::abs(numeric), floor});
}

/// Central difference (f(x + h) - f(x - h)) / 2h with respect to *x; restores *x.
inline double centralDifference(const std::function<double()>& f, double* x, double h = 1e-6)
{
  const double old = *x;
  *x = old + h;
  const double plus = f();
  *x = old - h;
  const double minus = f();
  *x = old;
  return (plus - minus) / (2.0 * h);
}

/// Compares analytic[i] with the central difference of `loss` in data[i] at `samples` random indices (all
/// of them when there are fewer); returns the largest relative error (relativeError with `floor`).
inline double maxGradientError(const std::function<double()>& loss, double* data, const double* analytic,
                               Eigen::Index size, int samples, Rng& rng, std::string* worst = nullptr,
                               double floor = 1e-3)
{
  double max_error = 0.0;
  const bool all = size <= samples;
  const Eigen::Index count = all ? size : samples;
  for (Eigen::Index s = 0; s < count; ++s)
  {
    const auto i = all ? s : static_cast<Eigen::Index>(uniformIndex(rng, static_cast<uint64_t>(size)));
    const double numeric = centralDifference(loss, data + i);
    const double error = relativeError(analytic[i], numeric, floor);
    if (error > max_error)
    {
      max_error = error;
      if (worst != nullptr)
        *worst = "index " + std::to_string(i) + ": analytic " + std::to_string(analytic[i]) + ", numeric " +
                 std::to_string(numeric);
    }
  }
  return max_error;
}

constexpr double kGradTolerance = 1e-6;

}  // namespace test
}  // namespace nn
}  // namespace snake_rl
