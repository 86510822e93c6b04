// Small helpers shared by the env tests: scalar actions, exception messages, bit-exact comparisons.
#pragma once

#include <Eigen/Core>

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"

namespace snake_rl::env::test
{
inline Eigen::VectorXd act(double a)
{
  return Eigen::VectorXd::Constant(1, a);
}

/// The message of the InvalidArgument `f` throws, or a marker that no (or another) exception came.
inline std::string invalidArgumentMessage(const std::function<void()>& f)
{
  try
  {
    f();
  }
  catch (const InvalidArgument& e)
  {
    return e.what();
  }
  catch (const std::exception& e)
  {
    return std::string("<other exception: ") + e.what() + ">";
  }
  return "<no exception>";
}

inline bool bitIdentical(const Eigen::VectorXd& a, const Eigen::VectorXd& b)
{
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

inline bool bitIdentical(const std::vector<Eigen::VectorXd>& a, const std::vector<Eigen::VectorXd>& b)
{
  if (a.size() != b.size())
    return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (!bitIdentical(a[i], b[i]))
      return false;
  return true;
}

}  // namespace snake_rl::env::test
