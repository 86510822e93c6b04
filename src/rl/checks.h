// Private helpers of the rl layer: argument checks that name the caller and the offending index, and checked
// reads for load() so a mismatched or corrupt section names the field that did not fit.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace rl
{
namespace detail
{
template <typename Derived>
void checkVector(const Eigen::MatrixBase<Derived>& v, Eigen::Index expected, const char* who, const char* what)
{
  if (v.size() != expected)
    throw ShapeError(std::string(who) + ": " + what + " has " + std::to_string(v.size()) + " elements, expected " +
                     std::to_string(expected));
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v.coeff(i)))
      throw InvalidArgument(std::string(who) + ": " + what + "[" + std::to_string(i) + "] is not finite");
}

inline void checkFinite(double x, const char* who, const char* what)
{
  if (!std::isfinite(x))
    throw InvalidArgument(std::string(who) + ": " + what + " is not finite");
}

/// Reads a matrix written by writeMatrix and checks its shape against the expected one, naming `what`.
template <typename M>
M readMatrixAs(BinaryReader& in, const char* what, Eigen::Index rows, Eigen::Index cols)
{
  M m;
  in.readMatrix(m, true);
  if (m.rows() != rows || m.cols() != cols)
    in.fail(std::string(what) + " is " + std::to_string(m.rows()) + "x" + std::to_string(m.cols()) + ", expected " +
            std::to_string(rows) + "x" + std::to_string(cols));
  return m;
}

/// Reads a value and fails naming `what` unless it equals the object's own.
template <typename T>
T readExpected(BinaryReader& in, const char* what, T expected)
{
  const T got = in.read<T>();
  if (got != expected)
    in.fail(std::string(what) + " is " + std::to_string(got) + " in the data, " + std::to_string(expected) +
            " in this object");
  return got;
}

inline void readVersion(BinaryReader& in, const char* what, uint32_t expected)
{
  const auto v = in.read<uint32_t>();
  if (v != expected)
    in.fail(std::string(what) + " format version " + std::to_string(v) + ", expected " + std::to_string(expected));
}

}  // namespace detail
}  // namespace rl
}  // namespace snake_rl
