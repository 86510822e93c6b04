// Shared helpers of the swimmer tests: paths of the shipped URDFs, temp files for bad URDFs, gaits.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <fstream>
#include <string>

namespace snake_rl::env::test
{
inline std::string urdfPath(const std::string& name)
{
  return std::string(SNAKE_RL_SOURCE_DIR) + "/urdf/" + name + ".urdf";
}

/// Writes `text` to a file in gtest's temp dir and returns its path.
inline std::string writeTempFile(const std::string& name, const std::string& text)
{
  std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

/// Travelling wave a_i = amplitude sin(2 pi f t - i phase_lag), t = step * control_period; (nu x 1).
inline Eigen::VectorXd travellingWave(int nu, int step, double control_period, double amplitude = 1.0,
                                      double frequency = 0.5, double phase_lag = 1.0)
{
  Eigen::VectorXd a(nu);
  const double t = step * control_period;
  for (int i = 0; i < nu; ++i)
    a[i] = amplitude * std::sin(2.0 * M_PI * frequency * t - i * phase_lag);
  return a;
}

inline bool contains(const std::string& text, const std::string& part)
{
  return text.find(part) != std::string::npos;
}

}  // namespace snake_rl::env::test
