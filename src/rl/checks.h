// Private helpers of the rl layer: argument checks that name the caller and the offending index, and checked
// reads for load() so a mismatched or corrupt section names the field that did not fit.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/nn/activation.h"

namespace snake_rl
{
namespace rl
{
namespace detail
{
// Stated limits of the sizes that configs and checkpoints (whose embedded config goes through the same checks)
// may ask for, checked before anything is allocated: a typo such as 2000000000 must be a ConfigError naming the
// key, not a std::bad_alloc. They are far above anything that trains on this package's robots.
constexpr int kMaxLayerWidth = 16384;          // units per hidden layer
constexpr size_t kMaxHiddenLayers = 16;        // hidden layers per network
constexpr uint64_t kMaxReplaySize = 50000000;  // transitions in a replay buffer
constexpr int kMaxBatchSize = 1 << 20;         // transitions per gradient step (batch, minibatch)
constexpr int kMaxRolloutSteps = 1 << 24;      // PPO's n_steps

/// x as an ostream prints it (6 significant digits), for messages.
inline std::string num(double x)
{
  std::ostringstream s;
  s << x;
  return s.str();
}

/// The ConfigError of one key of the agent section: "agent.<key>: <what>".
[[noreturn]] inline void badKey(const std::string& key, const std::string& what)
{
  throw ConfigError("agent." + key + ": " + what);
}

/// agent.activation's name as the nn layer's activation; the ConfigError lists `known` for an unknown one.
inline nn::Activation activationKey(const std::string& name, const char* known)
{
  try
  {
    return nn::parseActivation(name);
  }
  catch (const InvalidArgument&)
  {
    badKey("activation", "unknown '" + name + "' (known: " + known + ")");
  }
}

/// "" when lo <= value <= hi, else "must lie in [lo, hi], got value".
inline std::string rangeProblem(uint64_t value, uint64_t lo, uint64_t hi)
{
  if (value >= lo && value <= hi)
    return "";
  return "must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(value);
}

/// The replay buffer and batch sizes of an off-policy agent: "" or the problem, with its key.
inline std::string replaySizesProblem(uint64_t buffer_size, int batch_size)
{
  if (const std::string w = rangeProblem(buffer_size, 1, kMaxReplaySize); !w.empty())
    return "buffer_size: " + w;
  if (batch_size <= 0)
    return "batch_size: must be positive, got " + std::to_string(batch_size);
  if (const std::string w = rangeProblem(static_cast<uint64_t>(batch_size), 1, kMaxBatchSize); !w.empty())
    return "batch_size: " + w;
  return "";
}

/// "" when every width lies in [1, kMaxLayerWidth] and there are at most kMaxHiddenLayers of them; else the
/// problem, with the offending index as "[i]: ..." so the caller can prefix its key.
inline std::string hiddenSizesProblem(const std::vector<int>& sizes)
{
  if (sizes.size() > kMaxHiddenLayers)
    return ": " + std::to_string(sizes.size()) + " hidden layers, at most " + std::to_string(kMaxHiddenLayers);
  for (size_t i = 0; i < sizes.size(); ++i)
    if (sizes[i] <= 0 || sizes[i] > kMaxLayerWidth)
      return "[" + std::to_string(i) + "]: must lie in [1, " + std::to_string(kMaxLayerWidth) + "], got " +
             std::to_string(sizes[i]);
  return "";
}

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
